//! What a person's answer says: yes / no, a colour, a location, a new description of the
//! target, or nothing usable. Keyword spotting over the answer's words, as the paper's system
//! does; allocation-free and linear in the answer's length (at most [`TEXT_CAPACITY`] bytes).
//!
//! Location convention: the person stands behind the camera, across the table from the robot,
//! looking at the robot. Their left and right are the image's; "near me", "in front" and
//! "at the front" are the image's bottom rows; "near you", "at the back" and "far" its top rows.

use crate::colour_words::nearest_colour;
use shm_types::TEXT_CAPACITY;

/// What was asked, so the parser knows what kind of answer to expect.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Expected {
    /// A yes / no question ("do you mean this one?", "is it the red one at the top left?").
    YesNo,
    /// "What is the colour of your target, red or green?" (answered by a colour; a location
    /// volunteered instead is kept too).
    Colour,
    /// "Where is your target?" (answered by a location; a colour volunteered is kept too).
    Location,
}

/// The meaning of an answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParsedAnswer {
    /// Yes ("yeah", "that's it", "correct").
    Yes,
    /// No ("nope", "not that one", "wrong").
    No,
    /// Attribute values heard: index into [`shm_types::COLORS`] and [`shm_types::LOCATIONS`]; at
    /// least one is set.
    Values {
        /// Colour index.
        colour: Option<u8>,
        /// Location cell index.
        location: Option<u8>,
    },
    /// No keyword, but words: a new description of the target, to ground again.
    Description,
    /// Empty, filler or noise ("hmm", "I don't know", "asdf!!"): ask again.
    Unintelligible,
}

/// Most words an answer is read for; the rest are ignored (a [`TEXT_CAPACITY`]-byte answer of
/// one-letter words has at most 127).
const MAX_WORDS: usize = TEXT_CAPACITY / 2 + 1;

/// An answer's words, lower-case ASCII, apostrophes dropped ("that's" -> "thats"), every other
/// non-alphanumeric byte a separator.
struct Words {
    buffer: [u8; TEXT_CAPACITY],
    spans: [(u8, u8); MAX_WORDS],
    n: usize,
}

impl Words {
    fn of(text: &str) -> Self {
        let mut w = Self {
            buffer: [b' '; TEXT_CAPACITY],
            spans: [(0, 0); MAX_WORDS],
            n: 0,
        };
        let mut len = 0;
        for &b in text.as_bytes().iter().take(TEXT_CAPACITY) {
            match b {
                b'\'' => {}
                b if b.is_ascii_alphanumeric() => {
                    w.buffer[len] = b.to_ascii_lowercase();
                    len += 1;
                }
                _ => {
                    w.buffer[len] = b' ';
                    len += 1;
                }
            }
        }
        let mut start = None;
        for i in 0..=len {
            let letter = i < len && w.buffer[i] != b' ';
            match (start, letter) {
                (None, true) => start = Some(i),
                (Some(s), false) => {
                    if w.n < MAX_WORDS {
                        w.spans[w.n] = (s as u8, (i - s) as u8);
                        w.n += 1;
                    }
                    start = None;
                }
                _ => {}
            }
        }
        w
    }

    fn get(&self, k: usize) -> &str {
        let (s, l) = self.spans[k];
        // Only ASCII bytes were written, so every span is UTF-8.
        core::str::from_utf8(&self.buffer[s as usize..(s + l) as usize]).unwrap_or("")
    }

    fn iter(&self) -> impl Iterator<Item = &str> + '_ {
        (0..self.n).map(|k| self.get(k))
    }

    fn has(&self, word: &str) -> bool {
        self.iter().any(|w| w == word)
    }

    /// Whether the words contain `phrase` (space-separated words) in a row.
    fn has_phrase(&self, phrase: &str) -> bool {
        let len = phrase.split(' ').count();
        (0..self.n.saturating_sub(len - 1)).any(|k| {
            phrase
                .split(' ')
                .enumerate()
                .all(|(j, p)| self.get(k + j) == p)
        })
    }

    fn has_any(&self, phrases: &[&str]) -> bool {
        phrases.iter().any(|p| self.has_phrase(p))
    }
}

const DONT_KNOW: &[&str] = &[
    "dont know",
    "do not know",
    "dunno",
    "not sure",
    "no idea",
    "no clue",
    "cant tell",
    "cannot tell",
    "cant say",
    "pardon",
    "say again",
    "repeat",
    "what do you mean",
];

const FILLER: &[&str] = &[
    "um", "uh", "umm", "uhm", "hmm", "hm", "er", "erm", "eh", "ah", "oh", "huh", "what", "sorry",
    "well", "so", "like", "i", "a", "the", "it", "is", "its", "ok", "okay", "hello", "hi", "hey",
    "please", "robot", "wait",
];

const NEGATIONS: &[&str] = &[
    "no",
    "nope",
    "nah",
    "nay",
    "not",
    "wrong",
    "incorrect",
    "negative",
    "neither",
    "isnt",
    "aint",
    "dont",
    "doesnt",
    "never",
    "other",
    "another",
    "else",
    "mistaken",
    "false",
];

const AFFIRMATIONS: &[&str] = &[
    "yes",
    "yeah",
    "yea",
    "yep",
    "yup",
    "ya",
    "yah",
    "aye",
    "sure",
    "correct",
    "exactly",
    "affirmative",
    "indeed",
    "definitely",
    "absolutely",
    "certainly",
    "bingo",
    "precisely",
    "true",
    "uh huh",
    "mhm",
    "of course",
    "thats it",
    "that is it",
    "this is it",
    "thats the one",
    "that is the one",
    "thats mine",
    "thats right",
    "youre right",
    "that is right",
    "you got it",
    "got it",
    "spot on",
    "perfect",
    "yes that one",
    "yes this one",
    "that one",
    "this one",
];

/// The vertical and horizontal words of a location, and what they say: 0 top / left, 1 middle,
/// 2 bottom / right.
const VERTICAL: &[(&str, u8)] = &[
    ("top", 0),
    ("upper", 0),
    ("back", 0),
    ("far", 0),
    ("farthest", 0),
    ("furthest", 0),
    ("behind", 0),
    ("near you", 0),
    ("close to you", 0),
    ("closest to you", 0),
    ("next to you", 0),
    ("bottom", 2),
    ("lower", 2),
    ("front", 2),
    ("near me", 2),
    ("close to me", 2),
    ("closest to me", 2),
    ("nearest me", 2),
    ("next to me", 2),
    ("by me", 2),
];

const HORIZONTAL: &[(&str, u8)] = &[("left", 0), ("leftmost", 0), ("right", 2), ("rightmost", 2)];

/// Phrases that place the target relative to another object ("behind the plate"): a description
/// to ground, not a cell of the image.
const RELATIONS: &[&str] = &[
    "behind the",
    "next to",
    "beside",
    "besides",
    "near the",
    "near a",
    "by the",
    "close to the",
    "closest to the",
    "in front of",
    "left of",
    "right of",
    "on top of",
    "under",
    "below",
    "above",
    "between",
];

const MIDDLE: &[&str] = &[
    "middle", "center", "centre", "central", "centered", "centred",
];

/// Reads `text` as the answer to a question of kind `expected`.
pub fn parse_answer(text: &str, expected: Expected) -> ParsedAnswer {
    let words = Words::of(text);
    if words.n == 0 || words.has_any(DONT_KNOW) {
        return ParsedAnswer::Unintelligible;
    }
    let colour = colour_of(&words);
    let location = location_of(&words);
    match expected {
        Expected::YesNo => {
            if let Some(yes_no) = yes_no_of(&words) {
                return yes_no;
            }
        }
        Expected::Colour | Expected::Location => {
            if colour.is_some() || location.is_some() {
                return ParsedAnswer::Values { colour, location };
            }
        }
    }
    // To an attribute question a bare "yes" or "no" says nothing either.
    let filler = |w: &str| {
        FILLER.contains(&w)
            || !is_word(w)
            || (expected != Expected::YesNo
                && (NEGATIONS.contains(&w) || AFFIRMATIONS.contains(&w)))
    };
    if words.iter().all(filler) {
        return ParsedAnswer::Unintelligible;
    }
    // A yes / no question answered with a bare "no" word but with an attribute was handled
    // above; any other content is a fresh description of the target.
    ParsedAnswer::Description
}

/// Yes or no, when the words say one: a negation anywhere says no ("not that one", "that's not
/// it"); "right" alone or in "that's right" says yes, but "on the right" is a place.
fn yes_no_of(words: &Words) -> Option<ParsedAnswer> {
    if NEGATIONS.iter().any(|n| words.has(n)) {
        return Some(ParsedAnswer::No);
    }
    let right_alone = words.n == 1 && words.get(0) == "right";
    if right_alone || words.has_any(AFFIRMATIONS) || words.has_phrase("you are right") {
        return Some(ParsedAnswer::Yes);
    }
    // A place with nothing else of a description ("the one on the left") is not a yes.
    None
}

/// The colour the words name, mapped to the nearest of the ten.
fn colour_of(words: &Words) -> Option<u8> {
    // "not red, green": the last colour named is the one meant.
    words.iter().filter_map(nearest_colour).last()
}

/// The location cell the words name, or `None` if they name no side and no row.
fn location_of(words: &Words) -> Option<u8> {
    if words.has_any(RELATIONS) {
        return None;
    }
    let mut row = None;
    let mut column = None;
    // "far left" is the left edge, not the back.
    let far_side = words.has_phrase("far left") || words.has_phrase("far right");
    for (phrase, r) in VERTICAL {
        if words.has_phrase(phrase) && !(far_side && *phrase == "far") {
            row = Some(*r);
        }
    }
    for (word, c) in HORIZONTAL {
        if words.has(word) {
            column = Some(*c);
        }
    }
    let middle = MIDDLE.iter().any(|m| words.has(m));
    if row.is_none() && column.is_none() && !middle {
        return None;
    }
    Some(row.unwrap_or(1) * 3 + column.unwrap_or(1))
}

/// Whether `w` reads as a word: letters with a vowel (or "y"), not a run of consonants.
fn is_word(w: &str) -> bool {
    w.len() >= 2
        && w.bytes().all(|b| b.is_ascii_alphabetic())
        && w.bytes().any(|b| b"aeiouy".contains(&b))
}

#[cfg(test)]
mod tests;
