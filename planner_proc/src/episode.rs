//! Episodes: one disambiguation problem per JSON line.
//!
//! `{"id": "e1", "target": 2, "objects": [{"score": 0.31, "color": [10 numbers >= 0],
//! "center": [u, v], "true_color": "red", "true_location": "top-left"}, ...]}`
//!
//! `center` is in normalised image coordinates (u right, v down, each in [0, 1]);
//! `true_location` defaults to the cell holding the centre. Attributes beyond colour and
//! location (configured in `[[planner.attributes]]`) come as `"attributes": {"size": [m numbers]}`
//! and `"true_attributes": {"size": "large"}`. A malformed line is refused with its line number
//! and the field.

use igrasp_config::AttributeConfig;
use serde_json::{Map, Value, json};
use shm_types::vocabulary::location_cell;
use shm_types::{COLORS, LOCATIONS, MAX_OBJECTS, N_COLORS};

/// Why an episode line was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}: {field}: {message}")]
pub struct EpisodeError {
    /// The file.
    pub file: String,
    /// 1-based line number.
    pub line: usize,
    /// The offending field (`objects[3].color`), or `line` for the line as a whole.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

/// One candidate object of an episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeObject {
    /// Grounding score s(x | q), any real number.
    pub score: f64,
    /// Colour probabilities in [`COLORS`] order, each >= 0.
    pub color: [f64; N_COLORS],
    /// Centre (u, v), normalised image coordinates.
    pub center: [f64; 2],
    /// The object's true colour (index into [`COLORS`]).
    pub true_color: usize,
    /// The object's true location (index into [`LOCATIONS`]).
    pub true_location: usize,
    /// Rows and true values of the configured attributes beyond colour and location, by name.
    pub extra: Vec<ExtraAttribute>,
}

/// An attribute beyond colour and location, for one object.
#[derive(Debug, Clone, PartialEq)]
pub struct ExtraAttribute {
    /// Attribute name.
    pub name: String,
    /// Weights over the attribute's values, each >= 0.
    pub row: Vec<f64>,
    /// Index of the true value.
    pub truth: usize,
}

/// One episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    /// Identifier.
    pub id: String,
    /// Index of the user's target in `objects`.
    pub target: usize,
    /// The candidates.
    pub objects: Vec<EpisodeObject>,
}

impl Episode {
    /// The episode as one JSON line (the inverse of [`parse_episodes`]).
    pub fn to_json_line(&self) -> String {
        let objects: Vec<Value> = self
            .objects
            .iter()
            .map(|o| {
                let mut v = json!({
                    "score": o.score,
                    "color": o.color.to_vec(),
                    "center": o.center.to_vec(),
                    "true_color": COLORS[o.true_color],
                    "true_location": LOCATIONS[o.true_location],
                });
                if !o.extra.is_empty() {
                    v["attributes"] = o
                        .extra
                        .iter()
                        .map(|e| (e.name.clone(), json!(e.row)))
                        .collect::<Map<_, _>>()
                        .into();
                    v["true_attributes"] = o
                        .extra
                        .iter()
                        .map(|e| (e.name.clone(), json!(e.truth)))
                        .collect::<Map<_, _>>()
                        .into();
                }
                v
            })
            .collect();
        json!({"id": self.id, "target": self.target, "objects": objects}).to_string()
    }
}

struct LineParser<'a> {
    file: &'a str,
    line: usize,
}

impl LineParser<'_> {
    fn error(&self, field: &str, message: impl Into<String>) -> EpisodeError {
        EpisodeError {
            file: self.file.to_owned(),
            line: self.line,
            field: field.to_owned(),
            message: message.into(),
        }
    }

    fn get<'v>(
        &self,
        object: &'v Map<String, Value>,
        field: &str,
        key: &str,
    ) -> Result<&'v Value, EpisodeError> {
        object.get(key).ok_or_else(|| self.error(field, "missing"))
    }

    fn number(&self, v: &Value, field: &str) -> Result<f64, EpisodeError> {
        v.as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| self.error(field, format!("expected a finite number, found {v}")))
    }

    fn numbers(
        &self,
        v: &Value,
        field: &str,
        len: Option<usize>,
        min: f64,
        max: f64,
    ) -> Result<Vec<f64>, EpisodeError> {
        let items = v
            .as_array()
            .ok_or_else(|| self.error(field, format!("expected an array of numbers, found {v}")))?;
        if let Some(len) = len
            && items.len() != len
        {
            return Err(self.error(
                field,
                format!("expected {len} numbers, found {}", items.len()),
            ));
        }
        items
            .iter()
            .enumerate()
            .map(|(k, item)| {
                let x = self.number(item, &format!("{field}[{k}]"))?;
                if x < min || x > max {
                    return Err(self.error(
                        &format!("{field}[{k}]"),
                        format!("{x} is outside [{min}, {max}]"),
                    ));
                }
                Ok(x)
            })
            .collect()
    }

    fn word(
        &self,
        v: &Value,
        field: &str,
        vocabulary: &[impl AsRef<str>],
    ) -> Result<usize, EpisodeError> {
        let s = v
            .as_str()
            .ok_or_else(|| self.error(field, format!("expected a string, found {v}")))?;
        vocabulary
            .iter()
            .position(|w| w.as_ref() == s)
            .ok_or_else(|| {
                let words: Vec<&str> = vocabulary.iter().map(AsRef::as_ref).collect();
                self.error(
                    field,
                    format!("unknown value {s:?}; expected one of {words:?}"),
                )
            })
    }

    fn object(
        &self,
        v: &Value,
        i: usize,
        extras: &[&AttributeConfig],
    ) -> Result<EpisodeObject, EpisodeError> {
        let field = |k: &str| format!("objects[{i}].{k}");
        let o = v
            .as_object()
            .ok_or_else(|| self.error(&format!("objects[{i}]"), "expected an object"))?;
        const KEYS: [&str; 7] = [
            "score",
            "color",
            "center",
            "true_color",
            "true_location",
            "attributes",
            "true_attributes",
        ];
        if let Some(unknown) = o.keys().find(|k| !KEYS.contains(&k.as_str())) {
            return Err(self.error(
                &field(unknown),
                format!("unknown field; expected one of {KEYS:?}"),
            ));
        }
        let score = self.number(self.get(o, &field("score"), "score")?, &field("score"))?;
        let color_values = self.numbers(
            self.get(o, &field("color"), "color")?,
            &field("color"),
            Some(N_COLORS),
            0.0,
            f64::MAX,
        )?;
        let c = self.numbers(
            self.get(o, &field("center"), "center")?,
            &field("center"),
            Some(2),
            0.0,
            1.0,
        )?;
        let true_color = self.word(
            self.get(o, &field("true_color"), "true_color")?,
            &field("true_color"),
            &COLORS,
        )?;
        let true_location = match o.get("true_location") {
            Some(v) => self.word(v, &field("true_location"), &LOCATIONS)?,
            None => location_cell(c[0], c[1]),
        };
        let mut extra = Vec::with_capacity(extras.len());
        for a in extras {
            let rows = o.get("attributes").and_then(Value::as_object);
            let truths = o.get("true_attributes").and_then(Value::as_object);
            let row_field = field(&format!("attributes.{}", a.name));
            let truth_field = field(&format!("true_attributes.{}", a.name));
            let row_value = rows
                .and_then(|r| r.get(&a.name))
                .ok_or_else(|| self.error(&row_field, "missing (the attribute is configured)"))?;
            let row = self.numbers(row_value, &row_field, Some(a.values.len()), 0.0, f64::MAX)?;
            let truth_value = truths
                .and_then(|t| t.get(&a.name))
                .ok_or_else(|| self.error(&truth_field, "missing (the attribute is configured)"))?;
            let truth = match truth_value.as_u64() {
                Some(k) if (k as usize) < a.values.len() => k as usize,
                _ => self.word(truth_value, &truth_field, &a.values)?,
            };
            extra.push(ExtraAttribute {
                name: a.name.clone(),
                row,
                truth,
            });
        }
        let mut color = [0.0; N_COLORS];
        color.copy_from_slice(&color_values);
        Ok(EpisodeObject {
            score,
            color,
            center: [c[0], c[1]],
            true_color,
            true_location,
            extra,
        })
    }

    fn episode(&self, text: &str, extras: &[&AttributeConfig]) -> Result<Episode, EpisodeError> {
        let v: Value =
            serde_json::from_str(text).map_err(|e| self.error("line", format!("not JSON: {e}")))?;
        let root = v
            .as_object()
            .ok_or_else(|| self.error("line", "expected a JSON object"))?;
        let id = match self.get(root, "id", "id")? {
            Value::String(s) => s.clone(),
            Value::Number(n) => n.to_string(),
            other => return Err(self.error("id", format!("expected a string, found {other}"))),
        };
        let objects = self
            .get(root, "objects", "objects")?
            .as_array()
            .ok_or_else(|| self.error("objects", "expected an array"))?;
        if objects.is_empty() || objects.len() > MAX_OBJECTS {
            return Err(self.error(
                "objects",
                format!("{} objects; allowed 1 to {MAX_OBJECTS}", objects.len()),
            ));
        }
        let target_value = self.get(root, "target", "target")?;
        let target = target_value.as_u64().ok_or_else(|| {
            self.error(
                "target",
                format!("expected an object index, found {target_value}"),
            )
        })? as usize;
        if target >= objects.len() {
            return Err(self.error(
                "target",
                format!("{target} is out of range for {} objects", objects.len()),
            ));
        }
        let objects = objects
            .iter()
            .enumerate()
            .map(|(i, o)| self.object(o, i, extras))
            .collect::<Result<_, _>>()?;
        Ok(Episode {
            id,
            target,
            objects,
        })
    }
}

/// Parses JSON-lines episodes (blank lines are skipped). `file` names the source in errors;
/// `attributes` is the planner's attribute list, whose entries beyond colour and location the
/// episodes must provide.
pub fn parse_episodes(
    file: &str,
    text: &str,
    attributes: &[AttributeConfig],
) -> Result<Vec<Episode>, EpisodeError> {
    let extras: Vec<&AttributeConfig> = attributes
        .iter()
        .filter(|a| a.name != "color" && a.name != "location")
        .collect();
    let mut episodes = Vec::new();
    for (k, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        episodes.push(LineParser { file, line: k + 1 }.episode(line, &extras)?);
    }
    if episodes.is_empty() {
        return Err(EpisodeError {
            file: file.to_owned(),
            line: 0,
            field: "file".to_owned(),
            message: "no episodes".to_owned(),
        });
    }
    Ok(episodes)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"{"id": "e1", "target": 1, "objects": [{"score": 0.3, "color": [0,0,1,0,0,0,0,0,0,0], "center": [0.1, 0.1], "true_color": "red", "true_location": "top-left"}, {"score": -0.5, "color": [0,0,0,0,1,0,0,0,0,0], "center": [0.9, 0.9], "true_color": "green"}]}"#;

    fn attributes() -> Vec<AttributeConfig> {
        igrasp_config::Config::defaults()
            .unwrap()
            .planner
            .attributes
    }

    fn error_of(line: &str) -> EpisodeError {
        let text = format!("{GOOD}\n{line}\n");
        parse_episodes("ep.jsonl", &text, &attributes()).unwrap_err()
    }

    #[test]
    fn parses_and_round_trips() {
        let e = parse_episodes("ep.jsonl", GOOD, &attributes()).unwrap();
        assert_eq!(e[0].target, 1);
        assert_eq!(
            e[0].objects[1].true_location, 8,
            "defaults to the cell holding the centre"
        );
        assert_eq!(
            parse_episodes("ep.jsonl", &e[0].to_json_line(), &attributes()).unwrap(),
            e
        );
    }

    #[test]
    fn malformed_lines_name_line_and_field() {
        let cases = [
            (
                GOOD.replace("[0,0,1,0,0,0,0,0,0,0]", "[0,0,1,0,0,0,0,0,0]"),
                "objects[0].color",
                "expected 10 numbers, found 9",
            ),
            (
                GOOD.replace("\"target\": 1", "\"target\": 2"),
                "target",
                "2 is out of range for 2 objects",
            ),
            (
                GOOD.replace("\"red\"", "\"teal\""),
                "objects[0].true_color",
                "unknown value \"teal\"",
            ),
            (
                GOOD.replace("[0.9, 0.9]", "[0.9, -0.1]"),
                "objects[1].center[1]",
                "outside [0, 1]",
            ),
            (
                GOOD.replace("[0,0,0,0,1,0,0,0,0,0]", "[0,0,0,0,1,0,0,-2,0,0]"),
                "objects[1].color[7]",
                "outside",
            ),
            (
                GOOD.replace("\"score\": 0.3", "\"score\": NaN"),
                "line",
                "not JSON",
            ),
            (
                GOOD.replace("\"score\": 0.3", "\"score\": \"high\""),
                "objects[0].score",
                "expected a finite number",
            ),
            (
                GOOD.replace(
                    "\"true_location\": \"top-left\"",
                    "\"true_location\": \"left\"",
                ),
                "objects[0].true_location",
                "unknown value",
            ),
            (
                GOOD.replace("\"score\": 0.3,", "\"scor\": 0.3,"),
                "objects[0].scor",
                "unknown field",
            ),
            (
                GOOD.replace("\"score\": -0.5,", ""),
                "objects[1].score",
                "missing",
            ),
        ];
        for (line, field, message) in cases {
            let e = error_of(&line);
            assert_eq!((e.line, e.field.as_str()), (2, field), "{e}");
            assert!(e.message.contains(message), "{e}");
            assert!(e.to_string().starts_with("ep.jsonl:2: "), "{e}");
        }
    }

    #[test]
    fn too_many_objects_are_refused() {
        let object = r#"{"score": 0.1, "color": [1,0,0,0,0,0,0,0,0,0], "center": [0.5, 0.5], "true_color": "white"}"#;
        let line = format!(
            r#"{{"id": "big", "target": 0, "objects": [{}]}}"#,
            vec![object; 33].join(",")
        );
        let e = parse_episodes("ep.jsonl", &line, &attributes()).unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (1, "objects"));
        assert!(e.message.contains("33 objects"), "{e}");
    }

    #[test]
    fn configured_extra_attributes_are_required_and_read() {
        let mut attrs = attributes();
        attrs.push(AttributeConfig {
            name: "size".into(),
            values: vec!["small".into(), "large".into()],
        });
        let e = parse_episodes("ep.jsonl", GOOD, &attrs).unwrap_err();
        assert_eq!(e.field, "objects[0].attributes.size");
        let with_size = GOOD
            .replace("\"true_location\": \"top-left\"}", "\"true_location\": \"top-left\", \"attributes\": {\"size\": [0.9, 0.1]}, \"true_attributes\": {\"size\": \"small\"}}")
            .replace("\"true_color\": \"green\"}", "\"true_color\": \"green\", \"attributes\": {\"size\": [0.2, 0.8]}, \"true_attributes\": {\"size\": \"large\"}}");
        let e = parse_episodes("ep.jsonl", &with_size, &attrs).unwrap();
        assert_eq!(e[0].objects[1].extra[0].truth, 1);
        assert_eq!(
            parse_episodes("ep.jsonl", &e[0].to_json_line(), &attrs).unwrap(),
            e
        );
    }
}
