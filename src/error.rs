//! One error type for the whole crate: every variant names the file, and the link, joint, line or name at fault,
//! because bad input is an everyday event and the user has to find it.

use std::path::PathBuf;

/// Result with the crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: malformed URDF: {message}")]
    Urdf { path: PathBuf, message: String },
    #[error("{path}: malformed JSON: {message}")]
    Json { path: PathBuf, message: String },
    #[error("{path}: the kinematic tree has no root link (every link is some joint's child)")]
    NoRoot { path: PathBuf },
    #[error("{path}: the kinematic tree has several roots: {roots:?}")]
    SeveralRoots { path: PathBuf, roots: Vec<String> },
    #[error("{path}: joint `{joint}` closes a cycle through link `{link}`")]
    Cycle {
        path: PathBuf,
        joint: String,
        link: String,
    },
    #[error("{path}: joint `{joint}` names unknown link `{link}`")]
    UnknownLink {
        path: PathBuf,
        joint: String,
        link: String,
    },
    #[error("{path}: link `{link}` is defined twice")]
    DuplicateLink { path: PathBuf, link: String },
    #[error("{path}: joint `{joint}` is defined twice")]
    DuplicateJoint { path: PathBuf, joint: String },
    #[error("{path}: link `{link}` is the child of two joints, `{first}` and `{second}`")]
    TwoParents {
        path: PathBuf,
        link: String,
        first: String,
        second: String,
    },
    #[error("{path}: joint `{joint}` has lower limit {lower} above upper limit {upper}")]
    InvertedLimits {
        path: PathBuf,
        joint: String,
        lower: f64,
        upper: f64,
    },
    #[error("{path}: {item} holds a non-finite number")]
    NonFinite { path: PathBuf, item: String },
    #[error("{path}: joint `{joint}` has a zero-length axis")]
    ZeroAxis { path: PathBuf, joint: String },
    #[error("{path}: joint `{joint}` has unsupported type `{kind}`")]
    UnsupportedJoint {
        path: PathBuf,
        joint: String,
        kind: String,
    },
    #[error("{path}: link `{link}`: {problem}")]
    Link {
        path: PathBuf,
        link: String,
        problem: String,
    },
    #[error("{path}:{line}: {problem}")]
    Semantics {
        path: PathBuf,
        line: usize,
        problem: String,
    },
    #[error("{path}: mesh: {problem}")]
    Mesh { path: PathBuf, problem: String },
    #[error("{object}: part `{link}` has no part name in semantics.txt")]
    UnnamedPart { object: PathBuf, link: String },
    #[error("{table}: part name `{name}` (from {object}) is not in the name table")]
    MissingName {
        table: PathBuf,
        name: String,
        object: PathBuf,
    },
    #[error("{path}: {problem}")]
    Invalid { path: PathBuf, problem: String },
}

impl Error {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// Reads a whole file, naming it on failure.
pub(crate) fn read_to_string(path: &std::path::Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::io(path, e))
}
