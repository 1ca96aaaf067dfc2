//! What a run is given and what it returns: options, the observer's flow,
//! counters, errors, and the state storage the methods are generic over.

use std::fmt;

use crate::control::positive;

/// Tolerances and limits of an adaptive run.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    pub rtol: f64,
    pub atol: f64,
    /// Absolute tolerances per component, overriding `atol` when given (its
    /// length must be the state's).
    pub atol_each: Option<Vec<f64>>,
    /// Initial step; estimated from the problem when `None`.
    pub first_step: Option<f64>,
    pub max_step: f64,
    pub max_steps: usize,
    /// Compute the method's own dense output (DOP853 spends three extra
    /// stages per step on it). When off, a step is interpolated by the cubic
    /// Hermite polynomial of its end points and derivatives.
    pub dense_output: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            rtol: 1e-10,
            atol: 1e-10,
            atol_each: None,
            first_step: None,
            max_step: f64::INFINITY,
            max_steps: 1_000_000,
            dense_output: true,
        }
    }
}

/// What an observer tells the integrator after a step: `()` means go on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    Continue,
    /// End the run after this step (an event was found, say).
    Stop,
}

impl From<()> for Flow {
    fn from(_: ()) -> Flow {
        Flow::Continue
    }
}

/// Counters of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    pub accepted: usize,
    pub rejected: usize,
    pub rhs_evaluations: usize,
    /// Exact Jacobians evaluated (implicit methods given one).
    pub jacobian_evaluations: usize,
}

/// Why a run stopped early.
#[derive(Clone, Debug, PartialEq)]
pub enum IntegrateError<E> {
    /// The right-hand side failed (a singular mass matrix, a non-finite value).
    Rhs { t: f64, state: Vec<f64>, error: E },
    /// The step size fell below what the time's precision can resolve.
    StepSizeUnderflow { t: f64, h: f64 },
    /// `max_steps` steps were not enough.
    TooManySteps { t: f64, steps: usize },
    /// Invalid input: a non-finite or inconsistent argument.
    InvalidInput(&'static str),
    /// The implicit solver gave up (its own message): the Newton iteration
    /// kept failing, or its step size collapsed.
    SolverFailed(String),
}

impl<E: fmt::Display> fmt::Display for IntegrateError<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IntegrateError::Rhs { t, state, error } => {
                write!(f, "{error} at t = {t} (state {state:?})")
            }
            IntegrateError::StepSizeUnderflow { t, h } => {
                write!(f, "step size underflow at t = {t} (h = {h:e})")
            }
            IntegrateError::TooManySteps { t, steps } => {
                write!(f, "too many steps ({steps}) before t = {t}")
            }
            IntegrateError::InvalidInput(what) => write!(f, "invalid input: {what}"),
            IntegrateError::SolverFailed(why) => write!(f, "the implicit solver failed: {why}"),
        }
    }
}

impl<E: fmt::Display + fmt::Debug> std::error::Error for IntegrateError<E> {}

/// Storage for a state: `Vec<f64>` when the size is known at run time,
/// `[f64; N]` when it is known at compile time (the loops then unroll).
pub trait State:
    Clone
    + AsRef<[f64]>
    + AsMut<[f64]>
    + std::ops::Index<usize, Output = f64>
    + std::ops::IndexMut<usize>
{
    fn zeros(n: usize) -> Self;
}

impl State for Vec<f64> {
    fn zeros(n: usize) -> Self {
        vec![0.0; n]
    }
}

impl<const N: usize> State for [f64; N] {
    fn zeros(_: usize) -> Self {
        [0.0; N]
    }
}

impl Options {
    /// The absolute tolerance of component `j`.
    #[inline]
    pub(crate) fn atol(&self, j: usize) -> f64 {
        match &self.atol_each {
            Some(v) => v[j],
            None => self.atol,
        }
    }

    /// Checks the tolerances against a state of `n` components.
    pub(crate) fn check(&self, n: usize) -> Result<(), &'static str> {
        if !positive(self.rtol) || self.atol.is_nan() || self.atol < 0.0 || !positive(self.max_step)
        {
            return Err("the integrator needs rtol > 0, atol ≥ 0 and max_step > 0");
        }
        if let Some(v) = &self.atol_each
            && (v.len() != n || v.iter().any(|a| a.is_nan() || *a < 0.0))
        {
            return Err("atol_each needs one tolerance ≥ 0 per state component");
        }
        Ok(())
    }
}
