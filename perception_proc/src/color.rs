//! Colour attribute: a distribution over [`shm_types::COLORS`] from an object's mean RGB.
//!
//! Each colour has a prototype; a pixel's distance to it is taken after the best brightness
//! scaling in [0.5, 1] (shading darkens surfaces away from the light), and the distribution is a
//! Gaussian kernel on that distance, normalised.

use shm_types::N_COLORS;

/// 8-bit RGB prototypes in [`shm_types::COLORS`] order.
pub const PROTOTYPES: [[f64; 3]; N_COLORS] = [
    [245.0, 245.0, 245.0], // white
    [20.0, 20.0, 20.0],    // black
    [200.0, 30.0, 35.0],   // red
    [40.0, 70.0, 190.0],   // blue
    [80.0, 175.0, 60.0],   // green
    [130.0, 85.0, 45.0],   // brown
    [230.0, 210.0, 60.0],  // yellow
    [128.0, 128.0, 128.0], // gray
    [240.0, 150.0, 180.0], // pink
    [240.0, 140.0, 30.0],  // orange
];

/// Kernel width, 8-bit RGB units.
const SIGMA: f64 = 30.0;

/// Probability of each colour for mean colour `rgb` (8-bit units); sums to 1.
pub fn color_distribution(rgb: [f64; 3]) -> [f64; N_COLORS] {
    let mut p = [0.0; N_COLORS];
    for (k, proto) in PROTOTYPES.iter().enumerate() {
        let dot = |a: &[f64; 3], b: &[f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let scale = (dot(&rgb, proto) / dot(proto, proto)).clamp(0.5, 1.0);
        let d2: f64 = (0..3).map(|c| (rgb[c] - scale * proto[c]).powi(2)).sum();
        p[k] = -d2 / (2.0 * SIGMA * SIGMA);
    }
    let max = p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let sum: f64 = p
        .iter_mut()
        .map(|v| {
            *v = (*v - max).exp();
            *v
        })
        .sum();
    p.map(|v| v / sum)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn argmax(p: &[f64]) -> usize {
        (0..p.len()).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap()
    }

    #[test]
    fn prototypes_and_shaded_prototypes_classify_as_themselves() {
        for (k, proto) in PROTOTYPES.iter().enumerate() {
            assert_eq!(
                argmax(&color_distribution(*proto)),
                k,
                "{}",
                shm_types::COLORS[k]
            );
            if k != 0 && k != 7 && k != 1 {
                let shaded = proto.map(|c| c * 0.7);
                assert_eq!(
                    argmax(&color_distribution(shaded)),
                    k,
                    "shaded {}",
                    shm_types::COLORS[k]
                );
            }
        }
        let p = color_distribution([90.0, 180.0, 60.0]);
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12 && p[4] > 0.9);
    }
}
