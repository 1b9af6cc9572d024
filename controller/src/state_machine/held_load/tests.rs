use super::*;
use robot_model::PANDA;

fn model() -> ArmDynamics {
    ArmDynamics::new(PANDA.chain().unwrap())
}

fn at_tcp(mass: f64) -> Payload {
    Payload {
        mass,
        com_in_tcp: Vector3::zeros(),
    }
}

/// Deterministic noise in [-amplitude, amplitude], not zero-mean over a short window.
fn noise(k: u64, amplitude: f64) -> f64 {
    let x = k
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    ((x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * amplitude
}

/// A window of 250 states at `q` whose torques are `tau` plus noise, the arm still.
fn window_of(q: &[f64; DOF], tau: &[f64; DOF], seed: u64) -> WeighingWindow {
    let mut w = WeighingWindow::default();
    for k in 0..250 {
        let noisy: [f64; DOF] =
            core::array::from_fn(|i| tau[i] + noise(seed + 7 * k + i as u64, 0.1));
        w.add(&noisy, q, &[0.001; DOF]);
    }
    w
}

#[test]
fn the_tare_takes_out_what_the_arm_model_gets_wrong() {
    let m = model();
    let q_pre = [0.3, 0.05, -0.2, -1.9, 0.1, 1.95, 0.6];
    let q_lifted = [0.3, 0.1, -0.2, -1.8, 0.1, 1.9, 0.6];
    // A gravity model off by 2 Nm at joint 2 and 1.5 Nm at joint 4 reads as a few hundred grams.
    let mut bias = [0.0; DOF];
    (bias[1], bias[3]) = (2.0, -1.5);
    let tare = window_of(&q_pre, &bias, 1).mean_tau().unwrap();
    let weight = m.payload_gravity(&q_lifted, &at_tcp(0.42));
    let lifted: [f64; DOF] = core::array::from_fn(|i| weight[i] + bias[i]);
    let w = window_of(&q_lifted, &lifted, 2);
    assert!(w.still());
    let e = w.estimate(&m, &tare).unwrap();
    assert!((e.mass_kg - 0.42).abs() < 0.01, "{e:?}");
    assert_eq!(e.weighing(true), Weighing::Load(Some(at_tcp(e.mass_kg))));
    let untared = w.estimate(&m, &[0.0; DOF]).unwrap();
    assert!(
        (untared.mass_kg - 0.42).abs() > 0.1 || untared.residual_nm > MAX_RESIDUAL_NM,
        "the bias alone would have been {untared:?}"
    );
    assert_eq!(WeighingWindow::default().estimate(&m, &tare), None);
}

#[test]
fn a_weighing_that_is_not_a_weight_at_the_tcp_is_unclear() {
    let m = model();
    let per_kg = m.payload_gravity(&PANDA.ready_q_rad, &at_tcp(1.0));
    let of = |mass: f64| {
        identify(
            &m,
            &PANDA.ready_q_rad,
            &core::array::from_fn(|i| mass * per_kg[i]),
        )
    };
    assert_eq!(
        of(0.5).weighing(true),
        Weighing::Load(Some(at_tcp(of(0.5).mass_kg)))
    );
    assert_eq!(
        of(0.01).weighing(true),
        Weighing::Load(None),
        "noise is no load"
    );
    assert_eq!(of(0.5).weighing(false), Weighing::Unclear, "the arm moved");
    assert_eq!(
        of(3.5).weighing(true),
        Weighing::Unclear,
        "beyond the rated payload"
    );
    assert_eq!(
        of(-0.3).weighing(true),
        Weighing::Unclear,
        "something pulls the hand up"
    );
    // A push no weight at the TCP explains: the hand against something.
    let mut pushed: [f64; DOF] = core::array::from_fn(|i| 0.5 * per_kg[i]);
    pushed[0] += 3.0;
    let e = identify(&m, &PANDA.ready_q_rad, &pushed);
    assert!(e.residual_nm > MAX_RESIDUAL_NM, "{e:?}");
    assert_eq!(e.weighing(true), Weighing::Unclear);
    let mut moving = WeighingWindow::default();
    moving.add(
        &[0.0; DOF],
        &PANDA.ready_q_rad,
        &[0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert!(!moving.still());
}

#[test]
fn an_arm_that_takes_loads_has_each_change_pending_until_it_takes_it() {
    let m = model();
    let q = PANDA.ready_q_rad;
    let payload = at_tcp(0.3);
    let weight = m.payload_gravity(&q, &payload);
    let mut told = HeldLoad::new(true);
    assert_eq!(told.pending(), None);
    told.set(Some(payload));
    let change = told.pending().unwrap();
    assert_eq!(change.load, Some(payload));
    assert_eq!(
        told.feedforward(&m, &q),
        weight,
        "carried by the controller meanwhile"
    );
    told.set(Some(payload));
    assert_eq!(told.pending(), Some(change), "the same load is no change");
    told.taken(change);
    assert_eq!(told.pending(), None);
    assert_eq!(told.feedforward(&m, &q), [0.0; DOF], "the arm carries it");
    assert_eq!(told.gravity(&m, &q), weight, "and it is still held");
    told.set(None);
    let dropped = told.pending().unwrap();
    let minus: [f64; DOF] = core::array::from_fn(|i| -weight[i]);
    assert_eq!(
        told.feedforward(&m, &q),
        minus,
        "the arm still carries what fell"
    );
    told.taken(change);
    assert_eq!(
        told.pending(),
        Some(dropped),
        "an older change taken is not the new one"
    );
    told.taken(dropped);
    assert_eq!(told.feedforward(&m, &q), [0.0; DOF]);

    let mut untold = HeldLoad::new(false);
    untold.set(Some(payload));
    assert_eq!(untold.pending(), None);
    assert_eq!(untold.held(), Some(payload));
    assert_eq!(
        untold.feedforward(&m, &q),
        weight,
        "the controller carries it alone"
    );
    assert_eq!(HeldLoad::new(false).gravity(&m, &q), [0.0; DOF]);
}

#[test]
fn only_a_hand_heard_letting_go_for_a_while_drops_the_load() {
    let mut load = HeldLoad::new(false);
    load.hold(Some(at_tcp(0.3)), 0.05);
    // Not heard: the object may still be there.
    for _ in 0..1000 {
        assert_eq!(load.note_hand(shm_types::GRASP_UNHEARD, 0.08), None);
    }
    // A soft object squeezed out of the grasp window, the fingers where they were.
    for _ in 0..1000 {
        assert_eq!(load.note_hand(0, 0.052), None);
    }
    // A glitch shorter than the release count, then grasped again.
    for _ in 0..RELEASE_STATES - 1 {
        assert_eq!(load.note_hand(0, 0.07), None);
    }
    assert_eq!(load.note_hand(1, 0.05), None);
    assert!(load.held().is_some());
    // Opened: dropped on the last of the states in a row that say so.
    for _ in 0..RELEASE_STATES - 1 {
        assert_eq!(load.note_hand(0, 0.08), None);
    }
    assert_eq!(load.note_hand(0, 0.08), Some(at_tcp(0.3)));
    assert_eq!(load.held(), None);
    assert_eq!(load.note_hand(0, 0.08), None, "nothing left to drop");
}
