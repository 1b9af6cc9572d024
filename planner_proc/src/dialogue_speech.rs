//! What the robot says and which motion goes with it: question texts, the values an attribute
//! question offers, and the motion requests of the dialogue.

use crate::belief::Belief;
use crate::model::AttributeTable;
use core::fmt::Write;
use shm_types::{
    COLORS, DialogueQuestion, FailureReason, LOCATIONS, LatencyTrail, MotionKind, MotionRequest,
    NO_OBJECT, ObjectGrounding, Pose, QuestionKind, Text,
};

/// Most values an attribute question offers ("red, green or blue").
pub const MAX_OFFERED: usize = 4;

/// Share of the belief's mass the offered values must hold before no more are added.
const OFFERED_MASS: f64 = 0.9;

/// A candidate whose belief is below this does not put its value on offer.
const OFFER_MIN_BELIEF: f64 = 0.01;

/// The values an attribute question offers, likeliest first: the top values of the candidates
/// (never a value no candidate has), by the belief mass that answers with them, until they hold
/// [`OFFERED_MASS`] of it, at most [`MAX_OFFERED`]. Allocation-free.
pub fn offered_values(table: &AttributeTable, belief: &Belief) -> ([u8; MAX_OFFERED], usize) {
    let p = belief.probabilities();
    // Mass of the belief answering each value a likely candidate has.
    let mut mass = [0.0f64; crate::model::MAX_VALUES];
    let mut held = [false; crate::model::MAX_VALUES];
    for (x, &px) in p.iter().enumerate() {
        if px >= OFFER_MIN_BELIEF {
            held[table.top_value(x)] = true;
        }
    }
    for (x, &px) in p.iter().enumerate() {
        for v in 0..table.m {
            mass[v] += px * table.row[x][v];
        }
    }
    let total: f64 = (0..table.m).filter(|&v| held[v]).map(|v| mass[v]).sum();
    let mut offered = [0u8; MAX_OFFERED];
    let mut n = 0;
    let mut covered = 0.0;
    while n < MAX_OFFERED && (n == 0 || covered < OFFERED_MASS * total) {
        let next = (0..table.m)
            .filter(|&v| held[v] && !offered[..n].contains(&(v as u8)))
            .max_by(|&a, &b| mass[a].total_cmp(&mass[b]).then(b.cmp(&a)));
        let Some(v) = next else { break };
        offered[n] = v as u8;
        covered += mass[v];
        n += 1;
    }
    (offered, n)
}

/// "what is the color of your target, red or green?"
pub fn attribute_question(name: &str, words: &[&str]) -> Text {
    let mut t = Text::default();
    let _ = write!(t, "what is the {name} of your target");
    match words {
        [] => {}
        [one] => {
            let _ = write!(t, ", is it {one}");
        }
        [first, rest @ ..] => {
            let _ = write!(t, ", {first}");
            for (k, w) in rest.iter().enumerate() {
                let sep = if k + 1 == rest.len() { " or" } else { "," };
                let _ = write!(t, "{sep} {w}");
            }
        }
    }
    t.push_str("?");
    t
}

/// Where a location cell is, as said: "at the top left", "in the middle", "on the left".
pub fn location_phrase(cell: usize) -> &'static str {
    const PHRASES: [&str; 9] = [
        "at the top left",
        "at the top",
        "at the top right",
        "on the left",
        "in the middle",
        "on the right",
        "at the bottom left",
        "at the bottom",
        "at the bottom right",
    ];
    debug_assert_eq!(PHRASES.len(), LOCATIONS.len());
    PHRASES.get(cell).copied().unwrap_or("there")
}

/// INGRESS's and REG's question: "is it the red one at the top left?"
pub fn describe_question(colour: usize, cell: usize) -> Text {
    let mut t = Text::default();
    let _ = write!(
        t,
        "is it the {} one {}?",
        COLORS.get(colour).copied().unwrap_or("other"),
        location_phrase(cell)
    );
    t
}

/// Why a grasp failed, as said to the user.
pub fn grasp_failure_words(reason: FailureReason, detail: &str) -> Text {
    motion_failure_words("pick it up", reason, detail)
}

/// Why a motion failed, as said to the user: "I couldn't `what`: why (detail)".
pub fn motion_failure_words(what: &str, reason: FailureReason, detail: &str) -> Text {
    let why = match reason {
        FailureReason::GraspMissed => "my fingers closed on nothing",
        FailureReason::Unreachable | FailureReason::Workspace => "I cannot reach it",
        FailureReason::Collision => "I would hit something on the way",
        FailureReason::LimitViolation => "my joints cannot get there",
        FailureReason::ControllerFault => "my arm stopped with a fault",
        FailureReason::Preempted => "the motion was interrupted",
        FailureReason::Stopped => "someone pressed stop",
        FailureReason::StaleScene => "what I saw of the table is too old",
        FailureReason::Rejected | FailureReason::None => "the motion was refused",
    };
    let mut t = Text::default();
    let _ = write!(t, "I couldn't {what}: {why}");
    if !detail.is_empty() {
        let _ = write!(t, " ({detail})");
    }
    t
}

/// What the robot says when a motion it asked for was stopped or taken over by someone else:
/// the dialogue ends there and the arm stays where it is. `None` for any other failure.
pub fn interrupted_words(reason: FailureReason) -> Option<Text> {
    match reason {
        FailureReason::Stopped => {
            let mut t = Text::new("I stopped: someone pressed stop. ");
            t.push_str(SAY_RESUME);
            Some(t)
        }
        FailureReason::Preempted => Some(Text::new(
            "I stopped: another request took over my arm. I wait here.",
        )),
        _ => None,
    }
}

/// How the robot tells that it waits for a resume after a stop.
pub const SAY_RESUME: &str = "Say resume, or use igrasp arm resume.";

/// What the robot says when asked to resume after a stop.
pub const RESUMING: &str = "Resuming: my arm takes requests again.";

/// Whether `text` asks the robot to go on after a stop ("resume", "go on", "continue").
pub fn asks_to_resume(text: &str) -> bool {
    let words: heapless::Vec<&str, 8> = text
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .take(8)
        .collect();
    let lower = |w: &str, like: &str| w.eq_ignore_ascii_case(like);
    match words.as_slice() {
        [w] => ["resume", "continue", "unpause"]
            .iter()
            .any(|l| lower(w, l)),
        [a, b] => {
            (lower(a, "go") && lower(b, "on"))
                || (lower(a, "carry") && lower(b, "on"))
                || (lower(a, "please") && asks_to_resume(b))
                || (lower(b, "please") && asks_to_resume(a))
        }
        _ => false,
    }
}

/// The request that leaves an operator's stop (the arm does not move).
pub fn resume(request_id: u64, trail: LatencyTrail) -> MotionRequest {
    MotionRequest {
        request_id,
        trail,
        kind: MotionKind::Resume as u8,
        ..Default::default()
    }
}

/// A question of `kind` with `text`, pointing at nothing.
pub fn question(
    query_id: u64,
    question_id: u64,
    trail: LatencyTrail,
    kind: QuestionKind,
    text: Text,
) -> DialogueQuestion {
    DialogueQuestion {
        query_id,
        question_id,
        trail,
        pointed_object: NO_OBJECT,
        kind: kind as u8,
        text,
        ..Default::default()
    }
}

/// A request to point at `o`.
pub fn point_at(request_id: u64, o: &ObjectGrounding, trail: LatencyTrail) -> MotionRequest {
    MotionRequest {
        request_id,
        object_id: o.id,
        target_in_base: Pose {
            translation_m: o.centroid_in_base_m,
            ..Pose::IDENTITY
        },
        speed_fraction: 0.3,
        trail,
        kind: MotionKind::PointAt as u8,
        ..Default::default()
    }
}

/// A request to grasp `o` with its planned grasp.
pub fn grasp(request_id: u64, o: &ObjectGrounding, trail: LatencyTrail) -> MotionRequest {
    MotionRequest {
        request_id,
        object_id: o.id,
        target_in_base: o.grasp_in_base,
        gripper_width_m: o.grasp_width_m,
        // Ample for the catalog's objects (friction 0.8 holds 4.9 N a side), and the less
        // an off-centre close pushes the hand.
        grasp_force_n: 30.0,
        speed_fraction: 0.3,
        trail,
        kind: MotionKind::Grasp as u8,
        ..Default::default()
    }
}

/// A request to go home.
pub fn go_home(request_id: u64, trail: LatencyTrail) -> MotionRequest {
    MotionRequest {
        request_id,
        speed_fraction: 0.3,
        trail,
        kind: MotionKind::GoHome as u8,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A colour table where candidate x's colour is `colours[x]` (one-hot).
    fn table(colours: &[usize]) -> AttributeTable {
        let mut t = AttributeTable::new(10);
        for (x, &c) in colours.iter().enumerate() {
            let mut w = [0.0; 10];
            w[c] = 1.0;
            t.set_row(x, &w, 0.05);
        }
        t
    }

    fn offered(colours: &[usize], scores: &[f64]) -> Vec<u8> {
        let (v, n) = offered_values(&table(colours), &Belief::from_scores(scores));
        v[..n].to_vec()
    }

    #[test]
    fn values_are_offered_likeliest_first_until_they_hold_nine_tenths_of_the_mass() {
        // red 0.6, green 0.35, blue 0.05: red and green hold 0.95 >= 0.9; blue is not offered.
        assert_eq!(offered(&[2, 4, 3], &[0.6, 0.35, 0.05]), [2, 4]);
        // red 0.5, green 0.3, blue 0.2: red and green hold only 0.8, so blue too.
        assert_eq!(offered(&[2, 4, 3], &[0.5, 0.3, 0.2]), [2, 4, 3]);
        // One colour holding it all is offered alone ("is it red?").
        assert_eq!(offered(&[2, 2, 4], &[0.5, 0.49, 0.01 - 1e-9]), [2]);
    }

    #[test]
    fn at_most_four_values_are_offered() {
        let colours = [0, 1, 2, 3, 4, 5, 6, 7];
        let v = offered(&colours, &[1.0; 8]);
        assert_eq!(v.len(), MAX_OFFERED);
        // Equal masses: the lowest value indices first, the same every time.
        assert_eq!(v, [0, 1, 2, 3]);
    }

    #[test]
    fn a_candidate_under_one_percent_puts_no_value_on_offer() {
        // Sixteen blue candidates of 0.94 % each hold 15 % between them: red and green alone
        // (85 %) fall short of the cut-off, but no blue candidate reaches 1 %, so blue is not
        // offered.
        let mut colours = vec![2, 4];
        colours.extend([3; 16]);
        let mut scores = vec![0.45, 0.40];
        scores.extend([0.15 / 16.0; 16]);
        assert_eq!(offered(&colours, &scores), [2, 4]);
        // With 11 % it is: red and green hold only 0.89.
        assert_eq!(offered(&[2, 4, 3], &[0.45, 0.44, 0.11]), [2, 4, 3]);
    }
}
