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
static ENVIRONMENT: OnceLock<Result<(Environment, PathBuf), RuntimeError>> = OnceLock::new();

/// Why ONNX Runtime cannot serve this process.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RuntimeError {
    /// No library where it was looked for.
    #[error(
        "ONNX Runtime {ONNXRUNTIME_VERSION} not found (looked at {}); run tools/setup.sh, or set \
         perception.onnxruntime_library",
        list(looked_at)
    )]
    NotFound {
        /// The places looked at, in order.
        looked_at: Vec<PathBuf>,
    },
    /// The library would not load or start.
    #[error("{}: cannot load ONNX Runtime: {why}", library.display())]
    Load {
        /// The library.
        library: PathBuf,
        /// ONNX Runtime's message.
        why: String,
    },
    /// Another library is loaded in this process already.
    #[error(
        "ONNX Runtime is already loaded from {} in this process; {} cannot be loaded as well",
        loaded.display(),
        configured.display()
    )]
    AlreadyLoaded {
        /// The library loaded.
        loaded: PathBuf,
        /// The one asked for.
        configured: PathBuf,
    },
}

fn list(paths: &[PathBuf]) -> String {
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    names.join(", ")
}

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
            return Err(RuntimeError::NotFound { looked_at: tried });
        };
        let failed = |e: &dyn std::fmt::Display| RuntimeError::Load {
            library: lib.clone(),
            why: e.to_string(),
        };
        let env = ort::init_from(lib)
            .map_err(|e| failed(&e))?
            .with_name("igrasp")
            .build()
            .map_err(|e| failed(&e))?;
        Ok((env, lib.clone()))
    });
    match outcome {
        Ok((_, loaded)) if !configured.is_empty() && Path::new(configured) != loaded => {
            Err(ModelError::Runtime(RuntimeError::AlreadyLoaded {
                loaded: loaded.clone(),
                configured: PathBuf::from(configured),
            }))
        }
        Ok((env, _)) => Ok(env),
        Err(e) => Err(ModelError::Runtime(e.clone())),
    }
}
