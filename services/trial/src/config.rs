//! The configuration shared by the processes and the in-process runner.

use mfnav_estimation::EstimatorParams;
use mfnav_planner::PlannerParams;
use mfnav_sim::SimParams;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Why a configuration file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The TOML is malformed, has an unknown key or a bad value.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message (with line and key).
        message: String,
    },
}

/// Reads a TOML file into `T` (whose unknown keys are errors naming them).
pub fn load_toml<T: DeserializeOwned>(path: impl AsRef<Path>) -> Result<T, ConfigError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: path.display().to_string(),
        source,
    })?;
    toml::from_str(&text).map_err(|e| ConfigError::Parse {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

/// Everything a trial needs besides the world files and the seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct StackConfig {
    /// The simulated robot and sensors.
    pub sim: SimParams,
    /// The estimator.
    pub estimator: EstimatorParams,
    /// The planner.
    pub planner: PlannerParams,
    /// Sim-time limit of a trial, seconds (0: a limit from the course length).
    pub time_limit_s: f64,
}
