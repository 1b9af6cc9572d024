//! One trial's outcome as a record: the JSON line `igrasp eval --out FILE.jsonl` appends (and
//! flushes) the moment a trial ends, so a killed run keeps what it measured, and what
//! `--resume FILE.jsonl` reads back to run only the trials not yet in it (a last line cut short
//! by a run killed while writing it is cut off the file).

use crate::eval::configurations::EvalConfiguration;
use crate::eval::trial::TrialOutcome;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// What a trial came to, and which trial it was.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// The method.
    pub method: String,
    /// The configuration's index in the run.
    pub configuration: usize,
    /// The run's seed (the users' answers).
    pub seed: u64,
    /// The configuration's scene seed.
    pub scene_seed: u64,
    /// The user's request.
    pub query: String,
    /// The target's catalog name.
    pub target: String,
    /// The target was lifted.
    pub success: bool,
    /// The decided object was the target.
    pub correct: bool,
    /// The initial belief's argmax was the target.
    pub grounding_correct: bool,
    /// Questions asked.
    pub questions: u32,
    /// The decided object's catalog name.
    pub grasped: Option<String>,
    /// The dialogue's last event.
    pub end: String,
    /// How far the target rose, m.
    pub target_lift_m: f64,
    /// Every process exited cleanly.
    pub clean_exits: bool,
    /// The process that failed, if one did.
    pub failure: Option<String>,
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// What was asked for and what was grasped.
    pub verdict: String,
}

/// Which trial a record is of: method, configuration, run seed, scene seed, query, target.
pub type TrialKey = (String, usize, u64, u64, String, String);

impl TrialRecord {
    /// The record of trial `configuration` (`c`) of `method`, which came to `o`.
    pub fn of(
        method: &str,
        configuration: usize,
        seed: u64,
        c: &EvalConfiguration,
        o: &TrialOutcome,
    ) -> Self {
        Self {
            method: method.to_owned(),
            configuration,
            seed,
            scene_seed: c.scene_seed,
            query: c.query.clone(),
            target: c.target_name.clone(),
            success: o.success,
            correct: o.correct,
            grounding_correct: o.grounding_correct,
            questions: o.questions,
            grasped: o.grasped.clone(),
            end: o.end.clone(),
            target_lift_m: o.target_lift_m,
            clean_exits: o.clean_exits,
            failure: o.failure.clone(),
            wall_s: o.wall_s,
            verdict: o.verdict.clone(),
        }
    }

    /// Which trial it is.
    pub fn key(&self) -> TrialKey {
        key(
            &self.method,
            self.configuration,
            self.seed,
            self.scene_seed,
            &self.query,
            &self.target,
        )
    }
}

/// The key of trial `configuration` (`c`) of `method` in a run with `seed`.
pub fn key_of(method: &str, configuration: usize, seed: u64, c: &EvalConfiguration) -> TrialKey {
    key(
        method,
        configuration,
        seed,
        c.scene_seed,
        &c.query,
        &c.target_name,
    )
}

fn key(
    method: &str,
    configuration: usize,
    seed: u64,
    scene_seed: u64,
    query: &str,
    target: &str,
) -> TrialKey {
    (
        method.to_owned(),
        configuration,
        seed,
        scene_seed,
        query.to_owned(),
        target.to_owned(),
    )
}

/// Why records could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file.
    #[error("{file}: {what}")]
    Io {
        /// The file.
        file: PathBuf,
        /// What failed.
        what: String,
    },
    /// A line that is no record.
    #[error("{file}:{line}: not a trial record: {what}")]
    Parse {
        /// The file.
        file: PathBuf,
        /// Its line, 1-based.
        line: usize,
        /// Why.
        what: String,
    },
}

/// Every record of `file` (none if it does not exist yet); a line that is no record is an
/// error naming it, never skipped, but for a last line without its newline that is no record:
/// a run killed while writing it, dropped, saying so. With `repair` (the file is appended to
/// next) that line is cut off the file, and a last record without its newline gets one, so
/// the next record starts a line of its own.
pub fn read(file: &Path, repair: bool) -> Result<Vec<TrialRecord>, RecordError> {
    let io = |e: std::io::Error| RecordError::Io {
        file: file.to_owned(),
        what: e.to_string(),
    };
    let bytes = match std::fs::read(file) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io(e)),
    };
    let mut records = Vec::new();
    let mut offset = 0;
    for (k, line) in bytes.split_inclusive(|&b| b == b'\n').enumerate() {
        let start = offset;
        offset += line.len();
        if line.trim_ascii().is_empty() {
            continue;
        }
        let whole = line.ends_with(b"\n");
        match serde_json::from_slice(line) {
            Ok(record) => {
                records.push(record);
                if !whole && repair {
                    let mut f = std::fs::OpenOptions::new()
                        .append(true)
                        .open(file)
                        .map_err(io)?;
                    f.write_all(b"\n").map_err(io)?;
                }
            }
            Err(_) if !whole => {
                eprintln!(
                    "[eval] {}:{}: cut short by a run killed while writing it: dropped",
                    file.display(),
                    k + 1
                );
                if repair {
                    let f = std::fs::OpenOptions::new()
                        .write(true)
                        .open(file)
                        .map_err(io)?;
                    f.set_len(start as u64).map_err(io)?;
                }
            }
            Err(e) => {
                return Err(RecordError::Parse {
                    file: file.to_owned(),
                    line: k + 1,
                    what: e.to_string(),
                });
            }
        }
    }
    Ok(records)
}

/// Appends `record` to `file` as one line (in one write) and flushes it to the disk.
pub fn append(file: &Path, record: &TrialRecord) -> Result<(), RecordError> {
    let io = |e: std::io::Error| RecordError::Io {
        file: file.to_owned(),
        what: e.to_string(),
    };
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(file)
        .map_err(io)?;
    let mut line = serde_json::to_string(record).map_err(|e| RecordError::Io {
        file: file.to_owned(),
        what: e.to_string(),
    })?;
    line.push('\n');
    f.write_all(line.as_bytes()).map_err(io)?;
    f.sync_data().map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(configuration: usize) -> TrialRecord {
        TrialRecord {
            method: "attr".into(),
            configuration,
            seed: 1,
            scene_seed: 1000 + configuration as u64,
            query: "give me the apple".into(),
            target: "apple".into(),
            success: true,
            correct: true,
            grounding_correct: false,
            questions: 1,
            grasped: Some("apple".into()),
            end: "Grasped".into(),
            target_lift_m: 0.14,
            clean_exits: true,
            failure: None,
            wall_s: 3.2,
            verdict: "asked for the apple, got it".into(),
        }
    }

    #[test]
    fn records_appended_are_read_back_and_a_bad_line_is_named() {
        let file =
            std::env::temp_dir().join(format!("igrasp_records_{}.jsonl", std::process::id()));
        let _ = std::fs::remove_file(&file);
        assert_eq!(read(&file, false).unwrap(), [], "no file yet: no records");
        append(&file, &record(0)).unwrap();
        append(&file, &record(1)).unwrap();
        assert_eq!(read(&file, false).unwrap(), [record(0), record(1)]);
        std::fs::write(
            &file,
            format!(
                "{}\n{{\"method\": 3}}\n",
                serde_json::to_string(&record(0)).unwrap()
            ),
        )
        .unwrap();
        let e = read(&file, false).unwrap_err().to_string();
        assert!(e.contains(":2: not a trial record"), "{e}");
        let _ = std::fs::remove_file(&file);
    }

    #[test]
    fn a_last_line_cut_short_is_cut_off_and_the_next_record_starts_its_own_line() {
        let file = std::env::temp_dir().join(format!("igrasp_torn_{}.jsonl", std::process::id()));
        let whole = serde_json::to_string(&record(0)).unwrap();
        let torn = &serde_json::to_string(&record(1)).unwrap()[..40];
        let text = format!("{whole}\n{torn}");
        std::fs::write(&file, &text).unwrap();
        // Read only: the torn line is dropped, the file left as it is.
        assert_eq!(read(&file, false).unwrap(), [record(0)]);
        assert_eq!(std::fs::read_to_string(&file).unwrap(), text);
        assert_eq!(read(&file, true).unwrap(), [record(0)]);
        append(&file, &record(2)).unwrap();
        assert_eq!(read(&file, false).unwrap(), [record(0), record(2)]);
        // Killed between a record and its newline: the record counts and the next one starts
        // a line of its own.
        std::fs::write(&file, &whole).unwrap();
        assert_eq!(read(&file, true).unwrap(), [record(0)]);
        append(&file, &record(1)).unwrap();
        assert_eq!(read(&file, false).unwrap(), [record(0), record(1)]);
        let _ = std::fs::remove_file(&file);
    }
}
