//! A failed command: the message for the user and the exit code it maps to.

use std::process::ExitCode;

/// Why a command failed.
#[derive(Debug)]
pub enum Failure {
    /// Bad input: arguments, files, configuration (exit 2).
    Input(String),
    /// Understood, but the result is negative (exit 1).
    Negative(String),
    /// The stack is not there or did not answer (exit 3).
    Unavailable(String),
    /// This user may not join the stack: another user's stack, or `access.user` (exit 4).
    Denied(String),
}

impl Failure {
    /// The process exit code.
    pub fn exit_code(&self) -> ExitCode {
        match self {
            Failure::Input(_) => ExitCode::from(2),
            Failure::Negative(_) => ExitCode::from(1),
            Failure::Unavailable(_) => ExitCode::from(3),
            Failure::Denied(_) => ExitCode::from(4),
        }
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Input(m)
            | Failure::Negative(m)
            | Failure::Unavailable(m)
            | Failure::Denied(m) => f.write_str(m),
        }
    }
}

impl From<bilbo_process::StackArgsError> for Failure {
    fn from(e: bilbo_process::StackArgsError) -> Self {
        match e {
            bilbo_process::StackArgsError::Access(_) => Failure::Denied(e.to_string()),
            _ => Failure::Input(e.to_string()),
        }
    }
}

impl From<bilbo_process::SignalError> for Failure {
    fn from(e: bilbo_process::SignalError) -> Self {
        Failure::Input(e.to_string())
    }
}

impl From<bilbo_config::ConfigError> for Failure {
    fn from(e: bilbo_config::ConfigError) -> Self {
        Failure::Input(e.to_string())
    }
}

impl From<bilbo_trajectory::TrajectoryError> for Failure {
    fn from(e: bilbo_trajectory::TrajectoryError) -> Self {
        Failure::Input(e.to_string())
    }
}
