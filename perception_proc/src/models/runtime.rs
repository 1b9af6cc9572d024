//! Finding and loading ONNX Runtime's shared library (ort's `load-dynamic`): once per process.

use super::ModelError;
use ort::environment::Environment;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The ONNX Runtime version `ort` 2.0.0-rc.15 is built against (its API version 31).
pub const ONNXRUNTIME_VERSION: &str = "1.31";

/// Where `tools/setup.sh` puts the library, relative to the workspace root.
const INSTALLED: &str = ".deps/onnxruntime/libonnxruntime.so";

/// The environment and the library it was loaded from: a process loads ONNX Runtime once.
static ENVIRONMENT: OnceLock<Result<(Environment, PathBuf), String>> = OnceLock::new();

/// The places looked at, in order: the configured library, then `.deps/` of the workspace this
/// binary was built in, then `.deps/` above the executable's folder (an installed tree).
pub fn candidates(configured: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if !configured.is_empty() {
        out.push(PathBuf::from(configured));
        return out;
    }
    out.push(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join(INSTALLED),
    );
    if let Ok(exe) = std::env::current_exe() {
        for dir in exe.ancestors().skip(1).take(4) {
            out.push(dir.join(INSTALLED));
        }
    }
    out
}

/// The process's ONNX Runtime environment, loading the library on first use. `configured` is
/// `perception.onnxruntime_library` ("" to search). A process loads one library: later calls
/// get the first outcome, and a call naming another library is refused.
pub fn environment(configured: &str) -> Result<&'static Environment, ModelError> {
    let outcome = ENVIRONMENT.get_or_init(|| {
        let tried = candidates(configured);
        let Some(lib) = tried.iter().find(|p| p.is_file()) else {
            let list: Vec<String> = tried.iter().map(|p| p.display().to_string()).collect();
            return Err(format!(
                "ONNX Runtime {ONNXRUNTIME_VERSION} not found (looked at {}); run tools/setup.sh, \
                 or set perception.onnxruntime_library",
                list.join(", ")
            ));
        };
        let env = ort::init_from(lib)
            .map_err(|e| format!("{}: cannot load ONNX Runtime: {e}", lib.display()))?
            .with_name("igrasp")
            .build()
            .map_err(|e| format!("{}: {e}", lib.display()))?;
        Ok((env, lib.clone()))
    });
    match outcome {
        Ok((_, loaded)) if !configured.is_empty() && Path::new(configured) != loaded => {
            Err(ModelError::Runtime(format!(
                "ONNX Runtime is already loaded from {} in this process; {configured} cannot be \
                 loaded as well",
                loaded.display()
            )))
        }
        Ok((env, _)) => Ok(env),
        Err(m) => Err(ModelError::Runtime(m.clone())),
    }
}
