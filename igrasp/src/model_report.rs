//! `igrasp model`: the kinematics and dynamics of an arm URDF at one configuration, as JSON.

use crate::arguments::{ArgumentError, parse_numbers};
use robot_model::{ArmChain, ArmDynamics, DOF, ModelError};
use serde_json::{Value, json};
use std::path::Path;

/// Parses "q1,...,q7" given to `--q`, rad.
pub fn parse_q(text: &str) -> Result<[f64; DOF], ArgumentError> {
    parse_numbers("--q", text, "angles")
}

/// Why a URDF cannot be reported at a configuration.
#[derive(Debug, thiserror::Error)]
pub enum ModelReportError {
    /// The URDF is no 7-DOF arm with that TCP link.
    #[error("{file}: {source}")]
    Urdf {
        /// The file (`config/panda.urdf` for the project's own).
        file: String,
        /// What is wrong with it.
        source: ModelError,
    },
    /// A joint angle is outside its joint's limits.
    #[error("q{} = {q} is outside the limits [{lower}, {upper}] of joint {joint}", index + 1)]
    OutsideLimits {
        /// The joint's index, 0-based.
        index: usize,
        /// Its name in the URDF.
        joint: String,
        /// The angle, rad.
        q: f64,
        /// Its lower limit, rad.
        lower: f64,
        /// Its upper limit, rad.
        upper: f64,
    },
}

/// The report: `tcp` (4x4 pose in the base frame, row-major), `jacobian` (6x7 row-major,
/// base-frame axes at the TCP origin, linear rows first), `gravity` (7 torques, g = 9.81 along
/// -z of the base), `mass_matrix` (7x7 row-major).
/// `urdf` defaults to the project's config/panda.urdf.
pub fn model_report(
    urdf: Option<&Path>,
    tcp_link: &str,
    q: &[f64; DOF],
) -> Result<Value, ModelReportError> {
    let chain = match urdf {
        Some(path) => {
            ArmChain::from_urdf_file(path, tcp_link).map_err(|source| ModelReportError::Urdf {
                file: path.display().to_string(),
                source,
            })?
        }
        None => ArmChain::from_urdf_str(robot_model::PANDA.urdf, tcp_link).map_err(|source| {
            ModelReportError::Urdf {
                file: "config/panda.urdf".into(),
                source,
            }
        })?,
    };
    if let Some((index, name)) = chain.limit_violation(q) {
        let j = &chain.joints[index];
        return Err(ModelReportError::OutsideLimits {
            index,
            joint: name.to_string(),
            q: q[index],
            lower: j.lower,
            upper: j.upper,
        });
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
