//! Dormand–Prince 5(4) with its tableau and 4th-order dense output.

use super::*;

/// The Dormand–Prince 5(4) tableau (Hairer, Nørsett & Wanner, *Solving ODEs I*).
pub mod dopri5_tableau {
    pub const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
    pub const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ];
    /// The fifth-order weights (the last row of A: the method is FSAL).
    pub const B: [f64; 7] = [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ];
    /// The fourth-order embedded weights.
    pub const B_HAT: [f64; 7] = [
        5179.0 / 57600.0,
        0.0,
        7571.0 / 16695.0,
        393.0 / 640.0,
        -92097.0 / 339200.0,
        187.0 / 2100.0,
        1.0 / 40.0,
    ];
    /// Dense output (Hairer's `dopri5` continuous extension).
    pub const D: [f64; 7] = [
        -12715105075.0 / 11282082432.0,
        0.0,
        87487479700.0 / 32700410799.0,
        -10690763975.0 / 1880347072.0,
        701980252875.0 / 199316789632.0,
        -1453857185.0 / 822651844.0,
        69997945.0 / 29380423.0,
    ];
}

/// Adaptive Dormand–Prince 5(4) from `t0` to `t_end`. `observe` receives
/// every accepted step as a [`DenseStep`], so callers sample the solution
/// wherever they like (a fixed output grid, event location).
pub fn dopri5<F, O, R, E>(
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
    use dopri5_tableau::{A, B, B_HAT, C, D};
    check_run(opts, t0, x0, t_end, "dopri5 needs finite t0 ≤ t_end")
        .map_err(IntegrateError::InvalidInput)?;
    let n = x0.len();
    let mut stats = Stats::default();
    let mut x = x0.to_vec();
    let mut xnew = vec![0.0; n];
    let mut tmp = vec![0.0; n];
    let mut err = vec![0.0; n];
    let mut k: [Vec<f64>; 7] = std::array::from_fn(|_| vec![0.0; n]);
    let mut dense = DenseStep::new(DenseKind::Dopri5, t0, n);
    call(&mut f, t0, &x, &mut k[0], &mut stats)?;
    if t_end == t0 {
        return Ok(stats);
    }
    let mut h = match opts.first_step {
        Some(h) if h > 0.0 => h,
        _ => initial_step(
            &mut f,
            t0,
            &x,
            &k[0],
            t_end - t0,
            opts,
            &mut stats,
            &mut tmp,
            &mut xnew,
        )?,
    }
    .min(opts.max_step)
    .min(t_end - t0);
    // Hairer's DOPRI5 defaults: β = 0.04, step ratio in [0.2, 10].
    let mut ctl = StepControl::new(0.2 - 0.04 * 0.75, 0.04, 0.2, 10.0);
    let mut t = t0;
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
        for s in 1..7 {
            for j in 0..n {
                let mut acc = 0.0;
                for (r, kr) in k.iter().take(s).enumerate() {
                    acc += A[s][r] * kr[j];
                }
                tmp[j] = x[j] + h * acc;
            }
            let (_, rest) = k.split_at_mut(s);
            if let Err(e) = call(&mut f, t + C[s] * h, &tmp, &mut rest[0], &mut stats) {
                stage_error = Some(e);
                h = ctl.failed(h);
                stats.rejected += 1;
                continue 'steps;
            }
        }
        // The last stage's argument is the fifth-order solution (FSAL).
        xnew.copy_from_slice(&tmp);
        for j in 0..n {
            let mut acc = 0.0;
            for r in 0..7 {
                acc += (B[r] - B_HAT[r]) * k[r][j];
            }
            err[j] = h * acc;
        }
        let e = error_norm(&err, &x, &xnew, opts);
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
        // Dense output from the accepted step.
        for j in 0..n {
            let ydiff = xnew[j] - x[j];
            let bspl = h * k[0][j] - ydiff;
            dense.r[0][j] = x[j];
            dense.r[1][j] = ydiff;
            dense.r[2][j] = bspl;
            dense.r[3][j] = ydiff - h * k[6][j] - bspl;
            let mut acc = 0.0;
            for r in 0..7 {
                acc += D[r] * k[r][j];
            }
            dense.r[4][j] = h * acc;
        }
        dense.t0 = t;
        dense.h = h;
        t = if last { t_end } else { t + h };
        x.copy_from_slice(&xnew);
        let (first, rest) = k.split_at_mut(1);
        first[0].copy_from_slice(&rest[5]);
        if observe(&dense, &x).into() == Flow::Stop || last {
            return Ok(stats);
        }
        h = hnew.min(opts.max_step);
    }
}
