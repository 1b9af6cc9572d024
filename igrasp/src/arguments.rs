//! Command-line values the launcher parses itself, and the error that names the argument.

/// A command-line argument that cannot be used: which one, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{argument}: {why}")]
pub struct ArgumentError {
    /// The argument, as typed (`--at`).
    pub argument: &'static str,
    /// What is wrong with its value.
    pub why: String,
}

impl ArgumentError {
    /// `argument` is wrong because of `why`.
    pub fn new(argument: &'static str, why: impl Into<String>) -> Self {
        Self {
            argument,
            why: why.into(),
        }
    }
}

/// Parses `N` comma-separated finite numbers given to `argument`; `what` says what they are
/// ("x,y,z in metres").
pub fn parse_numbers<const N: usize>(
    argument: &'static str,
    text: &str,
    what: &str,
) -> Result<[f64; N], ArgumentError> {
    let values: Result<Vec<f64>, _> = text.split(',').map(|s| s.trim().parse::<f64>()).collect();
    let values = values.map_err(|e| ArgumentError::new(argument, format!("{text:?}: {e}")))?;
    let parsed: [f64; N] = values.as_slice().try_into().map_err(|_| {
        ArgumentError::new(
            argument,
            format!("needs {N} comma-separated {what}, got {}", values.len()),
        )
    })?;
    if let Some(i) = parsed.iter().position(|v| !v.is_finite()) {
        return Err(ArgumentError::new(
            argument,
            format!("value {} is not finite", i + 1),
        ));
    }
    Ok(parsed)
}

/// Parses "x,y,z" given to `--at`, m.
pub fn parse_point(text: &str) -> Result<[f64; 3], ArgumentError> {
    parse_numbers("--at", text, "coordinates x,y,z in metres")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_counted_parsed_and_finite() {
        assert_eq!(parse_point("0.5, 0,0.2"), Ok([0.5, 0.0, 0.2]));
        let two = parse_point("1,2").unwrap_err();
        assert_eq!(
            two.to_string(),
            "--at: needs 3 comma-separated coordinates x,y,z in metres, got 2"
        );
        assert!(parse_point("1,x,2").unwrap_err().why.contains("\"1,x,2\""));
        assert_eq!(
            parse_numbers::<2>("--q", "1,inf", "angles")
                .unwrap_err()
                .why,
            "value 2 is not finite"
        );
    }
}
