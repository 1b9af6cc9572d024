//! `igrasp model`: the kinematics and dynamics of an arm URDF at one configuration, as JSON.

use controller::model::{ArmChain, ArmDynamics, DOF};
use serde_json::{Value, json};
use std::path::Path;

/// Parses "q1,...,q7" (rad).
pub fn parse_q(text: &str) -> Result<[f64; DOF], String> {
    let values: Result<Vec<f64>, _> = text.split(',').map(|s| s.trim().parse::<f64>()).collect();
    let values = values.map_err(|e| format!("--q {text:?}: {e}"))?;
    let q: [f64; DOF] = values.as_slice().try_into().map_err(|_| {
        format!(
            "--q needs {DOF} comma-separated angles, got {}",
            values.len()
        )
    })?;
    if let Some(i) = q.iter().position(|v| !v.is_finite()) {
        return Err(format!("--q: q{} is not finite", i + 1));
    }
    Ok(q)
}

/// The report: `tcp` (4x4 pose in the base frame, row-major), `jacobian` (6x7 row-major,
/// base-frame axes at the TCP origin, linear rows first), `gravity` (7 torques, g = 9.81 along
/// -z of the base), `mass_matrix` (7x7 row-major).
/// `urdf` defaults to the project's config/panda.urdf.
pub fn model_report(urdf: Option<&Path>, tcp_link: &str, q: &[f64; DOF]) -> Result<Value, String> {
    let chain = match urdf {
        Some(path) => ArmChain::from_urdf_file(path, tcp_link)
            .map_err(|e| format!("{}: {e}", path.display()))?,
        None => ArmChain::from_urdf_str(controller::model::PANDA_URDF, tcp_link)
            .map_err(|e| format!("config/panda.urdf: {e}"))?,
    };
    if let Some((i, name)) = chain.limit_violation(q) {
        let j = &chain.joints[i];
        return Err(format!(
            "q{} = {} is outside the limits [{}, {}] of joint {name}",
            i + 1,
            q[i],
            j.lower,
            j.upper
        ));
    }
    let frames = chain.forward(q);
    let tcp = frames.tcp.to_homogeneous();
    let jac = chain.jacobian(&frames);
    let dynamics = ArmDynamics::new(chain);
    let m = dynamics.mass_matrix(q);
    let rows = |r: usize, c: usize, at: &dyn Fn(usize, usize) -> f64| -> Vec<f64> {
        (0..r)
            .flat_map(|i| (0..c).map(move |k| (i, k)))
            .map(|(i, k)| at(i, k))
            .collect()
    };
    Ok(json!({
        "tcp": rows(4, 4, &|i, k| tcp[(i, k)]),
        "jacobian": rows(6, DOF, &|i, k| jac[(i, k)]),
        "gravity": dynamics.gravity(q).to_vec(),
        "mass_matrix": rows(DOF, DOF, &|i, k| m[(i, k)]),
    }))
}
