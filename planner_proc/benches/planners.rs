//! Decision time of Attr-POMDP, FETCH-POMDP and INGRESS-POMDP at depth 3 as the number of
//! objects grows, with ambiguous scores (a few objects alike) and with every score equal (so no
//! object can be ruled out up front).
//!
//! `cargo bench -p planner_proc --bench planners`

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use igrasp_config::Config;
use planner_proc::generator::{Ambiguity, GeneratorConfig, generate};
use planner_proc::{AttrPomdp, ObjectPomdp, ObjectQuestions, PreparedEpisode};
use std::hint::black_box;
use std::time::Duration;

fn episode(n: usize, ambiguity: Ambiguity, config: &Config) -> PreparedEpisode {
    let e = &generate(&GeneratorConfig {
        episodes: 1,
        objects: (n, n),
        ambiguity,
        seed: 3,
    })[0];
    PreparedEpisode::new(e, &config.planner).expect("default attributes")
}

fn planners(c: &mut Criterion) {
    let config = Config::defaults().expect("defaults");
    let attr = AttrPomdp::new(&config.planner);
    let fetch = ObjectPomdp::new(&config.planner, ObjectQuestions::Point);
    let ingress = ObjectPomdp::new(&config.planner, ObjectQuestions::PointAndDescribe);
    for (label, ambiguity) in [
        ("ambiguous", Ambiguity::Category),
        ("equal", Ambiguity::None),
    ] {
        let mut group = c.benchmark_group(format!("decision_{label}"));
        group
            .sample_size(10)
            .warm_up_time(Duration::from_millis(300))
            .measurement_time(Duration::from_secs(2));
        for n in [4, 8, 10, 16, 32] {
            let e = episode(n, ambiguity, &config);
            group.bench_with_input(BenchmarkId::new("attr", n), &e, |b, e| {
                b.iter(|| attr.decide(&e.model, black_box(&e.initial_belief), 0))
            });
            group.bench_with_input(BenchmarkId::new("fetch", n), &e, |b, e| {
                b.iter(|| fetch.decide(&e.model, black_box(&e.initial_belief)))
            });
            group.bench_with_input(BenchmarkId::new("ingress", n), &e, |b, e| {
                b.iter(|| ingress.decide(&e.model, black_box(&e.initial_belief)))
            });
        }
        group.finish();
    }
}

criterion_group!(benches, planners);
criterion_main!(benches);
