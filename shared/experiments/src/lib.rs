//! The article's experiments reproduced (`uavmp experiment paper|random`): its section 6.2
//! on its own scenario and its section 6.3 random study, written as CSV, JSON and figures;
//! the hard legs it does not draw (`uavmp experiment hard`); and how good the hierarchy's
//! assignments are under flown times (`uavmp experiment fidelity`).

pub mod fidelity;
pub mod hard;
pub mod paper;
pub mod random;

pub use fidelity::{FidelityOptions, FidelityReport, run_fidelity};
pub use hard::{HardOptions, HardReport, run_hard};
pub use paper::{PaperReport, run_paper};
pub use random::{RandomOptions, RandomReport, read_samples, run_random, write_tables};

use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error("{0}")]
    Input(String),
    #[error("planning failed: {0}")]
    Plan(String),
    #[error("{0}")]
    Plot(String),
}

impl ExperimentError {
    fn io(path: &Path, e: std::io::Error) -> Self {
        ExperimentError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        }
    }
}

/// Writes a file whole: to a temporary name first, then renamed, so that an interruption
/// never leaves a half-written table.
fn write_text(path: &Path, text: &str) -> Result<(), ExperimentError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).map_err(|e| ExperimentError::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| ExperimentError::io(path, e))
}
