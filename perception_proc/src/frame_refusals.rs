//! Frames refused for their camera pose: a few are a camera being moved; a run of them is a
//! camera placed otherwise than the configuration says, which perception does not outlast.

/// Perception stops, naming why, after this many frames in a row refused (3 s at 30 Hz).
pub const MAX_FRAMES_REFUSED_IN_A_ROW: u32 = 90;

/// A run of refused frames that perception does not outlast.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{in_a_row} frames in a row refused, the last: {last}: fix [camera] camera_in_base or the \
     camera's mount"
)]
pub struct TooManyRefused {
    /// Frames refused in a row.
    pub in_a_row: u32,
    /// Why the last one was.
    pub last: String,
}

/// Frames refused, in all and in a row.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct FrameRefusals {
    in_a_row: u32,
    total: u64,
}

impl FrameRefusals {
    /// A frame was perceived: the run of refusals ends.
    pub fn accepted(&mut self) {
        self.in_a_row = 0;
    }

    /// A frame was refused, `why`: an error naming it once
    /// [`MAX_FRAMES_REFUSED_IN_A_ROW`] were refused in a row.
    pub fn refused(&mut self, why: &str) -> Result<(), TooManyRefused> {
        self.in_a_row += 1;
        self.total += 1;
        if self.in_a_row >= MAX_FRAMES_REFUSED_IN_A_ROW {
            return Err(TooManyRefused {
                in_a_row: self.in_a_row,
                last: why.to_owned(),
            });
        }
        Ok(())
    }

    /// Frames refused in all.
    pub fn total(&self) -> u64 {
        self.total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_of_refusals_is_an_error_and_a_good_frame_ends_the_run() {
        let mut r = FrameRefusals::default();
        for _ in 1..MAX_FRAMES_REFUSED_IN_A_ROW {
            assert!(r.refused("frame 3: off").is_ok());
        }
        r.accepted();
        for _ in 1..MAX_FRAMES_REFUSED_IN_A_ROW {
            assert!(r.refused("frame 4: off").is_ok());
        }
        let why = r.refused("frame 5: 20.0 mm off").unwrap_err().to_string();
        assert!(
            why.starts_with("90 frames in a row") && why.contains("frame 5"),
            "{why}"
        );
        assert_eq!(r.total(), 2 * u64::from(MAX_FRAMES_REFUSED_IN_A_ROW) - 1);
    }
}
