//! One ONNX model: loaded from bytes whose SHA-256 is checked, its single input and output
//! checked against the contract, run on caller buffers.

use super::ModelError;
use ort::session::Session;
use ort::value::{TensorElementType, TensorRef, ValueType};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// What the contract says of a tensor: element type and dimensions (`None`: any size, such as
/// the batch).
#[derive(Debug, Clone, PartialEq)]
pub struct TensorSpec {
    /// Element type.
    pub ty: TensorElementType,
    /// Dimensions.
    pub dims: Vec<Option<i64>>,
}

/// A loaded model.
pub struct OnnxModel {
    file: PathBuf,
    session: Session,
    input: String,
    output: String,
    output_spec: TensorSpec,
}

/// Reads `file` and checks it against `sha256` (hex).
pub fn read_checked(file: &Path, sha256: &str) -> Result<Vec<u8>, ModelError> {
    let bytes = std::fs::read(file).map_err(|e| ModelError::Read {
        file: file.to_path_buf(),
        message: e.to_string(),
    })?;
    let actual: String = Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    if actual != sha256.to_ascii_lowercase() {
        return Err(ModelError::Hash {
            file: file.to_path_buf(),
            expected: sha256.to_owned(),
            actual,
        });
    }
    Ok(bytes)
}

impl OnnxModel {
    /// Loads `file` (checked against `sha256`) and checks that it has one input named `input`
    /// and one output named `output` of the given specs.
    pub fn load(
        file: &Path,
        sha256: &str,
        (input, input_spec): (&str, TensorSpec),
        (output, output_spec): (&str, TensorSpec),
        configured_runtime: &str,
    ) -> Result<Self, ModelError> {
        let bytes = read_checked(file, sha256)?;
        let env = super::runtime::environment(configured_runtime)?;
        let ort_error = |e: String| ModelError::Load {
            file: file.to_path_buf(),
            message: e,
        };
        let session = Session::builder(env)
            .map_err(|e| ort_error(e.to_string()))?
            .with_intra_threads(1)
            .map_err(|e| ort_error(e.to_string()))?
            .commit_from_memory(&bytes)
            .map_err(|e| ort_error(e.to_string()))?;
        let contract = |message: String| ModelError::Contract {
            file: file.to_path_buf(),
            message,
        };
        let check = |kind: &str, outlets: &[ort::value::Outlet], name: &str, spec: &TensorSpec| {
            let [outlet] = outlets else {
                return Err(contract(format!(
                    "has {} {kind}s; the contract wants one",
                    outlets.len()
                )));
            };
            if outlet.name() != name {
                return Err(contract(format!(
                    "{kind} is named {:?}; the manifest says {name:?}",
                    outlet.name()
                )));
            }
            let ValueType::Tensor { ty, shape, .. } = outlet.dtype() else {
                return Err(contract(format!("{kind} {name:?} is not a tensor")));
            };
            let fits = shape.len() == spec.dims.len()
                && shape
                    .iter()
                    .zip(&spec.dims)
                    .all(|(d, want)| want.is_none_or(|w| *d == w || *d < 0));
            if *ty != spec.ty || !fits {
                return Err(contract(format!(
                    "{kind} {name:?} is {ty:?} {:?}; the contract wants {:?} {}",
                    &shape[..],
                    spec.ty,
                    describe(&spec.dims)
                )));
            }
            Ok(())
        };
        check("input", session.inputs(), input, &input_spec)?;
        check("output", session.outputs(), output, &output_spec)?;
        Ok(Self {
            file: file.to_path_buf(),
            session,
            input: input.to_owned(),
            output: output.to_owned(),
            output_spec,
        })
    }

    /// Runs on `data` of `shape` and copies the output into `out`, returning its shape; the
    /// output must match the contract with `batch` as its first dimension.
    pub fn run<T: ort::value::PrimitiveTensorElementType + std::fmt::Debug + Clone + 'static>(
        &mut self,
        shape: &[usize],
        data: &[T],
        batch: usize,
        out: &mut Vec<f32>,
    ) -> Result<(), ModelError> {
        let failed = |message: String| ModelError::Run {
            file: self.file.clone(),
            message,
        };
        let tensor = TensorRef::from_array_view((shape.to_vec(), data))
            .map_err(|e| failed(e.to_string()))?;
        let outputs = self
            .session
            .run(ort::inputs![self.input.as_str() => tensor])
            .map_err(|e| failed(e.to_string()))?;
        let (got, values) = outputs[self.output.as_str()]
            .try_extract_tensor::<f32>()
            .map_err(|e| failed(e.to_string()))?;
        let mut want = self.output_spec.dims.clone();
        want[0] = Some(batch as i64);
        let fits = got.len() == want.len()
            && got
                .iter()
                .zip(&want)
                .all(|(d, w)| w.is_none_or(|w| *d == w));
        if !fits {
            return Err(failed(format!(
                "output is {:?}; the contract wants {}",
                &got[..],
                describe(&want)
            )));
        }
        if let Some(bad) = values.iter().position(|v| !v.is_finite()) {
            return Err(failed(format!("output value {bad} is not finite")));
        }
        out.clear();
        out.extend_from_slice(values);
        Ok(())
    }

    /// The model's file.
    pub fn file(&self) -> &Path {
        &self.file
    }
}

fn describe(dims: &[Option<i64>]) -> String {
    let d: Vec<String> = dims
        .iter()
        .map(|d| d.map_or("N".to_owned(), |d| d.to_string()))
        .collect();
    format!("[{}]", d.join(", "))
}
