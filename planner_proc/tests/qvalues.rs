//! Attr-POMDP's Q-values against a brute-force enumeration written here from the model's text,
//! independently of the planner: normalised beliefs, explicit observation probabilities, every
//! branch materialised.

use igrasp_config::Config;
use planner_proc::generator::{Ambiguity, GeneratorConfig, generate};
use planner_proc::{AttrPomdp, PreparedEpisode};
use shm_types::vocabulary::location_cell_centre;

struct Problem {
    /// Attribute rows: rows[a][x][o].
    rows: Vec<Vec<Vec<f64>>>,
    eps: f64,
    point_yes: f64,
}

fn observation(p: &Problem, a: usize, x: usize, o: usize) -> f64 {
    let m = p.rows[a][x].len() as f64;
    (1.0 - p.eps) * p.rows[a][x][o] + p.eps / m
}

/// b' = p(o|x) b / Z, unchanged when Z < 1e-12; returns (b', p(o | b)).
fn update(b: &[f64], likelihood: impl Fn(usize) -> f64) -> (Vec<f64>, f64) {
    let unnormalised: Vec<f64> = b
        .iter()
        .enumerate()
        .map(|(x, bx)| likelihood(x) * bx)
        .collect();
    let z: f64 = unnormalised.iter().sum();
    if z < 1e-12 {
        (b.to_vec(), z)
    } else {
        (unnormalised.iter().map(|v| v / z).collect(), z)
    }
}

fn best_index(b: &[f64]) -> usize {
    let mut best = 0;
    for x in 1..b.len() {
        if b[x] > b[best] {
            best = x;
        }
    }
    best
}

fn v(p: &Problem, b: &[f64], d: u32, asked: &[bool]) -> f64 {
    let grasp = 2.0 * b[best_index(b)] - 1.0;
    if d == 0 {
        return grasp;
    }
    let mut best = grasp;
    for a in 0..p.rows.len() {
        if !asked[a] {
            best = best.max(q_attribute(p, b, d, asked, a));
        }
    }
    best.max(q_point(p, b, d, asked))
}

fn q_attribute(p: &Problem, b: &[f64], d: u32, asked: &[bool], a: usize) -> f64 {
    let mut now_asked = asked.to_vec();
    now_asked[a] = true;
    let m = p.rows[a][0].len();
    let mut q = -0.1;
    for o in 0..m {
        let (next, prob) = update(b, |x| observation(p, a, x, o));
        if prob > 0.0 {
            q += prob * v(p, &next, d - 1, &now_asked);
        }
    }
    q
}

fn q_point(p: &Problem, b: &[f64], d: u32, asked: &[bool]) -> f64 {
    let xb = best_index(b);
    let mut q = -0.3;
    for yes in [true, false] {
        let (next, prob) = update(b, |x| {
            if (x == xb) == yes {
                p.point_yes
            } else {
                1.0 - p.point_yes
            }
        });
        if prob > 0.0 {
            q += prob * v(p, &next, d - 1, asked);
        }
    }
    q
}

fn problem_of(e: &planner_proc::episode::Episode, config: &Config) -> (Problem, Vec<f64>) {
    let lambda = config.planner.location_lambda;
    let colour_rows = e.objects.iter().map(|o| {
        let s: f64 = o.color.iter().sum();
        o.color
            .iter()
            .map(|c| if s > 0.0 { c / s } else { 0.1 })
            .collect()
    });
    let location_rows = e.objects.iter().map(|o| {
        let e: Vec<f64> = (0..9)
            .map(|k| {
                let [cu, cv] = location_cell_centre(k);
                (-lambda * ((o.center[0] - cu).powi(2) + (o.center[1] - cv).powi(2)).sqrt()).exp()
            })
            .collect();
        let s: f64 = e.iter().sum();
        e.iter().map(|v| v / s).collect()
    });
    let scores: Vec<f64> = e.objects.iter().map(|o| o.score.max(0.0)).collect();
    let total: f64 = scores.iter().sum();
    let b0 = if total > 0.0 {
        scores.iter().map(|s| s / total).collect()
    } else {
        vec![1.0 / scores.len() as f64; scores.len()]
    };
    let problem = Problem {
        rows: vec![colour_rows.collect(), location_rows.collect()],
        eps: config.planner.attribute_noise,
        point_yes: config.planner.point_yes_probability,
    };
    (problem, b0)
}

#[test]
fn q_values_match_brute_force_to_1e_9() {
    let config = Config::defaults().unwrap();
    let mut compared = 0;
    for ambiguity in [Ambiguity::Full, Ambiguity::Category, Ambiguity::None] {
        let episodes = generate(&GeneratorConfig {
            episodes: 6,
            objects: (2, 9),
            ambiguity,
            seed: 21,
        });
        for e in &episodes {
            let (problem, b0) = problem_of(e, &config);
            let prepared = PreparedEpisode::new(e, &config.planner).unwrap();
            assert_eq!(prepared.initial_belief.probabilities(), b0.as_slice());
            for depth in 0..=3 {
                let q = AttrPomdp::new(&config.planner).with_depth(depth).q_values(
                    &prepared.model,
                    &prepared.initial_belief,
                    0,
                );
                let asked = [false, false];
                assert!((q.grasp.1 - (2.0 * b0[best_index(&b0)] - 1.0)).abs() < 1e-12);
                assert_eq!(q.grasp.0, best_index(&b0));
                if depth == 0 {
                    continue;
                }
                for a in 0..2 {
                    let expected = q_attribute(&problem, &b0, depth, &asked, a);
                    let got = q.ask_attribute[a].unwrap();
                    assert!(
                        (got - expected).abs() < 1e-9,
                        "{} depth {depth} attribute {a}: {got} vs {expected}",
                        e.id
                    );
                }
                let expected = q_point(&problem, &b0, depth, &asked);
                assert!(
                    (q.ask_point.1 - expected).abs() < 1e-9,
                    "{} depth {depth} point: {} vs {expected}",
                    e.id,
                    q.ask_point.1
                );
                compared += 1;
            }
        }
    }
    assert_eq!(compared, 18 * 3);
}

#[test]
fn an_attribute_already_asked_is_not_offered_again() {
    let config = Config::defaults().unwrap();
    let e = &generate(&GeneratorConfig {
        episodes: 1,
        objects: (6, 6),
        ambiguity: Ambiguity::None,
        seed: 2,
    })[0];
    let prepared = PreparedEpisode::new(e, &config.planner).unwrap();
    let (problem, b0) = problem_of(e, &config);
    let q =
        AttrPomdp::new(&config.planner).q_values(&prepared.model, &prepared.initial_belief, 0b01);
    assert_eq!(q.ask_attribute[0], None);
    let expected = q_attribute(&problem, &b0, 3, &[true, false], 1);
    assert!((q.ask_attribute[1].unwrap() - expected).abs() < 1e-9);
}
