//! The seam for stiff problems: a variable-order BDF method from the
//! `diffsol` crate, behind the `diffsol` feature, with the same closure,
//! [`Options`], [`Stats`] and [`IntegrateError`] as the explicit methods.
//!
//! Stiff muscle dynamics (activation, tendon compliance) are where an
//! explicit method's step size collapses; this solver takes the same
//! generated rhs. Its Jacobian is either a forward difference of the rhs
//! (n + 1 evaluations per Jacobian, [`bdf`]) or the model's exact one
//! ([`bdf_with_jacobian`], one call per Jacobian: sinew generates it).

use std::cell::{Cell, RefCell};

use diffsol::{
    NalgebraLU, NalgebraMat, OdeBuilder, OdeSolverMethod, OdeSolverStopReason, VectorCommon,
};

use crate::{Flow, IntegrateError, Options, Stats};

/// Integrates ẋ = f(t, x) from `t0` to `t_end` with diffsol's BDF method
/// (dense LU on nalgebra matrices). `observe(t, x)` sees the start and
/// every accepted step, the last one at exactly `t_end`, and may stop the
/// run. `opts.max_step` must be left infinite and `first_step` is only a
/// hint of direction (the solver chooses its own first step);
/// `dense_output` does not apply.
///
/// diffsol's closures cannot fail, so the first error of `f` is kept, `f`
/// is not called again (the solver sees NaN and gives up), and the error
/// is returned as [`IntegrateError::Rhs`] with its time and state.
pub fn bdf<F, O, R, E>(
    f: F,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    opts: &Options,
    observe: O,
) -> Result<Stats, IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    O: FnMut(f64, &[f64]) -> R,
    R: Into<Flow>,
{
    type NoJacobian<E> = fn(f64, &[f64], &mut [f64]) -> Result<(), E>;
    run::<F, NoJacobian<E>, O, R, E>(f, None, t0, x0, t_end, opts, observe)
}

/// [`bdf`] with the exact Jacobian: `jac(t, x, j)` writes ∂f/∂x into `j`,
/// n × n row-major (a generated model's `jacobian`). It is evaluated once
/// per Jacobian the solver asks for, instead of n + 1 rhs calls; an error
/// of `jac` stops the run like one of `f`.
pub fn bdf_with_jacobian<F, J, O, R, E>(
    f: F,
    jac: J,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    opts: &Options,
    observe: O,
) -> Result<Stats, IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    J: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    O: FnMut(f64, &[f64]) -> R,
    R: Into<Flow>,
{
    run(f, Some(jac), t0, x0, t_end, opts, observe)
}

#[allow(clippy::too_many_arguments)]
fn run<F, J, O, R, E>(
    f: F,
    jac: Option<J>,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    opts: &Options,
    mut observe: O,
) -> Result<Stats, IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    J: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    O: FnMut(f64, &[f64]) -> R,
    R: Into<Flow>,
{
    let n = x0.len();
    crate::check_run(opts, t0, x0, t_end, "bdf needs finite t0 ≤ t_end")
        .map_err(IntegrateError::InvalidInput)?;
    if opts.max_step.is_finite() {
        return Err(IntegrateError::InvalidInput(
            "bdf does not limit the step size: leave max_step infinite",
        ));
    }
    let user = RefCell::new(f);
    let failure: RefCell<Option<(f64, Vec<f64>, E)>> = RefCell::new(None);
    let evaluations = Cell::new(0usize);
    let eval = |t: f64, x: &[f64], y: &mut [f64]| {
        if failure.borrow().is_some() {
            y.fill(f64::NAN);
            return;
        }
        evaluations.set(evaluations.get() + 1);
        if let Err(e) = (user.borrow_mut())(t, x, y) {
            *failure.borrow_mut() = Some((t, x.to_vec(), e));
            y.fill(f64::NAN);
        }
    };
    let eval = &eval;
    let exact = jac.map(RefCell::new);
    let jacobians = Cell::new(0usize);
    let jacobians = &jacobians;
    let failure = &failure;
    // J·v by a forward difference, or by the exact J. diffsol assembles the
    // dense Jacobian column by column (J·e_j), so f(t, x) (or J) is cached
    // across the columns.
    let base = RefCell::new((f64::NAN, vec![f64::NAN; n], vec![0.0; n]));
    let exact_at = RefCell::new((f64::NAN, vec![f64::NAN; n], vec![0.0; n * n]));
    let shifted = RefCell::new(vec![0.0; n]);
    let jacobian_times = move |x: &[f64], _p: &[f64], t: f64, v: &[f64], y: &mut [f64]| {
        if let Some(jac) = &exact {
            let mut at = exact_at.borrow_mut();
            if at.0 != t || at.1.as_slice() != x {
                at.0 = t;
                at.1.copy_from_slice(x);
                if failure.borrow().is_some() {
                    at.2.fill(f64::NAN);
                } else {
                    jacobians.set(jacobians.get() + 1);
                    if let Err(e) = (jac.borrow_mut())(t, x, &mut at.2) {
                        *failure.borrow_mut() = Some((t, x.to_vec(), e));
                        at.2.fill(f64::NAN);
                    }
                }
            }
            for (yi, row) in y.iter_mut().zip(at.2.chunks(n)) {
                *yi = row.iter().zip(v).map(|(a, b)| a * b).sum();
            }
            return;
        }
        let v_norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        if v_norm == 0.0 {
            y.fill(0.0);
            return;
        }
        let x_norm = x.iter().map(|a| a * a).sum::<f64>().sqrt();
        let h = f64::EPSILON.sqrt() * (1.0 + x_norm) / v_norm;
        let mut b = base.borrow_mut();
        if b.0 != t || b.1.as_slice() != x {
            b.0 = t;
            b.1.copy_from_slice(x);
            eval(t, x, &mut b.2);
        }
        let mut xs = shifted.borrow_mut();
        for ((s, xi), vi) in xs.iter_mut().zip(x).zip(v) {
            *s = xi + h * vi;
        }
        eval(t, &xs, y);
        for (yi, fi) in y.iter_mut().zip(&b.2) {
            *yi = (*yi - fi) / h;
        }
    };
    let rhs_failure = || {
        failure
            .borrow_mut()
            .take()
            .map(|(t, state, error)| IntegrateError::Rhs { t, state, error })
    };
    let solver_error = |e: diffsol::DiffsolError| {
        rhs_failure().unwrap_or_else(|| IntegrateError::SolverFailed(e.to_string()))
    };
    let atol: Vec<f64> = (0..n).map(|j| opts.atol(j)).collect();
    let mut problem = OdeBuilder::<NalgebraMat<f64>>::new()
        .t0(t0)
        .h0(1.0)
        .rtol(opts.rtol)
        .atol(atol)
        .rhs_implicit(move |x, _p, t, y| eval(t, x, y), jacobian_times)
        .init(|_p, _t, y| y.copy_from_slice(x0), n)
        .build()
        .map_err(solver_error)?;
    problem.ode_options.max_number_timesteps = opts.max_steps;
    // Building the solver already evaluates f (its first-step estimate).
    let mut solver = problem.bdf::<NalgebraLU<f64>>().map_err(solver_error)?;
    if let Some(e) = rhs_failure() {
        return Err(e);
    }
    let mut stats = Stats::default();
    if observe(t0, x0).into() == Flow::Stop || t_end == t0 {
        stats.rhs_evaluations = evaluations.get();
        return Ok(stats);
    }
    solver.set_stop_time(t_end).map_err(solver_error)?;
    loop {
        let step = solver.step();
        // The rhs error first: on NaNs diffsol may even report success.
        if let Some(e) = rhs_failure() {
            return Err(e);
        }
        let reason = step.map_err(|e| {
            let s = e.to_string();
            if s.contains("Maximum number of time steps") {
                IntegrateError::TooManySteps {
                    t: solver.state().t,
                    steps: opts.max_steps,
                }
            } else {
                IntegrateError::SolverFailed(s)
            }
        })?;
        let state = solver.state();
        let flow = observe(state.t, state.y.inner().as_slice()).into();
        let done = matches!(reason, OdeSolverStopReason::TstopReached);
        if flow == Flow::Stop || done {
            break;
        }
    }
    let counts = solver.get_statistics();
    stats.accepted = counts.number_of_steps;
    stats.rejected = counts.number_of_error_test_failures;
    stats.rhs_evaluations = evaluations.get();
    stats.jacobian_evaluations = jacobians.get();
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(tol: f64) -> Options {
        Options {
            rtol: tol,
            atol: tol,
            ..Options::default()
        }
    }

    #[test]
    fn bdf_follows_an_oscillator() {
        let mut worst: f64 = 0.0;
        let stats = bdf(
            |_t, x: &[f64], xd: &mut [f64]| {
                xd[0] = x[1];
                xd[1] = -x[0];
                Ok::<(), ()>(())
            },
            0.0,
            &[1.0, 0.0],
            10.0,
            &opts(1e-10),
            |t, x| {
                worst = worst
                    .max((x[0] - t.cos()).abs())
                    .max((x[1] + t.sin()).abs())
            },
        )
        .unwrap();
        assert!(worst < 1e-7, "{worst}");
        assert!(stats.accepted > 0 && stats.rhs_evaluations > stats.accepted);
    }

    #[test]
    fn bdf_crosses_a_stiff_van_der_pol_cycle() {
        // μ = 1000 over [0, 3000]: an explicit method needs millions of steps.
        let mu = 1000.0;
        let mut last = [0.0; 2];
        let stats = bdf(
            |_t, x: &[f64], xd: &mut [f64]| {
                xd[0] = x[1];
                xd[1] = mu * (1.0 - x[0] * x[0]) * x[1] - x[0];
                Ok::<(), ()>(())
            },
            0.0,
            &[2.0, 0.0],
            3000.0,
            &opts(1e-6),
            |_, x| last = [x[0], x[1]],
        )
        .unwrap();
        // A reference run at 1e-11 gives x(3000) = −1.5106069.
        assert!((last[0] + 1.5106069).abs() < 1e-3, "{last:?}");
        assert!(stats.accepted < 5000, "{stats:?}");
    }

    #[test]
    fn the_exact_jacobian_replaces_the_differences() {
        // A stiff linear chain: ẋ = A x with eigenvalues −1 and −1e4.
        let f = |_t: f64, x: &[f64], xd: &mut [f64]| {
            xd[0] = -x[0] + x[1];
            xd[1] = -1e4 * x[1];
            Ok::<(), ()>(())
        };
        let jac = |_t: f64, _x: &[f64], j: &mut [f64]| {
            j.copy_from_slice(&[-1.0, 1.0, 0.0, -1e4]);
            Ok::<(), ()>(())
        };
        let mut last = [0.0; 2];
        let exact = bdf_with_jacobian(f, jac, 0.0, &[1.0, 1.0], 2.0, &opts(1e-8), |_, x| {
            last = [x[0], x[1]]
        })
        .unwrap();
        // x1 = e^(−1e4 t), x0 = e^(−t) + (e^(−t) − e^(−1e4 t))/(1e4 − 1).
        let want = (-2.0f64).exp() * (1.0 + 1.0 / 9999.0);
        assert!((last[0] - want).abs() < 1e-6, "{last:?}");
        let differenced = bdf(f, 0.0, &[1.0, 1.0], 2.0, &opts(1e-8), |_, _| {}).unwrap();
        assert!(exact.jacobian_evaluations > 0);
        assert_eq!(differenced.jacobian_evaluations, 0);
        assert!(
            exact.rhs_evaluations < differenced.rhs_evaluations,
            "{exact:?} vs {differenced:?}"
        );
    }

    #[test]
    fn an_rhs_error_stops_bdf_with_its_time_and_state() {
        let e = bdf(
            |t, x: &[f64], xd: &mut [f64]| {
                if t > 1.5 {
                    return Err("singular");
                }
                xd[0] = -x[0];
                Ok(())
            },
            0.0,
            &[1.0],
            5.0,
            &opts(1e-8),
            |_, _| {},
        )
        .unwrap_err();
        match e {
            IntegrateError::Rhs { t, state, error } => {
                assert!(t > 1.5 && t < 5.0 && error == "singular");
                assert!((state[0] - (-t).exp()).abs() < 1e-3);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn bdf_refuses_a_step_limit() {
        let o = Options {
            max_step: 0.1,
            ..opts(1e-8)
        };
        let e = bdf(
            |_t, _x: &[f64], xd: &mut [f64]| {
                xd[0] = 0.0;
                Ok::<(), ()>(())
            },
            0.0,
            &[1.0],
            1.0,
            &o,
            |_, _| {},
        );
        assert!(matches!(e, Err(IntegrateError::InvalidInput(_))));
    }
}
