//! Attribute vocabularies shared by perception, planner and the simulated user.
//!
//! The order is part of the wire contract: probability vectors and offered values index into it.

/// Colour words, in the order of every colour probability vector.
pub const COLORS: [&str; N_COLORS] = [
    "white", "black", "red", "blue", "green", "brown", "yellow", "gray", "pink", "orange",
];

/// Number of colour values.
pub const N_COLORS: usize = 10;

/// Location words: a 3x3 grid of the image, row-major (u to the right, v down).
pub const LOCATIONS: [&str; N_LOCATIONS] = [
    "top-left",
    "top-middle",
    "top-right",
    "middle-left",
    "center",
    "middle-right",
    "bottom-left",
    "bottom-middle",
    "bottom-right",
];

/// Number of location values.
pub const N_LOCATIONS: usize = 9;

/// Centre of location cell `k` in normalised image coordinates (u, v), each in {1/6, 1/2, 5/6}.
pub fn location_cell_centre(k: usize) -> [f64; 2] {
    let centre = |i: usize| (2 * i + 1) as f64 / 6.0;
    [centre(k % 3), centre(k / 3)]
}

/// The location cell holding normalised image position (u, v) (each in [0, 1]; outside values
/// fall into the nearest border cell).
pub fn location_cell(u: f64, v: f64) -> usize {
    let third = |x: f64| ((x * 3.0).floor().clamp(0.0, 2.0)) as usize;
    third(v) * 3 + third(u)
}

/// The location row of an object centred at normalised image position (u, v):
/// `softmax(-lambda * d)` with `d` the distances to the nine cell centres.
pub fn location_distribution(u: f64, v: f64, lambda: f64) -> [f64; N_LOCATIONS] {
    let mut row = [0.0; N_LOCATIONS];
    for (k, r) in row.iter_mut().enumerate() {
        let [cu, cv] = location_cell_centre(k);
        *r = -lambda * ((u - cu).powi(2) + (v - cv).powi(2)).sqrt();
    }
    // Subtract the maximum before exponentiating so a large lambda cannot overflow.
    let max = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut sum = 0.0;
    for r in row.iter_mut() {
        *r = (*r - max).exp();
        sum += *r;
    }
    row.map(|r| r / sum)
}

crate::wire_code! {
    /// An attribute concept the robot can ask about.
    pub enum Attribute {
        /// Colour, values [`COLORS`].
        Color = 0,
        /// Image location, values [`LOCATIONS`].
        Location = 1,
    }
}

impl Attribute {
    /// The words of this attribute's values.
    pub const fn values(self) -> &'static [&'static str] {
        match self {
            Attribute::Color => &COLORS,
            Attribute::Location => &LOCATIONS,
        }
    }

    /// Lower-case name ("color", "location").
    pub const fn name(self) -> &'static str {
        match self {
            Attribute::Color => "color",
            Attribute::Location => "location",
        }
    }

    /// Index of `word` among this attribute's values.
    pub fn value_index(self, word: &str) -> Option<usize> {
        self.values().iter().position(|w| *w == word)
    }
}

/// The widest attribute vocabulary; sizes the offered-values array of a question.
pub const MAX_ATTRIBUTE_VALUES: usize = 16;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire_code::WireCode;

    #[test]
    fn cell_centres_are_row_major() {
        assert_eq!(location_cell_centre(0), [1.0 / 6.0, 1.0 / 6.0]);
        assert_eq!(location_cell_centre(5), [5.0 / 6.0, 0.5]);
        assert_eq!(location_cell_centre(7), [0.5, 5.0 / 6.0]);
        assert_eq!(LOCATIONS[4], "center");
        for k in 0..N_LOCATIONS {
            let [u, v] = location_cell_centre(k);
            assert_eq!(location_cell(u, v), k);
        }
        assert_eq!(location_cell(-0.5, 1.5), 6);
    }

    #[test]
    fn location_distribution_is_the_softmax_of_negative_scaled_distances() {
        let row = location_distribution(0.5, 0.5, 10.0);
        assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // Centre: d = 0 to "center", 1/3 to edge cells, sqrt(2)/3 to corners.
        let z = 1.0 + 4.0 * (-10.0_f64 / 3.0).exp() + 4.0 * (-10.0 * 2f64.sqrt() / 3.0).exp();
        assert!((row[4] - 1.0 / z).abs() < 1e-12);
        assert!((row[1] - (-10.0_f64 / 3.0).exp() / z).abs() < 1e-12);
        assert!((row[0] - (-10.0 * 2f64.sqrt() / 3.0).exp() / z).abs() < 1e-12);
        assert!(
            location_distribution(0.0, 0.0, 1e6)
                .iter()
                .all(|p| p.is_finite())
        );
    }

    #[test]
    fn codes_and_words_round_trip() {
        for &a in Attribute::ALL {
            assert_eq!(Attribute::decode("a", a.code()), Ok(a));
            assert!(a.values().len() <= MAX_ATTRIBUTE_VALUES);
        }
        assert!(Attribute::decode("a", 7).is_err());
        assert_eq!(Attribute::Color.value_index("red"), Some(2));
        assert_eq!(Attribute::Location.value_index("red"), None);
    }
}
