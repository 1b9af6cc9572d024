//! The one place where samples read from shared memory are checked.
//!
//! Every consumer passes what it reads through a [`Gate`]: a sample that fails [`Validate`] is
//! counted, logged (rate-limited, so a flood of garbage cannot flood the log) and dropped. The
//! checks allocate nothing, so a gate may sit on the 1 kHz path.

use core::fmt;

/// Why a sample was rejected. Names the offending field; allocation-free.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum Rejection {
    /// A count field is larger than the capacity of the array it counts.
    #[error("{field} = {value} exceeds its capacity {max}")]
    CountOutOfRange {
        /// Dotted path of the field.
        field: &'static str,
        /// The value read.
        value: u64,
        /// The largest allowed value.
        max: u64,
    },
    /// A float is NaN or infinite.
    #[error("{field}[{index}] is not finite")]
    NonFinite {
        /// Dotted path of the field.
        field: &'static str,
        /// Element index inside the field (0 for a scalar); for per-object fields the object index.
        index: u32,
    },
    /// A float is finite but outside the range its meaning allows (a probability above 1, say).
    #[error("{field}[{index}] = {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// Dotted path of the field.
        field: &'static str,
        /// Element index inside the field (0 for a scalar).
        index: u32,
        /// The value read.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// An index into a vocabulary or an object table is out of range.
    #[error("{field} = {value} is not an index below {len}")]
    IndexOutOfRange {
        /// Dotted path of the field.
        field: &'static str,
        /// The index read.
        value: u64,
        /// The length of what it indexes.
        len: u64,
    },
    /// A text field is not valid UTF-8.
    #[error("{field} is not UTF-8 (valid up to byte {valid_up_to})")]
    InvalidUtf8 {
        /// Dotted path of the field.
        field: &'static str,
        /// Length of the longest valid prefix.
        valid_up_to: u32,
    },
    /// A code field (an enum on the wire) holds an unknown value.
    #[error("{field} = {value} is not a known code")]
    UnknownCode {
        /// Dotted path of the field.
        field: &'static str,
        /// The code read.
        value: u32,
    },
    /// A slice payload does not have the length its header implies.
    #[error("payload is {actual} bytes, header implies {expected}")]
    PayloadLength {
        /// Bytes the header implies.
        expected: u64,
        /// Bytes received.
        actual: u64,
    },
    /// A quaternion is not of unit length.
    #[error("{field} is not a unit quaternion (norm {norm})")]
    NotUnitQuaternion {
        /// Dotted path of the field.
        field: &'static str,
        /// Its norm.
        norm: f64,
    },
}

impl Rejection {
    /// The same rejection naming element `index` (a joint, an object) instead of the index the
    /// check saw, for checks run on one element at a time.
    pub fn at_index(self, index: usize) -> Rejection {
        let index = index as u32;
        match self {
            Rejection::NonFinite { field, .. } => Rejection::NonFinite { field, index },
            Rejection::OutOfRange {
                field,
                value,
                min,
                max,
                ..
            } => Rejection::OutOfRange {
                field,
                index,
                value,
                min,
                max,
            },
            other => other,
        }
    }
}

/// A wire type that can check itself. Implementations must not allocate or panic.
pub trait Validate {
    /// Checks every field that a reader could misinterpret.
    fn validate(&self) -> Result<(), Rejection>;
}

/// Admits valid samples of one stream and counts the rejected ones.
#[derive(Debug)]
pub struct Gate {
    stream: &'static str,
    accepted: u64,
    rejected: u64,
    last_rejection: Option<Rejection>,
    logging: bool,
}

impl Gate {
    /// A gate for the stream named `stream` (used in log lines).
    pub const fn new(stream: &'static str) -> Self {
        Self {
            stream,
            accepted: 0,
            rejected: 0,
            last_rejection: None,
            logging: true,
        }
    }

    /// Whether rejections are logged (the 1st, 2nd, 4th, ...); off for gates on a real-time
    /// thread, whose counts are reported elsewhere.
    pub fn set_logging(&mut self, on: bool) {
        self.logging = on;
    }

    /// Returns the sample if it is valid; otherwise counts and logs the rejection and returns
    /// `None`. Logs the 1st, 2nd, 4th, 8th, ... rejection so a hostile writer cannot flood the log.
    pub fn admit<'a, T: Validate + ?Sized>(&mut self, sample: &'a T) -> Option<&'a T> {
        self.check(sample.validate()).then_some(sample)
    }

    /// Counts the outcome of a validation done elsewhere (for samples whose check needs more than
    /// the sample itself, such as a camera header and its payload). Returns whether it passed.
    pub fn check(&mut self, outcome: Result<(), Rejection>) -> bool {
        match outcome {
            Ok(()) => {
                self.accepted += 1;
                true
            }
            Err(why) => {
                self.rejected += 1;
                self.last_rejection = Some(why);
                if self.logging && self.rejected.is_power_of_two() {
                    tracing::warn!(
                        stream = self.stream,
                        rejected = self.rejected,
                        "rejected sample: {why}"
                    );
                }
                false
            }
        }
    }

    /// Samples admitted so far.
    pub fn accepted(&self) -> u64 {
        self.accepted
    }

    /// Samples rejected so far.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// The most recent rejection, if any.
    pub fn last_rejection(&self) -> Option<Rejection> {
        self.last_rejection
    }
}

impl fmt::Display for Gate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} accepted, {} rejected",
            self.stream, self.accepted, self.rejected
        )
    }
}

/// Every element of `values` is finite.
pub fn finite(field: &'static str, values: &[f64]) -> Result<(), Rejection> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Rejection::NonFinite {
            field,
            index: index as u32,
        }),
        None => Ok(()),
    }
}

/// Every element of `values` is finite and inside `[min, max]`.
pub fn within(field: &'static str, values: &[f64], min: f64, max: f64) -> Result<(), Rejection> {
    finite(field, values)?;
    match values.iter().position(|v| *v < min || *v > max) {
        Some(index) => Err(Rejection::OutOfRange {
            field,
            index: index as u32,
            value: values[index],
            min,
            max,
        }),
        None => Ok(()),
    }
}

/// `count <= max`.
pub fn count(field: &'static str, value: u64, max: usize) -> Result<(), Rejection> {
    if value > max as u64 {
        return Err(Rejection::CountOutOfRange {
            field,
            value,
            max: max as u64,
        });
    }
    Ok(())
}

/// `value < len`.
pub fn index(field: &'static str, value: u64, len: usize) -> Result<(), Rejection> {
    if value >= len as u64 {
        return Err(Rejection::IndexOutOfRange {
            field,
            value,
            len: len as u64,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Probe(f64);
    impl Validate for Probe {
        fn validate(&self) -> Result<(), Rejection> {
            finite("probe", &[self.0])
        }
    }

    #[test]
    fn gate_counts_accepted_and_rejected() {
        let mut gate = Gate::new("probe");
        assert!(gate.admit(&Probe(1.0)).is_some());
        assert!(gate.admit(&Probe(f64::NAN)).is_none());
        assert!(gate.admit(&Probe(f64::INFINITY)).is_none());
        assert_eq!((gate.accepted(), gate.rejected()), (1, 2));
        assert_eq!(
            gate.last_rejection(),
            Some(Rejection::NonFinite {
                field: "probe",
                index: 0
            })
        );
    }

    #[test]
    fn helpers_name_the_element() {
        assert_eq!(
            finite("q", &[0.0, f64::NAN]),
            Err(Rejection::NonFinite {
                field: "q",
                index: 1
            })
        );
        assert!(matches!(
            within("p", &[0.5, 1.5], 0.0, 1.0),
            Err(Rejection::OutOfRange { index: 1, .. })
        ));
        assert!(count("n", 33, 32).is_err() && count("n", 32, 32).is_ok());
        assert!(index("i", 9, 9).is_err() && index("i", 8, 9).is_ok());
    }
}
