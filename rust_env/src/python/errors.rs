//! The package's exception tree, built at module import with Python's `type()` so that the
//! `ValueError` classes can have two bases (`pyo3::create_exception!` takes only one):
//!
//! ```text
//! CricketGymError(Exception)
//! ├── ConfigError(CricketGymError, ValueError)
//! ├── InvalidInputError(CricketGymError, ValueError)
//! ├── UnreachableError(CricketGymError)
//! ├── GaitError(CricketGymError)
//! ├── UrdfError(CricketGymError, ValueError)
//! └── PhysicsError(CricketGymError)
//! ```

use std::any::Any;

use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

/// One class of the exception tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// `CricketGymError`: the root; also raised for internal errors (caught Rust panics).
    Base = 0,
    /// `ConfigError`: a configuration file or value is wrong.
    Config = 1,
    /// `InvalidInputError`: an argument of an API call is wrong.
    InvalidInput = 2,
    /// `UnreachableError`: inverse kinematics has no solution inside the joint limits.
    Unreachable = 3,
    /// `UrdfError`: the URDF is unreadable or does not match the robot config.
    Urdf = 4,
    /// `PhysicsError`: the physics failed.
    Physics = 5,
    Gait = 6,
}

static TYPES: [PyOnceLock<Py<PyType>>; 7] = [const { PyOnceLock::new() }; 7];

impl ErrorKind {
    /// Every class, root first.
    pub const ALL: [ErrorKind; 7] = [
        ErrorKind::Base,
        ErrorKind::Config,
        ErrorKind::InvalidInput,
        ErrorKind::Unreachable,
        ErrorKind::Urdf,
        ErrorKind::Physics,
        ErrorKind::Gait,
    ];

    /// The Python class name.
    pub fn name(self) -> &'static str {
        match self {
            ErrorKind::Base => "CricketGymError",
            ErrorKind::Config => "ConfigError",
            ErrorKind::InvalidInput => "InvalidInputError",
            ErrorKind::Unreachable => "UnreachableError",
            ErrorKind::Urdf => "UrdfError",
            ErrorKind::Physics => "PhysicsError",
            ErrorKind::Gait => "GaitError",
        }
    }

    fn doc(self) -> &'static str {
        match self {
            ErrorKind::Base => {
                "Base class of every cricket-gym error; raised itself for internal errors \
                 (a caught Rust panic)."
            }
            ErrorKind::Config => {
                "A configuration file or value is wrong; the message names the field's dotted path."
            }
            ErrorKind::InvalidInput => {
                "An argument of an API call is wrong (wrong length, NaN, infinite, wrong shape); \
                 the message names the argument."
            }
            ErrorKind::Unreachable => {
                "Inverse kinematics found no solution inside the joint limits."
            }
            ErrorKind::Urdf => {
                "The URDF file is unreadable or does not describe the robot the config expects."
            }
            ErrorKind::Physics => "The physics simulation failed.",
            ErrorKind::Gait => {
                "The scripted gait cannot go on (a refused lift, no foothold or body position, \
                 a stall); scripted runs report it as a failure, not as this exception."
            }
        }
    }

    fn is_value_error(self) -> bool {
        matches!(
            self,
            ErrorKind::Config | ErrorKind::InvalidInput | ErrorKind::Urdf
        )
    }

    /// The class object (created on first use, once per process).
    pub fn type_object(self, py: Python<'_>) -> PyResult<&Bound<'_, PyType>> {
        TYPES[self as usize]
            .get_or_try_init(py, || {
                let mut bases: Vec<Bound<'_, PyType>> = Vec::with_capacity(2);
                if self == ErrorKind::Base {
                    bases.push(py.get_type::<PyException>());
                } else {
                    bases.push(ErrorKind::Base.type_object(py)?.clone());
                }
                if self.is_value_error() {
                    bases.push(py.get_type::<PyValueError>());
                }
                let ns = PyDict::new(py);
                ns.set_item("__module__", "cricket_gym._core")?;
                ns.set_item("__qualname__", self.name())?;
                ns.set_item("__doc__", self.doc())?;
                let ty = py.import("builtins")?.getattr("type")?.call1((
                    self.name(),
                    PyTuple::new(py, bases)?,
                    ns,
                ))?;
                Ok::<_, PyErr>(ty.cast_into::<PyType>()?.unbind())
            })
            .map(|t| t.bind(py))
    }

    /// A new exception of this class with `message`.
    pub fn err(self, py: Python<'_>, message: impl Into<String>) -> PyErr {
        match self.type_object(py) {
            Ok(ty) => PyErr::from_type(ty.clone(), message.into()),
            Err(e) => e,
        }
    }
}

/// Map a core error to its exception class, with the error's `Display` text as message.
/// A file that cannot be read (`Error::Io`) is a `ConfigError`: the files are configs.
pub fn to_py_err(py: Python<'_>, e: crate::Error) -> PyErr {
    use crate::Error;
    let kind = match &e {
        Error::Config { .. } | Error::Io { .. } => ErrorKind::Config,
        Error::InvalidInput { .. } => ErrorKind::InvalidInput,
        Error::Unreachable { .. } => ErrorKind::Unreachable,
        Error::Gait { .. } => ErrorKind::Gait,
        Error::Urdf { .. } => ErrorKind::Urdf,
        Error::Interrupted(_) | Error::Internal(_) => ErrorKind::Base,
    };
    kind.err(py, e.to_string())
}

/// The `CricketGymError("internal error: ...")` for a caught panic's payload.
pub fn panic_err(py: Python<'_>, payload: &(dyn Any + Send)) -> PyErr {
    let msg = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_string());
    ErrorKind::Base.err(py, format!("internal error: {msg}"))
}
