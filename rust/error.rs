//! The library's error type: every variant names the thing at fault and the expected and
//! actual values, so a user can fix the input without reading the source.
use std::path::PathBuf;

pub use mjil_bindings::{BridgeError, MujocoError};

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Mujoco(#[from] MujocoError),
    #[error(transparent)]
    Bridge(#[from] BridgeError),
    #[error("unknown env id '{id}'; known ids: {known}")]
    UnknownEnv { id: String, known: String },
    #[error("{env}: unknown option '{name}'; options of this env: {known}")]
    UnknownOption {
        env: String,
        name: String,
        known: String,
    },
    #[error("{env}: option '{name}' expects {expected}, got '{value}'")]
    BadOption {
        env: String,
        name: String,
        expected: &'static str,
        value: String,
    },
    #[error("{env}: action has length {actual}, expected {expected}")]
    ActionLength {
        env: String,
        expected: usize,
        actual: usize,
    },
    #[error("{env}: action[{index}] is {value}; actions must be finite")]
    NonFiniteAction {
        env: String,
        index: usize,
        value: f64,
    },
    #[error("{env}: {field} has length {actual}, the model expects {expected}")]
    StateLength {
        env: String,
        field: &'static str,
        expected: usize,
        actual: usize,
    },
    #[error("{env}: a saved env state's {field} is '{actual}', this env expects {expected}")]
    StateMismatch {
        env: String,
        field: &'static str,
        expected: String,
        actual: String,
    },
    #[error("gymnasium's MuJoCo assets not found at {path}: run ./scripts/setup")]
    MissingAssets { path: PathBuf },
    #[error("{path}: field '{field}': {message}")]
    BadFile {
        path: PathBuf,
        field: String,
        message: String,
    },
    #[error("{path}: {what} width is {actual}, but {env} expects {expected}{hint}")]
    WidthMismatch {
        path: PathBuf,
        what: &'static str,
        env: String,
        expected: usize,
        actual: usize,
        hint: String,
    },
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
    #[error("{path}: ffmpeg {action} failed: {message}")]
    Video {
        path: PathBuf,
        action: &'static str,
        message: String,
    },
    #[error(
        "{path}: {holder} is writing this folder; wait for it to end or stop it (one writer per folder)"
    )]
    Busy { path: PathBuf, holder: String },
    #[error("interrupted")]
    Interrupted,
    #[error("invalid setting {name}: {message}")]
    Config { name: String, message: String },
    #[error("unknown setting '{name}'; settings: {known}")]
    UnknownSetting { name: String, known: String },
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// `BadFile`: `path`'s `field` is wrong, as `message` says.
    pub(crate) fn bad_file(
        path: impl Into<PathBuf>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Error {
        Error::BadFile {
            path: path.into(),
            field: field.into(),
            message: message.into(),
        }
    }

    /// The error with the path it names rewritten by `rename` (a path through a run folder's
    /// descriptor shown as the folder's own).
    pub fn map_path(self, rename: impl Fn(PathBuf) -> PathBuf) -> Error {
        match self {
            Error::Bridge(b) => Error::Bridge(b.map_path(rename)),
            Error::MissingAssets { path } => Error::MissingAssets { path: rename(path) },
            Error::BadFile {
                path,
                field,
                message,
            } => Error::BadFile {
                path: rename(path),
                field,
                message,
            },
            Error::WidthMismatch {
                path,
                what,
                env,
                expected,
                actual,
                hint,
            } => Error::WidthMismatch {
                path: rename(path),
                what,
                env,
                expected,
                actual,
                hint,
            },
            Error::Io { path, message } => Error::Io {
                path: rename(path),
                message,
            },
            Error::Video {
                path,
                action,
                message,
            } => Error::Video {
                path: rename(path),
                action,
                message,
            },
            Error::Busy { path, holder } => Error::Busy {
                path: rename(path),
                holder,
            },
            other => other,
        }
    }

    pub(crate) fn io(path: impl Into<PathBuf>, e: impl std::fmt::Display) -> Error {
        Error::Io {
            path: path.into(),
            message: e.to_string(),
        }
    }
}
