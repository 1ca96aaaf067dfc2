//! Hairer's DOP853: Dormand–Prince 8(5,3) with a 7th-order dense output.

use super::*;

/// Adaptive Dormand–Prince 8(5,3) (Hairer's DOP853): 12 stages per step, an
/// error estimate combining the 5th- and 3rd-order embedded solutions, PI
/// step control, and a 7th-order dense output (3 more stages per accepted
/// step). The method of choice at tight tolerances.
pub fn dop853<F, O, R, E>(
    f: F,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    opts: &Options,
    observe: O,
) -> Result<Stats, IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    O: FnMut(&DenseStep, &[f64]) -> R,
    R: Into<Flow>,
{
    dop853_with::<Vec<f64>, F, O, R, E>(f, t0, x0, t_end, opts, observe)
}

/// [`dop853`] for a state size known at compile time: the stage loops run
/// over `[f64; N]` and unroll, which matters for small models where the
/// integrator's arithmetic is comparable to the rhs.
pub fn dop853_fixed<const N: usize, F, O, R, E>(
    f: F,
    t0: f64,
    x0: &[f64; N],
    t_end: f64,
    opts: &Options,
    observe: O,
) -> Result<Stats, IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    O: FnMut(&DenseStep, &[f64]) -> R,
    R: Into<Flow>,
{
    dop853_with::<[f64; N], F, O, R, E>(f, t0, x0, t_end, opts, observe)
}

pub(crate) fn dop853_with<V: State, F, O, R, E>(
    mut f: F,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    opts: &Options,
    mut observe: O,
) -> Result<Stats, IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    O: FnMut(&DenseStep, &[f64]) -> R,
    R: Into<Flow>,
{
    use dop853_tableau::{A, B, C, D, E3, E5};
    check_run(opts, t0, x0, t_end, "dop853 needs finite t0 ≤ t_end")
        .map_err(IntegrateError::InvalidInput)?;
    let n = x0.len();
    let mut stats = Stats::default();
    let mut x = V::zeros(n);
    x.as_mut().copy_from_slice(x0);
    let mut xnew = V::zeros(n);
    let mut tmp = V::zeros(n);
    // 12 stages, the derivative at the new point (13th), 3 dense-output stages.
    let mut k: Vec<V> = (0..16).map(|_| V::zeros(n)).collect();
    let mut dense = DenseStep::new(DenseKind::Dop853, t0, n);
    call(&mut f, t0, x.as_ref(), k[0].as_mut(), &mut stats)?;
    if t_end == t0 {
        return Ok(stats);
    }
    let mut h = match opts.first_step {
        Some(h) if h > 0.0 => h,
        _ => initial_step(
            &mut f,
            t0,
            x.as_ref(),
            k[0].clone().as_ref(),
            t_end - t0,
            opts,
            &mut stats,
            tmp.as_mut(),
            xnew.as_mut(),
        )?,
    }
    .min(opts.max_step)
    .min(t_end - t0);
    // Hairer's DOP853 step ratio bounds [0.333, 6], with β = 0.04 for PI control.
    let mut ctl = StepControl::new(1.0 / 8.0 - 0.04 * 0.2, 0.04, 0.333, 6.0);
    let mut t = t0;
    // The tableau's nonzero entries, once: most of A, B and D are zeros.
    let nonzero = |row: &[f64]| -> Vec<(usize, f64)> {
        row.iter()
            .enumerate()
            .filter(|(_, a)| **a != 0.0)
            .map(|(r, a)| (r, *a))
            .collect()
    };
    let a_rows: Vec<Vec<(usize, f64)>> = A.iter().map(|r| nonzero(r)).collect();
    let d_rows: Vec<Vec<(usize, f64)>> = D.iter().map(|r| nonzero(r)).collect();
    let atol: Vec<f64> = (0..n).map(|j| opts.atol(j)).collect();
    // x + h Σ a_sr k_r, as Hairer writes it: one rounding of h per component.
    let stage = |s: usize, k: &[V], x: &V, h: f64, tmp: &mut V| {
        combine(tmp.as_mut(), x.as_ref(), h, &a_rows[s], k);
    };
    // A trial stage whose rhs failed (a non-finite value past a stiff
    // step, say) rejects the step; it is the run's error only when the
    // step size cannot shrink further.
    let mut stage_error: Option<IntegrateError<E>> = None;
    'steps: loop {
        if stats.accepted + stats.rejected >= opts.max_steps {
            return Err(IntegrateError::TooManySteps {
                t,
                steps: opts.max_steps,
            });
        }
        if 0.1 * h.abs() <= t.abs() * f64::EPSILON {
            return Err(stage_error
                .take()
                .unwrap_or(IntegrateError::StepSizeUnderflow { t, h }));
        }
        let last = t + 1.01 * h >= t_end;
        if last {
            h = t_end - t;
        }
        // Stages 1..11 with the tableau's rows as constants, so that each
        // sum is unrolled over its nonzero coefficients only.
        macro_rules! stages {
            ($($s:literal)*) => {$(
                {
                    let ks: &[V; 16] = k.as_slice().try_into().expect("16 stages");
                    stage_const::<V, $s>(tmp.as_mut(), x.as_ref(), h, ks);
                }
                if let Err(e) = call(&mut f, t + C[$s] * h, tmp.as_ref(), k[$s].as_mut(), &mut stats) {
                    stage_error = Some(e);
                    h = ctl.failed(h);
                    stats.rejected += 1;
                    continue 'steps;
                }
            )*};
        }
        stages!(1 2 3 4 5 6 7 8 9 10 11);
        {
            let ks: &[V; 16] = k.as_slice().try_into().expect("16 stages");
            combine_const::<V, 12>(xnew.as_mut(), x.as_ref(), h, &B, ks);
        }
        if let Err(e) = call(&mut f, t + h, xnew.as_ref(), k[12].as_mut(), &mut stats) {
            stage_error = Some(e);
            h = ctl.failed(h);
            stats.rejected += 1;
            continue 'steps;
        }
        // err = |h| · ‖e5‖² / sqrt(n (‖e5‖² + 0.01 ‖e3‖²)), in the scaled norm.
        let (mut e5, mut e3) = (0.0, 0.0);
        let ks: &[V; 16] = k.as_slice().try_into().expect("16 stages");
        for j in 0..n {
            let sk = atol[j] + opts.rtol * x[j].abs().max(xnew[j].abs());
            let (a5, a3) = (dot_const(&E5, ks, j), dot_const(&E3, ks, j));
            let inv = 1.0 / sk;
            let (s5, s3) = (a5 * inv, a3 * inv);
            e5 += s5 * s5;
            e3 += s3 * s3;
        }
        let denom = e5 + 0.01 * e3;
        let e = if denom > 0.0 {
            h.abs() * e5 / (denom * n.max(1) as f64).sqrt()
        } else {
            0.0
        };
        if !e.is_finite() {
            h = ctl.failed(h);
            stats.rejected += 1;
            continue;
        }
        let hnew = match ctl.decide(e, h) {
            Ok(hnew) => hnew,
            Err(retry) => {
                stats.rejected += 1;
                h = retry;
                continue;
            }
        };
        stats.accepted += 1;
        stage_error = None;
        // The three extra stages and the 7th-order interpolant, or the
        // cubic Hermite one (F₄.. zero) when dense output is off.
        if opts.dense_output {
            for s in 13..16 {
                stage(s, &k, &x, h, &mut tmp);
                call(
                    &mut f,
                    t + C[s] * h,
                    tmp.as_ref(),
                    k[s].as_mut(),
                    &mut stats,
                )?;
            }
        }
        for j in 0..n {
            let dy = xnew[j] - x[j];
            dense.r[0][j] = x[j];
            dense.r[1][j] = dy;
            dense.r[2][j] = h * k[0][j] - dy;
            dense.r[3][j] = 2.0 * dy - h * (k[12][j] + k[0][j]);
            // Without dense output the higher rows stay zero from the start.
            if opts.dense_output {
                for (m, drow) in d_rows.iter().enumerate() {
                    dense.r[4 + m][j] = h * drow.iter().map(|&(r, c)| c * k[r][j]).sum::<f64>();
                }
            }
        }
        dense.t0 = t;
        dense.h = h;
        t = if last { t_end } else { t + h };
        x.as_mut().copy_from_slice(xnew.as_ref());
        let (first, rest) = k.split_at_mut(1);
        first[0].as_mut().copy_from_slice(rest[11].as_ref());
        if observe(&dense, x.as_ref()).into() == Flow::Stop || last {
            return Ok(stats);
        }
        h = hnew.min(opts.max_step);
    }
}

/// Σ_r c_r k_r[j] over a constant row `c` of 13 (unrolled, zeros dropped).
#[inline(always)]
pub(crate) fn dot_const<V: State>(c: &[f64; 13], k: &[V; 16], j: usize) -> f64 {
    let mut acc = 0.0;
    for r in 0..13 {
        if c[r] != 0.0 {
            acc += c[r] * k[r][j];
        }
    }
    acc
}

/// out = x + h Σ_r A[S][r] k_r for DOP853 stage `S`.
#[inline(always)]
pub(crate) fn stage_const<V: State, const S: usize>(
    out: &mut [f64],
    x: &[f64],
    h: f64,
    k: &[V; 16],
) {
    combine_const::<V, S>(out, x, h, &dop853_tableau::A[S], k);
}

/// out = x + h Σ_{r<R} c_r k_r with `c` a constant row: the loop over r
/// has a constant trip count and constant coefficients, so the compiler
/// unrolls it and drops the zeros.
#[inline(always)]
pub(crate) fn combine_const<V: State, const R: usize>(
    out: &mut [f64],
    x: &[f64],
    h: f64,
    c: &[f64],
    k: &[V; 16],
) {
    out.fill(0.0);
    for r in 0..R {
        let cr = c[r];
        if cr != 0.0 {
            for (o, kr) in out.iter_mut().zip(k[r].as_ref()) {
                *o += cr * kr;
            }
        }
    }
    for (o, xj) in out.iter_mut().zip(x) {
        *o = xj + h * *o;
    }
}

/// out = x + h Σ c_r k_r over the nonzero coefficients, as Hairer writes
/// it; the sum runs over whole vectors so that it vectorizes.
#[inline(always)]
pub(crate) fn combine<V: State>(
    out: &mut [f64],
    x: &[f64],
    h: f64,
    coefs: &[(usize, f64)],
    k: &[V],
) {
    out.fill(0.0);
    for &(r, c) in coefs {
        for (o, kr) in out.iter_mut().zip(k[r].as_ref()) {
            *o += c * kr;
        }
    }
    for (o, xj) in out.iter_mut().zip(x) {
        *o = xj + h * *o;
    }
}
