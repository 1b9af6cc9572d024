//! Colour words a person may use, mapped to the nearest of the ten colour values
//! ([`shm_types::COLORS`]) in CIELAB, so "violet", "navy" or "reddish" land where a person
//! would expect and new words only need their sRGB.

use shm_types::COLORS;

/// sRGB of the ten colour values, in [`COLORS`] order.
const VALUE_RGB: [[u8; 3]; 10] = [
    [245, 245, 245], // white
    [20, 20, 20],    // black
    [200, 30, 35],   // red
    [30, 70, 200],   // blue
    [40, 160, 60],   // green
    [125, 80, 40],   // brown
    [240, 215, 40],  // yellow
    [128, 128, 128], // gray
    [240, 150, 185], // pink
    [245, 135, 30],  // orange
];

/// Further colour words and their sRGB (CSS colours where CSS has the word).
const LEXICON: &[(&str, [u8; 3])] = &[
    ("grey", [128, 128, 128]),
    ("silver", [192, 192, 192]),
    ("charcoal", [54, 69, 79]),
    ("ivory", [255, 255, 240]),
    ("cream", [255, 253, 208]),
    ("beige", [225, 200, 160]),
    ("crimson", [220, 20, 60]),
    ("scarlet", [255, 36, 0]),
    ("maroon", [128, 0, 0]),
    ("burgundy", [128, 0, 32]),
    ("navy", [0, 0, 128]),
    ("azure", [0, 127, 255]),
    ("cyan", [0, 180, 230]),
    ("turquoise", [64, 224, 208]),
    ("teal", [0, 128, 128]),
    ("lime", [50, 205, 50]),
    ("olive", [107, 142, 35]),
    ("emerald", [80, 200, 120]),
    ("tan", [210, 180, 140]),
    ("chocolate", [123, 63, 0]),
    ("bronze", [205, 127, 50]),
    ("gold", [255, 215, 0]),
    ("golden", [255, 215, 0]),
    ("lemon", [255, 247, 0]),
    ("magenta", [255, 0, 255]),
    ("fuchsia", [255, 0, 255]),
    ("rose", [255, 102, 204]),
    ("salmon", [250, 128, 114]),
    ("coral", [255, 127, 80]),
    ("peach", [255, 190, 140]),
    ("amber", [255, 191, 0]),
    ("violet", [143, 0, 255]),
    ("purple", [128, 0, 128]),
    ("lilac", [200, 162, 200]),
    ("lavender", [181, 126, 220]),
];

/// The colour value `word` names, if it is a colour word: one of the ten, a word of the
/// lexicon, or either with "-ish" or "-y" ("reddish", "bluish", "greyish", "orangey").
pub fn nearest_colour(word: &str) -> Option<u8> {
    lookup(word).or_else(|| lookup(stem(word)?))
}

fn lookup(word: &str) -> Option<u8> {
    if let Some(k) = COLORS.iter().position(|c| *c == word) {
        return Some(k as u8);
    }
    LEXICON
        .iter()
        .find(|(w, _)| *w == word)
        .map(|(_, rgb)| nearest_value(*rgb))
}

/// "reddish" -> "red", "bluish" -> "blue", "greyish" -> "grey", "orangey" -> "orange",
/// "pinky" -> "pink".
fn stem(word: &str) -> Option<&str> {
    let base = word
        .strip_suffix("ish")
        .or_else(|| word.strip_suffix("ey"))
        .or_else(|| word.strip_suffix('y'))?;
    let b = base.as_bytes();
    // "redd" -> "red": a doubled last consonant.
    if b.len() >= 2 && b[b.len() - 1] == b[b.len() - 2] {
        return Some(&base[..base.len() - 1]);
    }
    match base {
        "blu" => Some("blue"),
        "orang" => Some("orange"),
        "whit" => Some("white"),
        _ => Some(base),
    }
}

/// Index of the colour value nearest `rgb` in CIELAB (CIE76 distance).
fn nearest_value(rgb: [u8; 3]) -> u8 {
    let lab = lab(rgb);
    let d = |v: &[u8; 3]| {
        let o = self::lab(*v);
        (0..3).map(|k| (o[k] - lab[k]).powi(2)).sum::<f64>()
    };
    let mut best = 0;
    for k in 1..VALUE_RGB.len() {
        if d(&VALUE_RGB[k]) < d(&VALUE_RGB[best]) {
            best = k;
        }
    }
    best as u8
}

/// sRGB (D65) to CIELAB.
fn lab(rgb: [u8; 3]) -> [f64; 3] {
    let linear = |c: u8| {
        let c = f64::from(c) / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let [r, g, b] = rgb.map(linear);
    let x = (0.4124 * r + 0.3576 * g + 0.1805 * b) / 0.95047;
    let y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
    let z = (0.0193 * r + 0.1192 * g + 0.9505 * b) / 1.08883;
    let f = |t: f64| {
        if t > 216.0 / 24389.0 {
            t.cbrt()
        } else {
            (24389.0 / 27.0 * t + 16.0) / 116.0
        }
    };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn name(word: &str) -> Option<&'static str> {
        nearest_colour(word).map(|k| COLORS[usize::from(k)])
    }

    #[test]
    fn the_ten_values_map_to_themselves_in_words_and_in_colour() {
        for (k, c) in COLORS.iter().enumerate() {
            assert_eq!(nearest_colour(c), Some(k as u8));
            assert_eq!(nearest_value(VALUE_RGB[k]), k as u8, "{c}");
        }
    }

    #[test]
    fn synonyms_and_near_colours_land_on_the_nearest_value() {
        for (word, value) in [
            ("grey", "gray"),
            ("crimson", "red"),
            ("scarlet", "red"),
            ("navy", "blue"),
            ("azure", "blue"),
            ("lime", "green"),
            ("emerald", "green"),
            ("gold", "yellow"),
            ("lemon", "yellow"),
            ("chocolate", "brown"),
            ("ivory", "white"),
            ("coral", "orange"),
            ("reddish", "red"),
            ("bluish", "blue"),
            ("greenish", "green"),
            ("greyish", "gray"),
            ("orangey", "orange"),
            ("yellowish", "yellow"),
            ("pinkish", "pink"),
        ] {
            assert_eq!(name(word), Some(value), "{word}");
        }
        for word in ["apple", "table", "my", "very", "they"] {
            assert_eq!(name(word), None, "{word}");
        }
    }

    #[test]
    fn violet_and_purple_go_to_a_neighbouring_hue() {
        for word in ["violet", "purple", "lavender", "lilac", "magenta"] {
            let v = name(word).unwrap();
            assert!(["blue", "pink", "red"].contains(&v), "{word} -> {v}");
        }
        // Light greys are nearer white than the mid grey of the ten.
        assert!(["gray", "white"].contains(&name("silver").unwrap()));
    }
}
