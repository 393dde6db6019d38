//! Error types. Every user-facing error names the offending key or file.

use thiserror::Error;

/// Errors in user input (config, presets, particle files). The CLI maps these
/// to exit code 2.
#[derive(Debug, Error)]
pub enum InputError {
    /// A config key has an invalid value.
    #[error("config key `{key}`: {msg}")]
    Key { key: String, msg: String },
    /// The TOML could not be parsed or has unknown / mistyped keys.
    #[error("config {source_name}: {msg}")]
    Parse { source_name: String, msg: String },
    /// Unknown preset.
    #[error("unknown preset `{name}`{hint}; `bedload presets` lists them")]
    UnknownPreset { name: String, hint: String },
    /// A particle CSV file is malformed.
    #[error("particle file {path}: {msg}")]
    ParticleFile { path: String, msg: String },
    /// Anything else about the input (e.g. a run directory).
    #[error("{0}")]
    Other(String),
}

impl InputError {
    /// Shorthand for a [`InputError::Key`].
    pub fn key(key: impl Into<String>, msg: impl Into<String>) -> Self {
        InputError::Key {
            key: key.into(),
            msg: msg.into(),
        }
    }
}

/// A simulation that blew up or could not write its outputs.
#[derive(Debug, Error)]
pub enum RunError {
    #[error(transparent)]
    Input(#[from] InputError),
    /// NaN or excessive overlap: the run stops with a diagnosis.
    #[error("simulation blew up at step {step} (t = {time:.6} s, phase {phase}): {what}")]
    BlowUp {
        step: u64,
        time: f64,
        phase: String,
        what: String,
    },
    #[error("I/O error on {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// Interrupted by a signal; a checkpoint was written.
    #[error("interrupted")]
    Interrupted,
}

impl RunError {
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        RunError::Io {
            path: path.as_ref().display().to_string(),
            source,
        }
    }
}
