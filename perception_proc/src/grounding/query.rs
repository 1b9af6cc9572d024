//! A referring expression split into the parts the grounding modules score, like MAttNet's
//! language attention but by rule: the subject phrase ("apple", "something to drink"), colour
//! words ("the red one"), a location ("on the left", "top right") and a relation to another
//! object ("next to the bowl", "left of the mug").

use shm_types::vocabulary::{COLORS, N_COLORS};

/// Most words of a query looked at; the rest is ignored (a query is a sentence, not a page).
pub const MAX_WORDS: usize = 32;
/// Longest word kept, bytes.
const MAX_WORD: usize = 24;

/// A spatial relation between the target and an anchor object.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Relation {
    /// "next to", "beside", "near", "by".
    Near,
    /// "left of": the target is left of the anchor in the image.
    LeftOf,
    /// "right of".
    RightOf,
    /// "behind": further from the camera than the anchor.
    Behind,
    /// "in front of": nearer the camera.
    InFrontOf,
}

/// Colour words of one phrase, as a set over [`COLORS`].
pub type ColorSet = [bool; N_COLORS];

/// Rows and columns of the 3 x 3 location grid a query names (`None`: any).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GridRef {
    /// Image row 0 (top) to 2 (bottom).
    pub row: Option<usize>,
    /// Image column 0 (left) to 2 (right).
    pub col: Option<usize>,
}

impl GridRef {
    /// Whether the query names a location at all.
    pub fn is_some(&self) -> bool {
        self.row.is_some() || self.col.is_some()
    }

    /// Whether grid cell `k` (row-major, [`shm_types::LOCATIONS`] order) is one it names.
    pub fn contains(&self, k: usize) -> bool {
        self.row.is_none_or(|r| r == k / 3) && self.col.is_none_or(|c| c == k % 3)
    }
}

/// A phrase naming an object: its subject words and colours.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Phrase {
    /// Words left once colour, location and filler words are taken out.
    pub subject: Vec<String>,
    /// The colours named.
    pub colors: ColorSet,
    /// A colour word used as a noun ("give me the orange"): the last word of a phrase without
    /// a subject, not followed by "one". Grounding reads it as the subject when a model knows it.
    pub noun_color: Option<usize>,
}

impl Phrase {
    /// Whether any colour is named.
    pub fn has_color(&self) -> bool {
        self.colors.iter().any(|c| *c)
    }
}

/// A parsed query.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ParsedQuery {
    /// The target.
    pub target: Phrase,
    /// Where the target is.
    pub location: GridRef,
    /// A relation to an anchor, and the anchor.
    pub relation: Option<(Relation, Phrase)>,
}

/// Words that carry nothing to ground.
const FILLER: &[&str] = &[
    "a",
    "an",
    "the",
    "me",
    "give",
    "pass",
    "hand",
    "bring",
    "get",
    "grab",
    "pick",
    "up",
    "please",
    "i",
    "want",
    "would",
    "like",
    "need",
    "you",
    "could",
    "one",
    "thing",
    "object",
    "that",
    "this",
    "it",
    "is",
    "on",
    "at",
    "in",
    "of",
    "to",
    "side",
    "some",
    "something",
    "which",
    "with",
    "my",
    "your",
    "and",
    "there",
    "here",
    "for",
    "from",
    "over",
    "all",
    "corner",
];

/// Words that name a place in the image.
const LOCATION_WORDS: &[&str] = &[
    "left",
    "leftmost",
    "right",
    "rightmost",
    "top",
    "back",
    "far",
    "rear",
    "bottom",
    "front",
    "nearest",
    "closest",
    "middle",
    "center",
    "centre",
    "central",
];

/// Colour words beyond the vocabulary's own.
const COLOR_SYNONYMS: &[(&str, usize)] = &[("grey", 7), ("silver", 7), ("golden", 6), ("gold", 6)];

/// Relation phrases, longest first, and where the anchor starts after them.
const RELATIONS: &[(&[&str], Relation)] = &[
    (&["to", "the", "left", "of"], Relation::LeftOf),
    (&["to", "the", "right", "of"], Relation::RightOf),
    (&["in", "front", "of"], Relation::InFrontOf),
    (&["next", "to"], Relation::Near),
    (&["close", "to"], Relation::Near),
    (&["left", "of"], Relation::LeftOf),
    (&["right", "of"], Relation::RightOf),
    (&["beside"], Relation::Near),
    (&["near"], Relation::Near),
    (&["behind"], Relation::Behind),
];

impl ParsedQuery {
    /// Parses `text`; never fails: words it does not know are left for the subject, where the
    /// tokenizer drops those the models do not know either.
    pub fn parse(text: &str) -> Self {
        let words = words(text);
        let refs: Vec<&str> = words.iter().map(String::as_str).collect();
        let (target, relation) = match find_relation(&refs) {
            Some((at, len, relation)) => (
                &refs[..at],
                Some((relation, phrase(&refs[at + len..], &mut GridRef::default()))),
            ),
            None => (&refs[..], None),
        };
        let mut location = GridRef::default();
        let target = phrase(target, &mut location);
        Self {
            target,
            location,
            relation,
        }
    }

    /// Whether nothing in the query can be grounded: no subject word, colour, location or
    /// relation (the subject may still hold words no model knows).
    pub fn is_empty(&self) -> bool {
        self.target.subject.is_empty()
            && !self.target.has_color()
            && !self.location.is_some()
            && self.relation.is_none()
    }
}

/// Lower-case words of letters, digits, '-' and '\''; at most [`MAX_WORDS`], each cut to
/// [`MAX_WORD`] bytes on a character boundary.
fn words(text: &str) -> Vec<String> {
    text.split(|c: char| !(c.is_alphanumeric() || c == '-' || c == '\''))
        .filter(|w| !w.is_empty())
        .take(MAX_WORDS)
        .map(|w| {
            let mut w = w.to_lowercase();
            let mut end = w.len().min(MAX_WORD);
            while !w.is_char_boundary(end) {
                end -= 1;
            }
            w.truncate(end);
            w
        })
        .collect()
}

fn find_relation(words: &[&str]) -> Option<(usize, usize, Relation)> {
    (0..words.len()).find_map(|at| {
        RELATIONS.iter().find_map(|(pattern, relation)| {
            words[at..]
                .starts_with(pattern)
                .then_some((at, pattern.len(), *relation))
        })
    })
}

/// Splits colour and location words out of `words`; the rest, without filler, is the subject.
fn phrase(words: &[&str], location: &mut GridRef) -> Phrase {
    let mut p = Phrase::default();
    for (i, w) in words.iter().enumerate() {
        // "can you ...", "can I have ...": a request, not a can.
        if *w == "can" && matches!(words.get(i + 1), Some(&"you") | Some(&"i")) {
            continue;
        }
        if let Some(k) = COLORS
            .iter()
            .position(|c| c == w)
            .or_else(|| COLOR_SYNONYMS.iter().find(|(s, _)| s == w).map(|(_, k)| *k))
        {
            p.colors[k] = true;
            let rest_is_filler = words[i + 1..]
                .iter()
                .all(|w| FILLER.contains(w) || LOCATION_WORDS.contains(w));
            let one = matches!(
                words.get(i + 1),
                Some(&"one") | Some(&"ones") | Some(&"thing")
            );
            p.noun_color = (rest_is_filler && !one).then_some(k);
            continue;
        }
        match *w {
            "left" | "leftmost" => location.col = Some(0),
            "right" | "rightmost" => location.col = Some(2),
            "top" | "back" | "far" | "rear" => location.row = Some(0),
            "bottom" | "front" | "nearest" | "closest" => location.row = Some(2),
            "middle" | "center" | "centre" | "central" => {
                location.row = location.row.or(Some(1));
                location.col = location.col.or(Some(1));
            }
            w if FILLER.contains(&w) => {}
            w => p.subject.push(w.to_owned()),
        }
    }
    if !p.subject.is_empty() {
        p.noun_color = None;
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_subject_colour_location_and_relation() {
        let q = ParsedQuery::parse("Give me the RED apple on the left, please!");
        assert_eq!(q.target.subject, vec!["apple"]);
        assert!(q.target.colors[2] && q.target.colors.iter().filter(|c| **c).count() == 1);
        assert_eq!(
            q.location,
            GridRef {
                row: None,
                col: Some(0)
            }
        );
        assert!(q.relation.is_none());

        let q = ParsedQuery::parse("the cup to the left of the white bowl");
        assert_eq!(q.target.subject, vec!["cup"]);
        let (relation, anchor) = q.relation.unwrap();
        assert_eq!(relation, Relation::LeftOf);
        assert_eq!(anchor.subject, vec!["bowl"]);
        assert!(anchor.colors[0]);
        assert!(!q.location.is_some());

        assert_eq!(
            ParsedQuery::parse("can you pass the can").target.subject,
            vec!["can"]
        );
        let q = ParsedQuery::parse("something to drink in the top right corner");
        assert_eq!(q.target.subject, vec!["drink"]);
        assert_eq!(
            q.location,
            GridRef {
                row: Some(0),
                col: Some(2)
            }
        );
        assert!(q.location.contains(2) && !q.location.contains(5));
        assert!(ParsedQuery::parse("the grey one").target.colors[7]);
        assert_eq!(ParsedQuery::parse("the grey one").target.noun_color, None);
        assert_eq!(
            ParsedQuery::parse("give me the orange").target.noun_color,
            Some(9)
        );
        assert_eq!(ParsedQuery::parse("the orange cup").target.noun_color, None);
        let q = ParsedQuery::parse("the orange on the left");
        assert_eq!((q.target.noun_color, q.location.col), (Some(9), Some(0)));
    }

    #[test]
    fn any_text_parses_into_something_bounded() {
        assert!(ParsedQuery::parse("").is_empty());
        assert!(ParsedQuery::parse("give me that one, please").is_empty());
        let long = "zebra ".repeat(2000);
        let q = ParsedQuery::parse(&long);
        assert_eq!(q.target.subject.len(), MAX_WORDS);
        let q = ParsedQuery::parse(&format!("the {} apple", "ä".repeat(100)));
        assert!(q.target.subject.iter().all(|w| w.len() <= MAX_WORD));
        assert_eq!(q.target.subject.last().unwrap(), "apple");
        let q = ParsedQuery::parse("next to");
        assert_eq!(q.relation.unwrap().1, Phrase::default());
    }
}
