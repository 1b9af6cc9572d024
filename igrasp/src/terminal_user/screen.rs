//! What the person at the terminal sees: the dialogue's lines, and under them one status line
//! (the arm's mode, the questions asked) redrawn in place when the screen is a terminal.

use shm_types::{ControllerMode, ControllerState, LOCATIONS, PinholeCamera, SceneTruth};
use sim::user::{POINTED_AT_M, centre_of};
use std::io::{IsTerminal, Write};

/// The terminal's screen.
pub struct Screen {
    /// The arm's mode, as the controller last reported it.
    arm: &'static str,
    /// Questions asked so far.
    questions: u32,
    /// Whether the status line is on the screen now.
    drawn: bool,
    /// Whether stdout is a terminal (a status line is drawn only there).
    terminal: bool,
}

impl Screen {
    /// The screen of this process's stdout.
    pub fn new() -> Self {
        Self {
            arm: "waiting for the controller",
            questions: 0,
            drawn: false,
            terminal: std::io::stdout().is_terminal(),
        }
    }

    /// Prints a line of the dialogue above the status line.
    pub fn line(&mut self, text: &str) {
        let mut out = std::io::stdout().lock();
        if self.drawn {
            let _ = write!(out, "\r\x1b[2K");
        }
        let _ = writeln!(out, "{text}");
        drop(out);
        self.drawn = false;
        self.draw();
    }

    /// The controller's latest state: the status line shows the arm's mode.
    pub fn arm(&mut self, state: &ControllerState) {
        let arm = state.mode().map_or("unknown", ControllerMode::name);
        if arm != self.arm {
            self.arm = arm;
            self.draw();
        }
    }

    /// One more question was asked.
    pub fn asked(&mut self) {
        self.questions += 1;
    }

    /// The status line's text.
    pub fn status(&self) -> String {
        format!(
            "[arm {} | {} question(s) | Ctrl-C ends]",
            self.arm, self.questions
        )
    }

    /// Takes the status line off the screen, for what is printed after the dialogue.
    pub fn close(&mut self) {
        if self.drawn {
            let _ = write!(std::io::stdout().lock(), "\r\x1b[2K");
            self.drawn = false;
        }
    }

    fn draw(&mut self) {
        if !self.terminal {
            return;
        }
        let mut out = std::io::stdout().lock();
        let _ = write!(out, "\r\x1b[2K{} ", self.status());
        let _ = out.flush();
        self.drawn = true;
    }
}

impl Default for Screen {
    fn default() -> Self {
        Self::new()
    }
}

/// "the green apple, bottom-left": the object of the world's `truth` that a pointing at
/// `at_in_base_m` points at (by the simulated user's rule, [`POINTED_AT_M`]), and where `camera` (its image `image_px` wide and high) sees it;
/// None when it points at none.
pub fn pointed_description(
    truth: &SceneTruth,
    at_in_base_m: [f64; 3],
    camera: &PinholeCamera,
    image_px: (u32, u32),
) -> Option<String> {
    let distance = |p: [f64; 3]| (p[0] - at_in_base_m[0]).hypot(p[1] - at_in_base_m[1]);
    let object = truth
        .objects()
        .iter()
        .map(|o| (o, distance(centre_of(o))))
        .filter(|(_, d)| *d < POINTED_AT_M)
        .min_by(|a, b| a.1.total_cmp(&b.1))?
        .0;
    let cell = sim::user::image_cell_of(object, camera, image_px);
    Some(format!(
        "the {}, {}",
        crate::watch::seen::describe(object),
        LOCATIONS[cell]
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pointing_is_described_by_the_object_it_points_at_and_its_place() {
        let scene = sim::Scene::from_file_or_seed(None, None).unwrap();
        let truth = scene.truth();
        let config = igrasp_config::Config::defaults().unwrap();
        let camera = PinholeCamera::of(&sim::frame_header(&config.camera));
        let px = (config.camera.width_px, config.camera.height_px);
        let target = truth.target_object().unwrap();
        let said = pointed_description(&truth, target.position_in_base_m, &camera, px).unwrap();
        let cell = sim::user::image_cell_of(target, &camera, px);
        let what = crate::watch::seen::describe(target);
        assert_eq!(said, format!("the {what}, {}", LOCATIONS[cell]));
        assert!(pointed_description(&truth, [5.0, 5.0, 0.0], &camera, px).is_none());
    }

    #[test]
    fn the_status_line_shows_the_arm_and_the_questions() {
        let mut screen = Screen::new();
        screen.arm(&ControllerState {
            mode: ControllerMode::Moving as u8,
            ..Default::default()
        });
        screen.asked();
        assert_eq!(
            screen.status(),
            "[arm moving | 1 question(s) | Ctrl-C ends]"
        );
    }
}
