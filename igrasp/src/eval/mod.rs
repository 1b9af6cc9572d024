//! `igrasp eval`: the paper's Table III on the fake robot. Every configuration runs through the
//! whole system ([`crate::eval::trial`]); the summary has success / trials (the target lifted, from
//! the world's truth), accuracy (the decided object was the target), mean questions, and the
//! grounding-only accuracy (grasping the argmax of the initial belief).

pub mod configurations;
pub mod record;
pub mod trial;

use crate::arguments::ArgumentError;
use crate::arm_backend::ArmBackend;
use crate::eval::configurations::{EvalConfiguration, EvalConfigurations, generate};
use crate::eval::record::TrialRecord;
use crate::eval::trial::{TrialOptions, run_trial};
use crate::interrupt::Interrupt;
use serde_json::{Value, json};
use std::path::PathBuf;
use std::time::Duration;

/// Default wall-clock limit of one trial, s.
pub const TRIAL_TIMEOUT_S: f64 = 240.0;

/// The methods of Table III, in its row order.
pub const METHODS: [&str; 5] = ["randask", "reg", "fetch", "ingress", "attr"];

/// `igrasp eval`'s arguments.
#[derive(Debug, Clone, clap::Args)]
pub struct EvalArgs {
    /// Configurations generated from --seed (default 10; with --all and neither this nor
    /// --configurations, the versioned 70 of config/eval_configurations.toml).
    #[arg(long, conflicts_with = "configurations")]
    pub configs: Option<usize>,
    /// Seed of the generated configurations and of the users' answers.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Read the configurations from this file (e.g. config/eval_configurations.toml).
    #[arg(long, value_name = "FILE")]
    pub configurations: Option<PathBuf>,
    /// Write the generated configurations to this file and exit.
    #[arg(long, value_name = "FILE")]
    pub write_configurations: Option<PathBuf>,
    /// The method under test.
    #[arg(long, default_value = "attr", value_parser = clap::builder::PossibleValuesParser::new(METHODS))]
    pub method: String,
    /// Every method on the same configurations, and a markdown table.
    #[arg(long)]
    pub all: bool,
    /// Run the fake arm on the real-time clock instead of lockstep.
    #[arg(long)]
    pub realtime: bool,
    /// The controller's backend: the fake arm over iceoryx2, or the same world behind the
    /// Franka Control Interface on loopback.
    #[arg(long, value_enum, default_value_t = ArmBackend::Shm)]
    pub backend: ArmBackend,
    /// Wall-clock limit of one trial, s.
    #[arg(long, default_value_t = TRIAL_TIMEOUT_S)]
    pub trial_timeout_s: f64,
    /// Keep every trial's process logs under this folder.
    #[arg(long, value_name = "DIR")]
    pub log_dir: Option<PathBuf>,
    /// Write every trial's pictures (camera with boxes, belief bars, joints, verdict) under
    /// this folder, one folder a trial, named on its progress line.
    #[arg(long, value_name = "DIR")]
    pub pictures: Option<PathBuf>,
    /// TOML file overriding any subset of the defaults, for every process.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Directory of the process binaries (default: the launcher's own).
    #[arg(long, value_name = "DIR")]
    pub bin_dir: Option<PathBuf>,
    /// Print one JSON object on the last line (the only output format).
    #[arg(long)]
    pub json: bool,
    /// Append each trial's outcome to this file as one JSON line the moment it ends (a run
    /// killed meanwhile keeps what it measured).
    #[arg(long, value_name = "FILE.jsonl")]
    pub out: Option<PathBuf>,
    /// Run only the trials not yet in this file (written by --out), appending the rest to it
    /// unless --out names another; the summary counts the trials of this run's plan in it too.
    #[arg(long, value_name = "FILE.jsonl")]
    pub resume: Option<PathBuf>,
}

/// Why an evaluation could not run.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// An argument.
    #[error(transparent)]
    Argument(#[from] crate::arguments::ArgumentError),
    /// A file or folder of the run could not be written.
    #[error("{}: {source}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The built-in catalog of objects is broken.
    #[error(transparent)]
    Catalog(#[from] sim::CatalogError),
    /// The configurations.
    #[error(transparent)]
    Configurations(#[from] crate::eval::configurations::ConfigurationsError),
    /// A trial could not start.
    #[error(transparent)]
    Trial(#[from] crate::eval::trial::TrialError),
    /// Configuration.
    #[error(transparent)]
    Config(#[from] igrasp_config::ConfigError),
    /// The trial records of --out or --resume.
    #[error(transparent)]
    Records(#[from] crate::eval::record::RecordError),
}

/// The summary of one method over the configurations.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodSummary {
    /// The method.
    pub method: String,
    /// Trials run.
    pub trials: usize,
    /// Trials whose target was lifted.
    pub successes: usize,
    /// Trials whose decided object was the target.
    pub correct: usize,
    /// Trials whose initial belief's argmax was the target.
    pub grounding_correct: usize,
    /// Questions over all trials.
    pub questions: u64,
    /// Trials in which a process did not exit cleanly.
    pub unclean: usize,
}

impl MethodSummary {
    fn of(method: &str, records: &[&TrialRecord]) -> Self {
        let count = |f: fn(&TrialRecord) -> bool| records.iter().filter(|o| f(o)).count();
        Self {
            method: method.to_owned(),
            trials: records.len(),
            successes: count(|o| o.success),
            correct: count(|o| o.correct),
            grounding_correct: count(|o| o.grounding_correct),
            questions: records.iter().map(|o| u64::from(o.questions)).sum(),
            unclean: count(|o| !o.clean_exits),
        }
    }

    fn ratio(&self, n: usize) -> f64 {
        if self.trials == 0 {
            0.0
        } else {
            n as f64 / self.trials as f64
        }
    }

    /// The JSON object of the summary.
    pub fn to_json(&self) -> Value {
        json!({
            "method": self.method,
            "trials": self.trials,
            "successes": self.successes,
            "success_rate": self.ratio(self.successes),
            "accuracy": self.ratio(self.correct),
            "mean_questions": self.mean_questions(),
            "grounding_only_accuracy": self.ratio(self.grounding_correct),
            "unclean_exits": self.unclean,
        })
    }

    /// A row of the markdown table.
    fn markdown_row(&self) -> String {
        format!(
            "| {} | {} / {} | {:.1} % | {:.2} |",
            self.method,
            self.successes,
            self.trials,
            100.0 * self.ratio(self.correct),
            self.mean_questions()
        )
    }

    fn mean_questions(&self) -> f64 {
        if self.trials == 0 {
            0.0
        } else {
            self.questions as f64 / self.trials as f64
        }
    }
}

/// `igrasp profile`'s arguments.
#[derive(Debug, Clone, clap::Args)]
pub struct ProfileArgs {
    /// Episodes (generated configurations) to run.
    #[arg(long, default_value_t = 5)]
    pub episodes: usize,
    /// Seed of the configurations.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the raw trail here as CSV (episode,stage,latency_ns).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Run the fake arm in lockstep (faster; the loop jitter is then not the robot's).
    #[arg(long)]
    pub lockstep: bool,
    /// The method under test.
    #[arg(long, default_value = "attr", value_parser = clap::builder::PossibleValuesParser::new(METHODS))]
    pub method: String,
    /// TOML file overriding any subset of the defaults, for every process.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Directory of the process binaries (default: the launcher's own).
    #[arg(long, value_name = "DIR")]
    pub bin_dir: Option<PathBuf>,
    /// Print one JSON object on the last line (the only output format).
    #[arg(long)]
    pub json: bool,
}

/// Runs the profile: the markdown table and the JSON line.
/// A signal (`interrupt`) ends the episode under way, which counts for nothing, and the run.
pub fn profile(
    args: &ProfileArgs,
    bin_dir: PathBuf,
    interrupt: &Interrupt,
) -> Result<(String, Value), EvalError> {
    let mut samples = Vec::new();
    let mut outcomes = Vec::new();
    for (k, c) in generated(args.config.as_deref(), args.episodes, args.seed)?
        .iter()
        .enumerate()
    {
        let options = TrialOptions {
            method: args.method.clone(),
            bin_dir: bin_dir.clone(),
            config_file: args.config.clone(),
            lockstep: args.lockstep,
            backend: ArmBackend::Shm,
            timeout: Duration::from_secs_f64(TRIAL_TIMEOUT_S),
            seed: args.seed,
            log_dir: None,
            pictures: None,
            profile: true,
        };
        if interrupt.requested() {
            break;
        }
        let o = run_trial(
            c,
            &options,
            &format!("pf{}_{k}_", std::process::id()),
            interrupt,
        )?;
        if o.interrupted {
            eprintln!(
                "[profile] episode {}: ended by a signal; not counted",
                k + 1
            );
            break;
        }
        eprintln!(
            "[profile] episode {}/{}: \"{}\": {} ({} samples); {}{}",
            k + 1,
            args.episodes,
            c.query,
            if o.success { "success" } else { "FAILURE" },
            o.trails.len(),
            o.verdict,
            o.failure
                .as_ref()
                .map_or(String::new(), |f| format!(" [{f}]"))
        );
        samples.extend(o.trails.iter().map(|s| (k, *s)));
        outcomes.push(o);
    }
    if let Some(file) = &args.csv {
        std::fs::write(file, crate::latency_profile::csv(&samples)).map_err(|source| {
            EvalError::Write {
                path: file.clone(),
                source,
            }
        })?;
    }
    let (table, stages) = crate::latency_profile::summarise(&samples);
    let json = json!({
        "episodes": outcomes.len(),
        "interrupted": interrupt.name(),
        "successes": outcomes.iter().filter(|o| o.success).count(),
        "clock": if args.lockstep { "lockstep" } else { "realtime" },
        "stages": stages,
    });
    Ok((table, json))
}

/// The configurations the arguments name.
pub fn chosen_configurations(args: &EvalArgs) -> Result<Vec<EvalConfiguration>, EvalError> {
    let catalog = sim::Catalog::builtin()?;
    if let Some(file) = &args.configurations {
        return Ok(EvalConfigurations::load(file, &catalog)?.configuration);
    }
    if args.all && args.configs.is_none() {
        return Ok(EvalConfigurations::versioned(&catalog)?.configuration);
    }
    generated(
        args.config.as_deref(),
        args.configs.unwrap_or(10),
        args.seed,
    )
}

/// `n` configurations generated from `seed` for the camera of the configuration `config_file`.
fn generated(
    config_file: Option<&std::path::Path>,
    n: usize,
    seed: u64,
) -> Result<Vec<EvalConfiguration>, EvalError> {
    if n == 0 {
        return Err(ArgumentError::new("--configs", "(or --episodes) must be at least 1").into());
    }
    let catalog = sim::Catalog::builtin()?;
    let config = igrasp_config::Config::load_for_process(config_file)?;
    let header = sim::frame_header(&config.camera);
    let camera = shm_types::PinholeCamera::of(&header);
    Ok(generate(
        &catalog,
        &camera,
        [header.width, header.height],
        n,
        seed,
    ))
}

/// Runs the evaluation; prints progress to stderr as it goes. Returns the JSON line and the
/// markdown table (for --all). A signal (`interrupt`) ends the trial under way, which counts for
/// nothing, and the run: the summary is of the trials that completed (and says so).
pub fn run(
    args: &EvalArgs,
    bin_dir: PathBuf,
    interrupt: &Interrupt,
) -> Result<(Value, Option<String>), EvalError> {
    if !(args.trial_timeout_s.is_finite() && args.trial_timeout_s > 0.0) {
        return Err(ArgumentError::new(
            "--trial-timeout-s",
            format!("{} must be a positive number", args.trial_timeout_s),
        )
        .into());
    }
    let configurations = chosen_configurations(args)?;
    let methods: Vec<&str> = if args.all {
        METHODS.to_vec()
    } else {
        vec![args.method.as_str()]
    };
    let out = args.out.as_ref().or(args.resume.as_ref());
    let mut records: Vec<TrialRecord> = match &args.resume {
        // Repaired only if this run appends to it: another run may be writing any other.
        Some(file) => record::read(file, Some(file) == out)?,
        None => Vec::new(),
    };
    if let Some(file) = out.filter(|&f| Some(f) != args.resume.as_ref()) {
        // Appended to: its last line is made whole first.
        record::read(file, true)?;
    }
    // Records of other trials (another seed, configurations changed since) are not this run's.
    let planned: std::collections::HashSet<_> = methods
        .iter()
        .flat_map(|m| {
            let configurations = &configurations;
            configurations
                .iter()
                .enumerate()
                .map(move |(k, c)| record::key_of(m, k, args.seed, c))
        })
        .collect();
    records.retain(|r| planned.contains(&r.key()));
    let done: std::collections::HashSet<_> = records.iter().map(TrialRecord::key).collect();
    'methods: for method in &methods {
        for (k, c) in configurations.iter().enumerate() {
            if done.contains(&record::key_of(method, k, args.seed, c)) {
                continue;
            }
            if interrupt.requested() {
                break 'methods;
            }
            let log_dir = args
                .log_dir
                .as_ref()
                .map(|d| d.join(format!("{method}_{k:03}")));
            let pictures = args
                .pictures
                .as_ref()
                .map(|d| d.join(format!("{method}_{k:03}")));
            if let Some(d) = &log_dir {
                std::fs::create_dir_all(d).map_err(|source| EvalError::Write {
                    path: d.clone(),
                    source,
                })?;
            }
            let options = TrialOptions {
                method: (*method).to_owned(),
                bin_dir: bin_dir.clone(),
                config_file: args.config.clone(),
                lockstep: !args.realtime,
                backend: args.backend,
                timeout: Duration::from_secs_f64(args.trial_timeout_s),
                seed: args.seed,
                log_dir,
                pictures: pictures.clone(),
                profile: false,
            };
            let prefix = format!("ev{}_{k}_", std::process::id());
            let o = run_trial(c, &options, &prefix, interrupt)?;
            if o.interrupted {
                eprintln!(
                    "[eval] {method} {}/{}: ended by {}; not counted",
                    k + 1,
                    configurations.len(),
                    interrupt.name().unwrap_or("a signal")
                );
                break 'methods;
            }
            eprintln!(
                "[eval] {method} {}/{}: seed {} \"{}\" (target {}): {}, decided {}, target rose {:.3} m, {} questions, {:.1} s{}",
                k + 1,
                configurations.len(),
                c.scene_seed,
                c.query,
                c.target_name,
                if o.success { "success" } else { "FAILURE" },
                o.grasped.as_deref().unwrap_or("nothing"),
                o.target_lift_m,
                o.questions,
                o.wall_s,
                match (&o.end[..], &o.failure) {
                    ("Grasped", None) => String::new(),
                    (end, None) => format!(" [{end}]"),
                    (end, Some(f)) => format!(" [{end}; {f}]"),
                }
            );
            eprintln!("[eval]   {}", o.verdict);
            if let Some(d) = &pictures {
                eprintln!("[eval]   pictures in {}", d.display());
            }
            let record = TrialRecord::of(method, k, args.seed, c, &o);
            if let Some(file) = out {
                record::append(file, &record)?;
            }
            records.push(record);
        }
    }
    let of_method = |m: &str| -> Vec<&TrialRecord> {
        let mut mine: Vec<_> = records.iter().filter(|r| r.method == m).collect();
        mine.sort_by_key(|r| r.configuration);
        mine
    };
    let summaries: Vec<MethodSummary> = methods
        .iter()
        .map(|m| MethodSummary::of(m, &of_method(m)))
        .collect();
    let trials: Vec<&TrialRecord> = methods.iter().flat_map(|m| of_method(m)).collect();
    let interrupted = interrupt.name();
    let clock = if args.realtime {
        "realtime"
    } else {
        "lockstep"
    };
    if !args.all {
        let mut json = summaries[0].to_json();
        json["clock"] = json!(clock);
        json["backend"] = json!(args.backend.name());
        json["seed"] = json!(args.seed);
        json["trial_outcomes"] = json!(trials);
        json["interrupted"] = json!(interrupted);
        return Ok((json, None));
    }
    let grounding = summaries
        .first()
        .map_or(0.0, |s| s.ratio(s.grounding_correct));
    let mut table =
        String::from("| method | success / trials | accuracy | questions |\n|---|---|---|---|\n");
    table.push_str(&format!(
        "| grounding only | - | {:.1} % | 0 |\n",
        100.0 * grounding
    ));
    for s in &summaries {
        table.push_str(&s.markdown_row());
        table.push('\n');
    }
    let json = json!({
        "methods": summaries.iter().map(MethodSummary::to_json).collect::<Vec<_>>(),
        "grounding_only_accuracy": grounding,
        "trials": configurations.len(),
        "clock": clock,
        "backend": args.backend.name(),
        "seed": args.seed,
        "trial_outcomes": trials,
        "interrupted": interrupted,
    });
    Ok((json, Some(table)))
}
