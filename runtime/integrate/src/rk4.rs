//! Fixed-step classic Runge–Kutta.

use super::*;

/// Classic fourth-order Runge–Kutta with fixed step `h` from `t0` to `t_end`
/// (the last step shortened to land on `t_end`). `observe(t, x)` sees the
/// initial state and every step.
pub fn rk4<F, O, R, E>(
    mut f: F,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    h: f64,
    mut observe: O,
) -> Result<Stats, IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    O: FnMut(f64, &[f64]) -> R,
    R: Into<Flow>,
{
    if !positive(h) || !t0.is_finite() || !t_end.is_finite() || t_end < t0 {
        return Err(IntegrateError::InvalidInput(
            "rk4 needs h > 0 and t0 ≤ t_end",
        ));
    }
    let n = x0.len();
    let mut x = x0.to_vec();
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
    );
    let mut stats = Stats::default();
    let mut t = t0;
    observe(t, &x);
    // A hair under, so that a span of exactly k steps is not k + 1.
    let steps = ((t_end - t0) / h * (1.0 - 1e-12)).ceil() as usize;
    for i in 0..steps {
        let hh = if i + 1 == steps { t_end - t } else { h };
        call(&mut f, t, &x, &mut k1, &mut stats)?;
        for j in 0..n {
            tmp[j] = x[j] + 0.5 * hh * k1[j];
        }
        call(&mut f, t + 0.5 * hh, &tmp, &mut k2, &mut stats)?;
        for j in 0..n {
            tmp[j] = x[j] + 0.5 * hh * k2[j];
        }
        call(&mut f, t + 0.5 * hh, &tmp, &mut k3, &mut stats)?;
        for j in 0..n {
            tmp[j] = x[j] + hh * k3[j];
        }
        call(&mut f, t + hh, &tmp, &mut k4, &mut stats)?;
        for j in 0..n {
            x[j] += hh / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
        t = if i + 1 == steps {
            t_end
        } else {
            t0 + (i + 1) as f64 * h
        };
        stats.accepted += 1;
        if observe(t, &x).into() == Flow::Stop {
            return Ok(stats);
        }
    }
    Ok(stats)
}
