//! The crate's one error type.
//!
//! Bad input is an [`Error`](enum@Error) that names the parameter, the value and the allowed range. Not
//! converging is never an error: it is a status inside a report.

use thiserror::Error;

/// Everything that can go wrong before any work starts (bad input) or while reading or writing
/// files.
#[derive(Debug, Error)]
pub enum Error {
    /// A numeric parameter outside its allowed range (NaN included).
    #[error("parameter `{param}` = {value} is out of range: allowed {range}")]
    OutOfRange {
        /// The parameter's name, as in the config and the CLI.
        param: String,
        /// The offending value, formatted.
        value: String,
        /// The allowed range, in words.
        range: String,
    },
    /// A distribution that is not a point of the simplex.
    #[error("`{param}` is not a distribution on {dim} states: {why}")]
    NotOnSimplex {
        /// Which distribution.
        param: String,
        /// The expected number of states.
        dim: usize,
        /// What is wrong (a negative entry, NaN, the sum).
        why: String,
    },
    /// A name that is not one of the known choices (a model, a solver, a policy).
    #[error("unknown {what} `{name}`: expected one of {allowed}")]
    Unknown {
        /// What kind of name.
        what: String,
        /// The name given.
        name: String,
        /// The names allowed.
        allowed: String,
    },
    /// A config file that does not parse, or has a field of the wrong type.
    #[error("malformed config {path}: {message}")]
    Config {
        /// The file.
        path: String,
        /// The parser's message.
        message: String,
    },
    /// A model file (models/*.toml) that is malformed or declares an invalid model, with the key.
    #[error("model file {path}: `{key}`: {message}")]
    Model {
        /// The file.
        path: String,
        /// The key (e.g. `dynamics.rate.S.I`), or the section.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A training run that diverged (a NaN or exploding quantity), with where.
    #[error("training diverged at episode {episode}: {quantity} = {value}")]
    Diverged {
        /// The episode.
        episode: usize,
        /// The quantity (critic loss, actor output, parameters).
        quantity: String,
        /// Its value.
        value: String,
    },
    /// A numerical solver that stopped short of its tolerance (clarabel's status), with what it
    /// was solving: not bad input.
    #[error("{what}: clarabel stopped at {status}, not Solved, at tolerance {tol:e}")]
    NotSolved {
        /// What was being solved (and where).
        what: String,
        /// clarabel's status.
        status: String,
        /// The tolerance asked for.
        tol: f64,
    },
    /// A computation stopped on request ([`crate::progress::set_cancelled`]: Ctrl-C in Python).
    #[error("interrupted")]
    Interrupted,
    /// An input/output failure, with the file it concerns.
    #[error("cannot {action} {path}: {source}")]
    Io {
        /// "read" or "write".
        action: String,
        /// The file.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An [`Error::OutOfRange`] for `param` = `value`, allowed `range`.
    pub fn range(param: &str, value: impl std::fmt::Display, range: impl Into<String>) -> Self {
        let mut value = value.to_string();
        // a huge or tiny number printed in full is unreadable: 1e300, not 300 digits
        if value.len() > 24 {
            if let Ok(x) = value.parse::<f64>() {
                value = format!("{x:e}");
            }
        }
        Error::OutOfRange {
            param: param.to_string(),
            value,
            range: range.into(),
        }
    }

    /// An [`Error::Unknown`].
    pub fn unknown(what: &str, name: &str, allowed: &str) -> Self {
        Error::Unknown {
            what: what.into(),
            name: name.into(),
            allowed: allowed.into(),
        }
    }

    /// An [`Error::Io`].
    pub fn io(action: &str, path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        Error::Io {
            action: action.into(),
            path: path.as_ref().display().to_string(),
            source,
        }
    }
}

/// Checks `lo < x < hi` (open interval); NaN fails.
pub fn check_open(param: &str, x: f64, lo: f64, hi: f64) -> Result<f64> {
    if x > lo && x < hi {
        Ok(x)
    } else {
        Err(Error::range(param, x, format!("({lo}, {hi})")))
    }
}

/// γ = `discount`^Δt per step, checked in (0, 1): a Δt so small that γ rounds to 1, or so large
/// that it underflows to 0, is refused, naming `dt_param` (`discount` is checked in (0, 1) before).
pub fn discount_per_step(dt_param: &str, dt: f64, discount: f64) -> Result<f64> {
    let g = discount.powf(dt);
    if g > 0.0 && g < 1.0 {
        Ok(g)
    } else {
        Err(Error::range(
            dt_param,
            dt,
            format!("a Δt with γ = {discount}^Δt in (0, 1) (here γ = {g} in f64)"),
        ))
    }
}

/// Checks `x > 0` and finite; NaN fails.
pub fn check_positive(param: &str, x: f64) -> Result<f64> {
    if x > 0.0 && x.is_finite() {
        Ok(x)
    } else {
        Err(Error::range(param, x, "(0, ∞), finite"))
    }
}

/// Checks `x ≥ 0` and finite; NaN fails.
pub fn check_nonneg(param: &str, x: f64) -> Result<f64> {
    if x >= 0.0 && x.is_finite() {
        Ok(x)
    } else {
        Err(Error::range(param, x, "[0, ∞), finite"))
    }
}

/// Checks that `mu` is a point of the simplex on `dim` states: finite, non-negative entries that
/// sum to 1 within `1e-9`.
pub fn check_distribution(param: &str, mu: &[f64], dim: usize) -> Result<()> {
    let err = |why: String| Error::NotOnSimplex {
        param: param.into(),
        dim,
        why,
    };
    if mu.len() != dim {
        return Err(err(format!("it has {} entries", mu.len())));
    }
    if let Some((i, v)) = mu.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(err(format!("entry {i} is {v}")));
    }
    if let Some((i, v)) = mu.iter().enumerate().find(|(_, v)| **v < 0.0) {
        return Err(err(format!("entry {i} is negative ({v})")));
    }
    let s: f64 = mu.iter().sum();
    if (s - 1.0).abs() > 1e-9 {
        return Err(err(format!(
            "its entries sum to {s}, not 1 (tolerance 1e-9)"
        )));
    }
    Ok(())
}
