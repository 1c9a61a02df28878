//! The crate's one error type. Every fallible public function returns [`Result`];
//! the Python layer maps each variant to an exception class (`rust_env/src/python/`).

/// Everything that can go wrong in the simulation core, with the field or input it concerns.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration file or value is wrong: `field` is its dotted path (e.g. `motors.fl_joint2.k_t`).
    #[error("config error in {source_name}: field `{field}`: {message}")]
    Config {
        /// Which file or mapping the value came from.
        source_name: String,
        /// Dotted path of the offending field.
        field: String,
        /// What was wrong and what was expected.
        message: String,
    },
    /// A value passed to an API call is wrong (NaN, wrong length, out of range).
    #[error("invalid input `{name}`: {message}")]
    InvalidInput {
        /// The argument's name.
        name: String,
        /// What was wrong and what was expected.
        message: String,
    },
    /// The scripted gait cannot go on: a lift it refuses (the stability margin would be too
    /// small), a foothold or body position it cannot find, a stall, or a blow-up during one of
    /// its moves. An outcome of a climb, not a wrong input.
    #[error("gait failure in `{what}`: {message}")]
    Gait {
        /// Which part of the gait (climb, gait, move, roll).
        what: String,
        /// Why it stopped.
        message: String,
    },
    /// Inverse kinematics found no solution inside the joint limits.
    #[error("inverse kinematics for leg {leg}: {message}")]
    Unreachable {
        /// The leg's name (fl, fr, rl, rr).
        leg: String,
        /// Why the target cannot be reached.
        message: String,
    },
    /// The URDF file could not be read or does not describe the robot the config expects.
    #[error("URDF {path}: {message}")]
    Urdf {
        /// The URDF file.
        path: String,
        /// What was wrong.
        message: String,
    },
    /// A run was stopped from outside (an environment's reset or close while a scripted gait
    /// was running inside it); never seen by users of the environments.
    #[error("interrupted: {0}")]
    Interrupted(String),
    /// A bug: a panic caught inside an environment, with its message.
    #[error("internal error: {0}")]
    Internal(String),
    /// A file could not be read.
    #[error("cannot read {path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's message.
        message: String,
    },
}

impl Error {
    /// Shorthand for [`Error::InvalidInput`].
    pub fn invalid(name: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidInput {
            name: name.into(),
            message: message.into(),
        }
    }

    /// Shorthand for [`Error::Gait`].
    pub fn gait(what: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Gait {
            what: what.into(),
            message: message.into(),
        }
    }

    /// Shorthand for [`Error::Config`].
    pub fn config(
        source_name: impl Into<String>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Error::Config {
            source_name: source_name.into(),
            field: field.into(),
            message: message.into(),
        }
    }
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;
