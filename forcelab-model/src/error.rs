//! Errors the core reports to its callers. Each names the file, element and problem so that
//! the app can print it as is.

use std::path::PathBuf;

/// Something wrong with a robot description (URDF) or a model request.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The file could not be read.
    // The OS error is the source: `{:#}` (anyhow) prints it after this, once.
    #[error("{path}: cannot read the file")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The XML is not well formed.
    #[error("{source_name}: not well-formed XML: {message}")]
    Xml {
        /// File name or `<string>`.
        source_name: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// urdf-rs refused the document.
    #[error("{source_name}: not a valid URDF document: {message}")]
    Urdf {
        /// File name or `<string>`.
        source_name: String,
        /// urdf-rs's message.
        message: String,
    },
    /// A semantic problem at a known place.
    #[error("{source_name}:{line}: {what}")]
    Invalid {
        /// File name or `<string>`.
        source_name: String,
        /// 1-based line of the offending element (0 when unknown).
        line: u32,
        /// What is wrong, naming the link or joint.
        what: String,
    },
    /// A xacro file that could not be expanded (no `xacro` program, or xacro's own error).
    #[error("{path}: {message}")]
    Xacro {
        /// The xacro file.
        path: PathBuf,
        /// What went wrong and what to do.
        message: String,
    },
    /// A request on a built model that does not fit it (unknown link, joint to lock, ...).
    #[error("{0}")]
    Request(String),
}

/// A numerical failure inside a dynamics call.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynamicsError {
    /// A combination the plant does not integrate.
    #[error("not supported: {what}")]
    Unsupported {
        /// What was asked.
        what: &'static str,
    },
    /// The mass matrix was not positive definite (NaN state, or a model with massless chains).
    #[error(
        "the joint-space mass matrix is not positive definite (pivot {index} = {value:e}); the state may hold NaN or the model lacks inertia"
    )]
    MassMatrixNotPositiveDefinite {
        /// Pivot row.
        index: usize,
        /// Pivot value.
        value: f64,
    },
    /// The accelerations came out NaN or infinite (a non-finite state or torque went in).
    #[error("joint {joint} acceleration is {value} (non-finite state or torque)")]
    NonFiniteAcceleration {
        /// First offending joint (0-based).
        joint: usize,
        /// Its value.
        value: f64,
    },
}
