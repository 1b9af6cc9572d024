use super::*;
use proptest::prelude::*;

/// What a phrasing must parse to, in words the table reads easily.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Want {
    Yes,
    No,
    NoColour(&'static str),
    NoPlace(&'static str),
    Colour(&'static str),
    Place(&'static str),
    ColourPlace(&'static str, &'static str),
    Describe,
    Again,
}

use Expected::{Colour as C, Location as L, YesNo as YN};
use Want::*;

const TABLE: &[(&str, Expected, Want)] = &[
    // Yes.
    ("yes", YN, Yes),
    ("Yes.", YN, Yes),
    ("YES!", YN, Yes),
    ("yeah", YN, Yes),
    ("yep", YN, Yes),
    ("yup", YN, Yes),
    ("yea sure", YN, Yes),
    ("sure", YN, Yes),
    ("that's it", YN, Yes),
    ("yes that's it", YN, Yes),
    ("That is it!", YN, Yes),
    ("correct", YN, Yes),
    ("that's correct", YN, Yes),
    ("exactly", YN, Yes),
    ("right", YN, Yes),
    ("that's right", YN, Yes),
    ("you're right", YN, Yes),
    ("yes, that one", YN, Yes),
    ("this one", YN, Yes),
    ("that's the one", YN, Yes),
    ("uh huh", YN, Yes),
    ("mhm", YN, Yes),
    ("of course", YN, Yes),
    ("absolutely", YN, Yes),
    ("definitely", YN, Yes),
    ("affirmative", YN, Yes),
    ("bingo", YN, Yes),
    ("spot on", YN, Yes),
    ("you got it", YN, Yes),
    ("aye", YN, Yes),
    ("  yes   please ", YN, Yes),
    // No.
    ("no", YN, No),
    ("No.", YN, No),
    ("nope", YN, No),
    ("nah", YN, No),
    ("not that one", YN, No),
    ("wrong", YN, No),
    ("wrong one", YN, No),
    ("that's wrong", YN, No),
    ("incorrect", YN, No),
    ("that's not it", YN, No),
    ("no, the other one", YN, No),
    ("the other one", YN, No),
    ("another one", YN, No),
    ("it isn't", YN, No),
    ("not correct", YN, No),
    ("negative", YN, No),
    ("no way", YN, No),
    ("neither", YN, No),
    ("no, not that", YN, No),
    ("that's not right", YN, No),
    ("I don't want that one", YN, No),
    ("no it's the red one", YN, NoColour("red")),
    ("no, the red one", YN, NoColour("red")),
    ("nope, it's the greenish one", YN, NoColour("green")),
    ("no, the one on the left", YN, NoPlace("middle-left")),
    ("no, the one at the top right", YN, NoPlace("top-right")),
    ("not that one, the blue one", YN, NoColour("blue")),
    ("no, not the red one", YN, No),
    ("no red", C, Again),
    ("no, the red one next to the bowl", YN, NoColour("red")),
    // Colours.
    ("red", C, Colour("red")),
    ("it's red", C, Colour("red")),
    ("the red one", C, Colour("red")),
    ("Red.", C, Colour("red")),
    ("green", C, Colour("green")),
    ("it's the green one", C, Colour("green")),
    ("green please", C, Colour("green")),
    ("grey", C, Colour("gray")),
    ("gray", C, Colour("gray")),
    ("it is grey", C, Colour("gray")),
    ("greyish", C, Colour("gray")),
    ("reddish", C, Colour("red")),
    ("kind of reddish", C, Colour("red")),
    ("bluish", C, Colour("blue")),
    ("light blue", C, Colour("blue")),
    ("dark green", C, Colour("green")),
    ("navy", C, Colour("blue")),
    ("crimson", C, Colour("red")),
    ("golden", C, Colour("yellow")),
    ("yellowish", C, Colour("yellow")),
    ("orange", C, Colour("orange")),
    ("orangey", C, Colour("orange")),
    ("pink", C, Colour("pink")),
    ("rose", C, Colour("pink")),
    ("white", C, Colour("white")),
    ("ivory", C, Colour("white")),
    ("black", C, Colour("black")),
    ("brown", C, Colour("brown")),
    ("chocolate brown", C, Colour("brown")),
    ("not red, green", C, Colour("green")),
    ("the green one, not the red one", C, Colour("green")),
    ("red one on the left", C, ColourPlace("red", "middle-left")),
    // Locations.
    ("left", L, Place("middle-left")),
    ("on the left", L, Place("middle-left")),
    ("it's on the right", L, Place("middle-right")),
    ("right side", L, Place("middle-right")),
    ("top left", L, Place("top-left")),
    ("top-left", L, Place("top-left")),
    ("upper right", L, Place("top-right")),
    ("in the upper left corner", L, Place("top-left")),
    ("in the middle", L, Place("center")),
    ("center", L, Place("center")),
    ("centre", L, Place("center")),
    ("at the bottom", L, Place("bottom-middle")),
    ("bottom right", L, Place("bottom-right")),
    ("lower left", L, Place("bottom-left")),
    ("at the top", L, Place("top-middle")),
    ("near me", L, Place("bottom-middle")),
    ("close to me", L, Place("bottom-middle")),
    ("in front, on the left", L, Place("bottom-left")),
    ("near you", L, Place("top-middle")),
    ("at the back", L, Place("top-middle")),
    ("far left", L, Place("middle-left")),
    ("middle right", L, Place("middle-right")),
    ("the one in the centre", L, Place("center")),
    ("the green one", L, Colour("green")),
    ("left, I think", L, Place("middle-left")),
    // Negated values, landmarks' colours, "right" as a word.
    ("not red", C, Again),
    ("it isn't the red one", C, Again),
    ("not the left one", L, Again),
    ("the red one, not the green one", C, Colour("red")),
    ("not the green one but the red one", C, Colour("red")),
    ("right, it's green", C, Colour("green")),
    ("right", L, Place("middle-right")),
    ("to the right", L, Place("middle-right")),
    ("yes, that one, not the other one", YN, Yes),
    ("the one next to the other cup", YN, Describe),
    ("the apple next to the orange", C, Describe),
    // Colour words that name fruit.
    ("the lemon next to the bowl", C, Describe),
    ("the orange next to the bowl", C, Describe),
    ("an orange please", C, Describe),
    ("I want the peach", C, Describe),
    ("the lemon", L, Describe),
    ("the orange one", C, Colour("orange")),
    ("the orange", C, Colour("orange")),
    ("an orange cup", C, Colour("orange")),
    ("it's lemon coloured", C, Colour("yellow")),
    ("no, the peach next to the mug", YN, No),
    ("the peach on the left", C, Place("middle-left")),
    (
        "the orange on the left",
        C,
        ColourPlace("orange", "middle-left"),
    ),
    (
        "the orange at the back",
        C,
        ColourPlace("orange", "top-middle"),
    ),
    ("no, the orange", YN, NoColour("orange")),
    ("the lime", C, Colour("green")),
    ("the red apple next to the bowl", C, Colour("red")),
    // Fresh descriptions: ground again.
    ("the one next to the bowl", YN, Describe),
    ("the one next to the bowl", C, Describe),
    ("the one next to the bowl", L, Describe),
    ("the apple near the mug", C, Describe),
    ("I want the banana", YN, Describe),
    ("something to drink with", C, Describe),
    ("the small one", C, Describe),
    ("the big apple", L, Describe),
    ("the tall bottle", YN, Describe),
    ("the one on the left", YN, Describe),
    ("the red one", YN, Describe),
    ("the fruit", L, Describe),
    ("the mug behind the plate", C, Describe),
    // Nothing usable: ask again.
    ("", YN, Again),
    ("   ", C, Again),
    ("?!", L, Again),
    ("hmm", YN, Again),
    ("um, uh", C, Again),
    ("I don't know", C, Again),
    ("not sure", YN, Again),
    ("no idea", L, Again),
    ("dunno", C, Again),
    ("pardon?", YN, Again),
    ("what?", C, Again),
    ("sorry, what?", L, Again),
    ("xkcd qwrtp", C, Again),
    ("12345", YN, Again),
    ("ok", YN, Again),
    ("yes", C, Again),
    ("no", L, Again),
    ("é è ü", YN, Again),
];

fn want_of(answer: ParsedAnswer) -> Want {
    let colour = |k: u8| shm_types::COLORS[usize::from(k)];
    let place = |k: u8| shm_types::LOCATIONS[usize::from(k)];
    match answer {
        ParsedAnswer::Yes => Yes,
        ParsedAnswer::No => No,
        ParsedAnswer::NoWithValues {
            colour: Some(c),
            location: None,
        } => NoColour(colour(c)),
        ParsedAnswer::NoWithValues {
            colour: None,
            location: Some(l),
        } => NoPlace(place(l)),
        ParsedAnswer::NoWithValues { .. } => panic!("a no with both or neither value"),
        ParsedAnswer::Values {
            colour: Some(c),
            location: None,
        } => Colour(colour(c)),
        ParsedAnswer::Values {
            colour: None,
            location: Some(l),
        } => Place(place(l)),
        ParsedAnswer::Values {
            colour: Some(c),
            location: Some(l),
        } => ColourPlace(colour(c), place(l)),
        ParsedAnswer::Values { .. } => panic!("values without a value"),
        ParsedAnswer::Description => Describe,
        ParsedAnswer::Unintelligible => Again,
    }
}

#[test]
fn the_phrasing_table_parses_as_a_person_means_it() {
    assert!(TABLE.len() >= 100, "{} phrasings", TABLE.len());
    let wrong: Vec<String> = TABLE
        .iter()
        .filter_map(|&(text, expected, want)| {
            let got = want_of(parse_answer(text, expected));
            (got != want).then(|| format!("{text:?} ({expected:?}): {got:?}, want {want:?}"))
        })
        .collect();
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn yes_and_no_words_to_an_attribute_question_ask_again() {
    // "red or green?" "yes": no value, and not a description either.
    assert_eq!(
        parse_answer("yes", Expected::Colour),
        ParsedAnswer::Unintelligible
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn any_text_parses_without_panicking(text in ".{0,400}", kind in 0u8..3) {
        let expected = [Expected::YesNo, Expected::Colour, Expected::Location][usize::from(kind)];
        let parsed = parse_answer(&text, expected);
        if let ParsedAnswer::Values { colour, location } = parsed {
            prop_assert!(colour.is_some() || location.is_some());
            prop_assert!(colour.is_none_or(|c| usize::from(c) < shm_types::COLORS.len()));
            prop_assert!(location.is_none_or(|l| usize::from(l) < shm_types::LOCATIONS.len()));
        }
    }

    #[test]
    fn words_made_of_the_vocabulary_parse_without_panicking(
        words in proptest::collection::vec(
            proptest::sample::select(vec![
                "yes", "no", "not", "the", "red", "left", "top", "right", "near", "me", "far",
                "one", "reddish", "grey", "that's", "it", "bowl", "?", "", "middle",
            ]),
            0..80,
        )
    ) {
        let text = words.join(" ");
        for expected in [Expected::YesNo, Expected::Colour, Expected::Location] {
            let _ = parse_answer(&text, expected);
        }
    }
}
