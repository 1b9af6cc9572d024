//! What a person's answer says: yes / no, a colour, a location, a new description of the
//! target, or nothing usable. Keyword spotting over the answer's words, as the paper's system
//! does; allocation-free, and bounded by the answer's capacity: at most [`TEXT_CAPACITY`] bytes,
//! so at most 127 words; each keyword phrase is looked for at every word, and a value's negation
//! among the words before it (polynomial in those 127 words, so bounded).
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
    /// No, and what the target is instead ("no, it's the red one", "no, the one on the left"):
    /// indices into [`shm_types::COLORS`] and [`shm_types::LOCATIONS`]; at least one is set.
    NoWithValues {
        /// Colour index.
        colour: Option<u8>,
        /// Location cell index.
        location: Option<u8>,
    },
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
/// non-alphanumeric byte a separator; and their clauses, split at `,;.!?` and "but".
struct Words {
    buffer: [u8; TEXT_CAPACITY],
    spans: [(u8, u8); MAX_WORDS],
    clause: [u8; MAX_WORDS],
    n: usize,
}

/// Bytes that end a clause.
const CLAUSE_ENDS: &[u8] = b",;.!?";

impl Words {
    fn of(text: &str) -> Self {
        let mut w = Self {
            buffer: [b' '; TEXT_CAPACITY],
            spans: [(0, 0); MAX_WORDS],
            clause: [0; MAX_WORDS],
            n: 0,
        };
        // Clause ends are marked in the buffer as '|' (a separator the words never hold).
        let mut len = 0;
        for &b in text.as_bytes().iter().take(TEXT_CAPACITY) {
            match b {
                b'\'' => {}
                b if b.is_ascii_alphanumeric() => {
                    w.buffer[len] = b.to_ascii_lowercase();
                    len += 1;
                }
                b if CLAUSE_ENDS.contains(&b) => {
                    w.buffer[len] = b'|';
                    len += 1;
                }
                _ => {
                    w.buffer[len] = b' ';
                    len += 1;
                }
            }
        }
        let (mut start, mut clause) = (None, 0u8);
        for i in 0..=len {
            let letter = i < len && w.buffer[i] != b' ' && w.buffer[i] != b'|';
            match (start, letter) {
                (None, true) => start = Some(i),
                (Some(s), false) => {
                    if w.n < MAX_WORDS {
                        if &w.buffer[s..i] == b"but" {
                            clause = clause.saturating_add(1);
                        }
                        w.spans[w.n] = (s as u8, (i - s) as u8);
                        w.clause[w.n] = clause;
                        w.n += 1;
                    }
                    start = None;
                }
                _ => {}
            }
            if i < len && w.buffer[i] == b'|' {
                clause = clause.saturating_add(1);
            }
        }
        w
    }

    /// Index of the first word of the first occurrence of `phrase`.
    fn find(&self, phrase: &str) -> Option<usize> {
        self.find_where(phrase, |_| true)
    }

    /// [`Self::find`] among the words `ok` admits only.
    fn find_where(&self, phrase: &str, ok: impl Fn(usize) -> bool) -> Option<usize> {
        let len = phrase.split(' ').count();
        (0..self.n.saturating_sub(len - 1)).find(|&k| {
            (k..k + len).all(&ok)
                && phrase
                    .split(' ')
                    .enumerate()
                    .all(|(j, p)| self.get(k + j) == p)
        })
    }

    /// Whether word `k` is negated: a negation earlier in its clause ("not red", "it isn't the
    /// red one"). A "no" that opens the clause answers the question, unless the value follows
    /// it at once: "no it's the red one" names red, "no red" does not.
    fn negated(&self, k: usize) -> bool {
        (0..k).any(|j| {
            let interjection = self.get(j) == "no"
                && (j == 0 || self.clause[j - 1] != self.clause[j])
                && j + 1 < k;
            self.clause[j] == self.clause[k]
                && VALUE_NEGATIONS.contains(&self.get(j))
                && !interjection
        })
    }

    fn get(&self, k: usize) -> &str {
        let (s, l) = self.spans[k];
        // Only ASCII bytes were written, so every span is UTF-8.
        core::str::from_utf8(&self.buffer[s as usize..(s + l) as usize]).unwrap_or("")
    }

    fn iter(&self) -> impl Iterator<Item = &str> + '_ {
        (0..self.n).map(|k| self.get(k))
    }

    /// Whether the words contain `phrase` (space-separated words) in a row.
    fn has_phrase(&self, phrase: &str) -> bool {
        self.find(phrase).is_some()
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

/// Words that negate a value named after them in the same clause.
const VALUE_NEGATIONS: &[&str] = &[
    "not", "no", "isnt", "aint", "dont", "doesnt", "never", "neither", "nor", "wrong",
];

/// Reads `text` as the answer to a question of kind `expected`.
pub fn parse_answer(text: &str, expected: Expected) -> ParsedAnswer {
    let words = Words::of(text);
    if words.n == 0 || words.has_any(DONT_KNOW) {
        return ParsedAnswer::Unintelligible;
    }
    // Words from a relation on describe another object ("next to the orange"), not the target.
    let relation = RELATIONS.iter().filter_map(|r| words.find(r)).min();
    let own = |k: usize| relation.is_none_or(|r| k < r) && !words.negated(k);
    let colour = colour_of(&words, &own);
    let location = location_of(&words, expected, &own);
    match expected {
        Expected::YesNo => {
            if let Some(yes_no) = yes_no_of(&words, relation.is_some()) {
                // A value said alongside a no is what the target is instead (a negated one,
                // "no, not the red one", is not among the target's own words).
                if yes_no == ParsedAnswer::No && (colour.is_some() || location.is_some()) {
                    return ParsedAnswer::NoWithValues { colour, location };
                }
                return yes_no;
            }
        }
        Expected::Colour | Expected::Location => {
            if colour.is_some() || location.is_some() {
                return ParsedAnswer::Values { colour, location };
            }
            // Only values said not to be it ("not red", "not the left one"): ask again.
            let any = |k: usize| relation.is_none_or(|r| k < r);
            let negated_only = (0..words.n)
                .any(|k| any(k) && words.negated(k) && nearest_colour(words.get(k)).is_some())
                || location_of(&words, expected, &any).is_some();
            if negated_only {
                return ParsedAnswer::Unintelligible;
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

/// Yes or no, when the words say one: the first clause that says either decides ("yes, that
/// one, not the other one" is yes; "no, the red one" is no), a negation in it saying no ("not
/// that one", "that's not it"). "right" alone or in "that's right" says yes, "on the right" is
/// a place. With a relation ("next to the other cup"), "other" and "another" name the landmark.
fn yes_no_of(words: &Words, relation: bool) -> Option<ParsedAnswer> {
    let negation = |w: &str| {
        NEGATIONS.contains(&w) && !(relation && matches!(w, "other" | "another" | "else"))
    };
    let right_alone = words.n == 1 && words.get(0) == "right";
    if right_alone {
        return Some(ParsedAnswer::Yes);
    }
    let clauses = words.clause[..words.n]
        .last()
        .map_or(0, |c| usize::from(*c) + 1);
    for c in 0..clauses {
        let first = (0..words.n).find(|&k| usize::from(words.clause[k]) == c)?;
        let last = (first..words.n)
            .take_while(|&k| usize::from(words.clause[k]) == c)
            .last()
            .unwrap_or(first);
        if (first..=last).any(|k| negation(words.get(k))) {
            return Some(ParsedAnswer::No);
        }
        let affirmed = AFFIRMATIONS.iter().chain(&["you are right"]).any(|p| {
            words
                .find(p)
                .is_some_and(|k| usize::from(words.clause[k]) == c)
        });
        if affirmed {
            return Some(ParsedAnswer::Yes);
        }
    }
    // A place with nothing else of a description ("the one on the left") is not a yes.
    None
}

/// The colour the words name for the target (`own` words only), mapped to the nearest of the
/// ten; "not red, green": the last one named is the one meant.
fn colour_of(words: &Words, own: &dyn Fn(usize) -> bool) -> Option<u8> {
    (0..words.n)
        .filter(|&k| own(k) && !names_a_thing(words, k))
        .filter_map(|k| nearest_colour(words.get(k)))
        .last()
}

/// Colour words that are also things of the catalog (fruit).
const COLOURED_THINGS: &[&str] = &["orange", "lemon", "peach"];

/// Words after which a fruit's name is a place, not a colour's object ("the lemon on the left").
const PLACE_STARTS: &[&str] = &[
    "in", "on", "at", "left", "right", "near", "by", "close", "closest",
];

/// Whether word `k` is a colour word used as the name of a thing: "an orange", "the lemon",
/// "the peach on the left", "the orange next to the bowl" name fruit; "the orange one", "an
/// orange cup", "it's lemon" name a colour. One of the ten colours keeps its colour unless a
/// relation to another object follows it: "the orange" and "the orange on the left" answer
/// "red or orange?".
fn names_a_thing(words: &Words, k: usize) -> bool {
    let w = words.get(k);
    if k == 0 || !COLOURED_THINGS.contains(&w) {
        return false;
    }
    let same_clause = k + 1 < words.n && words.clause[k + 1] == words.clause[k];
    let next = same_clause.then(|| words.get(k + 1));
    let relation_next = same_clause
        && RELATIONS
            .iter()
            .any(|r| words.find_where(r, |j| j > k) == Some(k + 1));
    let place_next = next.is_some_and(|n| PLACE_STARTS.contains(&n));
    let alone = next.is_none_or(|n| n == "please");
    let one_of_the_ten = shm_types::COLORS.contains(&w);
    match words.get(k - 1) {
        "a" | "an" => alone || relation_next || (place_next && !one_of_the_ten),
        "the" | "this" | "that" | "my" => {
            relation_next || (!one_of_the_ten && (alone || place_next))
        }
        _ => false,
    }
}

/// Words that make a following "right" a side ("on the right", "top right").
const SIDE_BEFORE: &[&str] = &[
    "the", "to", "on", "at", "far", "top", "bottom", "upper", "lower", "middle", "front", "back",
];

/// The location cell the words name (`own` words only), or `None` if they name no side and no
/// row.
fn location_of(words: &Words, expected: Expected, own: &dyn Fn(usize) -> bool) -> Option<u8> {
    // Whether `phrase` occurs among the target's own words.
    let says = |phrase: &str| words.find_where(phrase, own).is_some();
    let mut row = None;
    let mut column = None;
    // "far left" is the left edge, not the back.
    let far_side = says("far left") || says("far right");
    for (phrase, r) in VERTICAL {
        if says(phrase) && !(far_side && *phrase == "far") {
            row = Some(*r);
        }
    }
    for (word, c) in HORIZONTAL {
        let side = (0..words.n).any(|k| {
            own(k)
                && words.get(k) == *word
                && (*word != "right"
                    || (k > 0 && SIDE_BEFORE.contains(&words.get(k - 1)))
                    || (k + 1 < words.n && matches!(words.get(k + 1), "side" | "corner" | "hand"))
                    || (words.n == 1 && expected == Expected::Location))
        });
        if side {
            column = Some(*c);
        }
    }
    let middle = MIDDLE.iter().any(|m| says(m));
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
