//! Errors of the native boundary, each naming the file and what was expected and found.
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum MujocoError {
    #[error(
        "libmujoco version mismatch: built for {expected}, loaded {found} ({found_string}); \
         rerun ./scripts/setup and rebuild"
    )]
    VersionMismatch {
        expected: i32,
        found: i32,
        found_string: String,
    },
    #[error("MJCF file {path} does not exist")]
    MissingFile { path: PathBuf },
    #[error("MuJoCo could not load {path}: {message}")]
    Load { path: PathBuf, message: String },
    #[error("mj_makeData failed for the model of {path}")]
    MakeData { path: PathBuf },
    #[error("MuJoCo error: {message}")]
    Engine { message: String },
    #[error(
        "a MuJoCo state for the model of {path} holds {expected} values (mjSTATE_INTEGRATION), got {actual}"
    )]
    StateSize {
        path: PathBuf,
        expected: usize,
        actual: usize,
    },
}

#[derive(Debug, Clone, thiserror::Error)]
pub enum BridgeError {
    #[error("embedded Python could not start: {message}")]
    Init { message: String },
    #[error("{path}: no such file")]
    MissingFile { path: PathBuf },
    #[error(
        "{path}: refused global '{global}': a pickle may only reference numpy's array \
         reconstruction helpers, numpy.ndarray, numpy.dtype and _codecs.encode"
    )]
    RefusedGlobal { path: PathBuf, global: String },
    #[error("{path}: {message}")]
    Unpickle { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Refused { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
    #[error("Python error: {message}")]
    Python { message: String },
    #[error("no OpenGL backend renders here (tried {tried}): {hint}")]
    NoGl { tried: String, hint: &'static str },
}

impl BridgeError {
    /// The error with the path it names rewritten by `rename`.
    pub fn map_path(self, rename: impl Fn(PathBuf) -> PathBuf) -> BridgeError {
        match self {
            BridgeError::MissingFile { path } => BridgeError::MissingFile { path: rename(path) },
            BridgeError::RefusedGlobal { path, global } => BridgeError::RefusedGlobal {
                path: rename(path),
                global,
            },
            BridgeError::Unpickle { path, message } => BridgeError::Unpickle {
                path: rename(path),
                message,
            },
            BridgeError::Refused { path, message } => BridgeError::Refused {
                path: rename(path),
                message,
            },
            BridgeError::Io { path, message } => BridgeError::Io {
                path: rename(path),
                message,
            },
            other => other,
        }
    }
}
