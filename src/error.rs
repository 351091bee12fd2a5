//! The library's typed errors. Every variant names what went wrong and where (a file, a
//! vertex, an edge pair, a flag), so the binary can print one line and exit non-zero.

use std::path::PathBuf;

/// A fault in a polygon, located on its vertices or edges (indices as in the input file,
/// counted from 0).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PartFault {
    #[error("{count} vertices, more than the {limit} a part may have")]
    TooManyVertices { count: usize, limit: usize },
    #[error("vertex {index} has a non-finite coordinate ({x}, {y})")]
    NonFinite { index: usize, x: f64, y: f64 },
    #[error("only {count} distinct vertices; a polygon needs at least 3")]
    TooFewVertices { count: usize },
    #[error("zero area (the vertices are collinear or the polygon folds onto itself)")]
    ZeroArea,
    #[error("edges {a} and {b} cross at ({x:.6}, {y:.6})")]
    EdgesCross { a: usize, b: usize, x: f64, y: f64 },
    #[error("edges {a} and {b} touch at ({x:.6}, {y:.6})")]
    EdgesTouch { a: usize, b: usize, x: f64, y: f64 },
    #[error("edges {a} and {b} overlap along a segment from ({x:.6}, {y:.6})")]
    EdgesOverlap { a: usize, b: usize, x: f64, y: f64 },
    #[error("vertex {index} ({x:e}, {y:e}) has a coordinate beyond +-{limit:e}, the largest formcage represents")]
    CoordinateTooLarge {
        index: usize,
        x: f64,
        y: f64,
        limit: f64,
    },
    #[error("the part's size {size:e} (the larger side of its bounding box) is below {limit:e}, the smallest formcage represents")]
    TooSmall { size: f64, limit: f64 },
    #[error("vertex {index} ({x:e}, {y:e}) lies more than {limit:e} times the part's size {size:e} from the origin; keep the origin nearer the part (the default centroid origin)")]
    TooFarFromOrigin {
        index: usize,
        x: f64,
        y: f64,
        size: f64,
        limit: f64,
    },
}

/// Everything the library can refuse or fail at.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The OS error is part of the message, not a separate source, so a chain of
    /// contexts prints it once.
    #[error("{}: {error}", path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{path}: {message}")]
    Format { path: PathBuf, message: String },
    #[error("{}: invalid polygon: {fault}", display_path(.path))]
    InvalidPart {
        path: Option<PathBuf>,
        fault: PartFault,
    },
    #[error("invalid gripper: {0}")]
    InvalidGripper(String),
    #[error("invalid grid: {0}")]
    InvalidGrid(String),
    #[error("grid {nx} x {ntheta} needs {needed_mib} MiB, {available_mib} MiB available (three quarters of the free memory, within the process's limits)")]
    GridTooLarge {
        nx: usize,
        ntheta: usize,
        needed_mib: u64,
        available_mib: u64,
    },
    #[error("GPU: {0}")]
    Gpu(String),
    #[error("{0}")]
    Invalid(String),
    /// A stop asked for through the `cancel` module (Ctrl-C in Python): the computation
    /// returned early and its results were discarded.
    #[error("interrupted")]
    Interrupted,
}

fn display_path(p: &Option<PathBuf>) -> String {
    match p {
        Some(p) => p.display().to_string(),
        None => "<polygon>".to_string(),
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
