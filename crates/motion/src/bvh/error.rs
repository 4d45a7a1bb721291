//! What can go wrong reading or writing a BVH file. Every syntax error names the file and line.

use std::path::PathBuf;

/// An error reading or writing a BVH file.
#[derive(Debug, thiserror::Error)]
pub enum BvhError {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}:{line}: {kind}", path.display())]
    Syntax { path: PathBuf, line: usize, kind: SyntaxError },
    #[error(transparent)]
    Write(#[from] fileio::Error),
    /// A motion that cannot be written or built: the message says what does not fit.
    #[error("invalid motion: {0}")]
    Invalid(String),
}

impl BvhError {
    /// The syntax error and its 1-based line, if this is one.
    pub fn syntax(&self) -> Option<(usize, &SyntaxError)> {
        match self {
            BvhError::Syntax { line, kind, .. } => Some((*line, kind)),
            _ => None,
        }
    }
}

/// What is wrong at a line of a BVH file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SyntaxError {
    #[error("the file is empty (a BVH file starts with HIERARCHY)")]
    Empty,
    #[error("expected {expected}, found '{found}'")]
    Expected { expected: &'static str, found: String },
    #[error("expected {expected}, found the end of the file")]
    UnexpectedEof { expected: &'static str },
    #[error("unbalanced braces: {detail}")]
    Unbalanced { detail: String },
    /// `owner` is e.g. `joint 'Hips'` or `the End Site of 'Head'`.
    #[error("{what} of {owner} is given twice")]
    Repeated { what: &'static str, owner: String },
    #[error("{owner} has no OFFSET")]
    MissingOffset { owner: String },
    #[error(
        "unknown channel '{name}' (expected Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation)"
    )]
    UnknownChannel { name: String },
    #[error("channel {channel} is listed twice for joint '{joint}'")]
    DuplicateChannel { channel: &'static str, joint: String },
    #[error("duplicate joint name '{name}' (first defined on line {first_line})")]
    DuplicateJoint { name: String, first_line: usize },
    #[error("{field}: '{text}' is not a number")]
    NotANumber { field: String, text: String },
    #[error("{field}: '{text}' is not a finite number")]
    NotFinite { field: String, text: String },
    #[error("{field}: {message}")]
    BadValue { field: String, message: String },
    #[error("motion line of frame {frame} has {found} values, expected {expected} (the channels of the hierarchy)")]
    ValueCount { frame: usize, expected: usize, found: usize },
    #[error(
        "'Frames: {declared}' but only {found} motion lines are present \
         (a lenient read takes those {found} and warns)"
    )]
    MissingFrames { declared: usize, found: usize },
}
