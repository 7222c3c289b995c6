//! Typed errors that name the file, line, column and key.

use std::fmt;

/// Where and what: `origin:line:col: key: message`, missing parts left out.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    /// File name or label of the text (`configs/forest.toml`, `--set`).
    pub origin: String,
    /// 1-based line and column of the key in the text, when known.
    pub position: Option<(usize, usize)>,
    /// Dotted key path (`formation.s_lower`, `world.obstacles[2].radius`;
    /// array indices are 0-based), when known.
    pub key: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.origin)?;
        if let Some((line, col)) = self.position {
            write!(f, ":{line}:{col}")?;
        }
        if let Some(key) = &self.key {
            write!(f, ": {key}")?;
        }
        write!(f, ": {}", self.message)
    }
}

/// Everything that can be wrong with a scenario.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{origin}: cannot read: {source}")]
    Io {
        /// The path as given.
        origin: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The text is not valid TOML.
    #[error("{0}")]
    Syntax(Diagnostic),
    /// Valid TOML that does not fit the schema: unknown key, wrong type,
    /// missing required key.
    #[error("{0}")]
    Schema(Diagnostic),
    /// A value breaks a validation rule (or the world cannot be generated).
    #[error("{0}")]
    Invalid(Diagnostic),
}

impl ConfigError {
    /// The diagnostic, for every variant but `Io`.
    pub fn diagnostic(&self) -> Option<&Diagnostic> {
        match self {
            ConfigError::Io { .. } => None,
            ConfigError::Syntax(d) | ConfigError::Schema(d) | ConfigError::Invalid(d) => Some(d),
        }
    }

    /// The dotted key the error is about, when known.
    pub fn key(&self) -> Option<&str> {
        self.diagnostic().and_then(|d| d.key.as_deref())
    }

    /// 1-based line of the error in the text, when known.
    pub fn line(&self) -> Option<usize> {
        self.diagnostic().and_then(|d| d.position).map(|p| p.0)
    }
}
