//! The machinery the adaptive methods share: rhs calls that count and
//! carry their errors, Hairer's PI step-size control, the error norm, the
//! checks before a run and the starting step.

use super::*;

/// x > 0, and false for NaN.
pub(crate) fn positive(x: f64) -> bool {
    x > 0.0
}

pub(crate) fn call<F, E>(
    f: &mut F,
    t: f64,
    x: &[f64],
    out: &mut [f64],
    stats: &mut Stats,
) -> Result<(), IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
{
    stats.rhs_evaluations += 1;
    f(t, x, out).map_err(|error| IntegrateError::Rhs {
        t,
        state: x.to_vec(),
        error,
    })
}

/// Hairer's PI step-size controller, shared by the adaptive methods:
/// h_new = h · clamp(safe · err^(−expo1) · err_old^β, 1/facc1, 1/facc2).
/// ln(1e-4), Hairer's floor of the remembered error.
pub(crate) const LN_1E_4: f64 = -9.210340371976182;

pub(crate) struct StepControl {
    pub(crate) safe: f64,
    pub(crate) facc1: f64,
    pub(crate) facc2: f64,
    pub(crate) beta: f64,
    pub(crate) expo1: f64,
    /// facold^β, Hairer's memory of the last accepted error.
    pub(crate) facold_beta: f64,
    pub(crate) last_rejected: bool,
}

impl StepControl {
    /// `fac1`, `fac2` bound the step ratio (h_new/h ∈ [fac1, fac2]).
    pub(crate) fn new(expo1: f64, beta: f64, fac1: f64, fac2: f64) -> StepControl {
        StepControl {
            safe: 0.9,
            facc1: 1.0 / fac1,
            facc2: 1.0 / fac2,
            beta,
            expo1,
            facold_beta: (beta * LN_1E_4).exp(),
            last_rejected: false,
        }
    }

    /// A step whose error could not be computed: shrink hard.
    pub(crate) fn failed(&mut self, h: f64) -> f64 {
        self.last_rejected = true;
        0.1 * h
    }

    /// `Ok(next h)` when a step of size `h` with scaled error `e` is
    /// accepted, `Err(retry h)` when it is rejected.
    ///
    /// The powers go through one logarithm and exponentials rather than
    /// `powf`, whose correctly rounded result a step-size heuristic does not
    /// need: two `powf` per step were a sixth of DOP853's own time.
    pub(crate) fn decide(&mut self, e: f64, h: f64) -> Result<f64, f64> {
        let ln_e = e.ln();
        let fac11 = (self.expo1 * ln_e).exp();
        if e <= 1.0 {
            let fac = (fac11 / self.facold_beta / self.safe).clamp(self.facc2, self.facc1);
            self.facold_beta = (self.beta * ln_e.max(LN_1E_4)).exp();
            let mut hnew = h / fac;
            if self.last_rejected {
                hnew = hnew.min(h);
            }
            self.last_rejected = false;
            Ok(hnew)
        } else {
            self.last_rejected = true;
            Err(h / self.facc1.min(fac11 / self.safe))
        }
    }
}

/// Weighted RMS norm with the scale atol_j + rtol·max(|a_j|, |b_j|).
pub(crate) fn error_norm(err: &[f64], a: &[f64], b: &[f64], o: &Options) -> f64 {
    let n = err.len().max(1) as f64;
    let s: f64 = err
        .iter()
        .zip(a.iter().zip(b))
        .enumerate()
        .map(|(j, (e, (x, y)))| {
            let sk = o.atol(j) + o.rtol * x.abs().max(y.abs());
            (e / sk) * (e / sk)
        })
        .sum();
    (s / n).sqrt()
}

/// The checks every adaptive method makes before its first step; `span`
/// is its message for a bad time span.
pub(crate) fn check_run(
    opts: &Options,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    span: &'static str,
) -> Result<(), &'static str> {
    opts.check(x0.len())?;
    if !t0.is_finite() || !t_end.is_finite() || t_end < t0 {
        return Err(span);
    }
    if x0.iter().any(|v| !v.is_finite()) {
        return Err("the initial state is not finite");
    }
    Ok(())
}

/// Hairer's starting step: from the sizes of x, f and an estimate of ẍ.
#[allow(clippy::too_many_arguments)]
pub(crate) fn initial_step<F, E>(
    f: &mut F,
    t0: f64,
    x0: &[f64],
    f0: &[f64],
    span: f64,
    o: &Options,
    stats: &mut Stats,
    x1: &mut [f64],
    f1: &mut [f64],
) -> Result<f64, IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
{
    let n = x0.len().max(1) as f64;
    let norm = |v: &[f64]| -> f64 {
        (v.iter()
            .zip(x0)
            .enumerate()
            .map(|(j, (a, x))| (a / (o.atol(j) + o.rtol * x.abs())).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    };
    let (d0, d1) = (norm(x0), norm(f0));
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    }
    .min(span);
    for j in 0..x0.len() {
        x1[j] = x0[j] + h0 * f0[j];
    }
    let xcopy = x1.to_vec();
    call(f, t0 + h0, &xcopy, f1, stats)?;
    let diff: Vec<f64> = f1.iter().zip(f0).map(|(a, b)| a - b).collect();
    let d2 = norm(&diff) / h0;
    let h1 = if d1.max(d2) <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(0.2)
    };
    Ok((100.0 * h0).min(h1).min(span))
}
