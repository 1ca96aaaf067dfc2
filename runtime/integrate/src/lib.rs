//! Integrators for ẋ = f(t, x): fixed-step RK4, and adaptive Dormand–Prince
//! 5(4) and DOP853 with Hairer's PI step-size control and dense output.
//!
//! Work arrays are allocated once per run, never per step. The right-hand
//! side is any `FnMut(t, x, ẋ) -> Result<(), E>`, so generated models, the
//! CLI's tape and hand-written systems all plug in, each with its own error
//! type. For stiff muscle dynamics, `implicit::bdf` (feature `diffsol`)
//! is a function of the same shape on diffsol's BDF method. Re-exported by
//! the runtime as `sinew::integrate`.

mod control;
mod dense;
mod dop853;
pub mod dop853_tableau;
mod dopri5;
#[cfg(feature = "diffsol")]
pub mod implicit;
mod options;
mod rk4;
mod trajectory;

use control::*;
use dense::DenseKind;
pub use dense::DenseStep;
pub use dop853::{dop853, dop853_fixed};
pub use dopri5::{dopri5, dopri5_tableau};
pub use options::{Flow, IntegrateError, Options, State, Stats};
pub use rk4::rk4;
pub use trajectory::{
    Drift, Grid, Samples, Trajectory, energy_drift, write_csv_header, write_csv_row,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dopri5_tableau_is_consistent() {
        use dopri5_tableau::*;
        for s in 0..7 {
            let row: f64 = A[s].iter().sum();
            assert!((row - C[s]).abs() < 1e-15, "row {s}");
        }
        assert!((B.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!((B_HAT.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        // Order conditions up to 5 for B, up to 4 for B_HAT (the bushy trees).
        for q in 1..=5 {
            let s: f64 = (0..7).map(|i| B[i] * C[i].powi(q - 1)).sum();
            assert!((s - 1.0 / q as f64).abs() < 1e-14, "B, Σ b c^{}", q - 1);
        }
        for q in 1..=4 {
            let s: f64 = (0..7).map(|i| B_HAT[i] * C[i].powi(q - 1)).sum();
            assert!((s - 1.0 / q as f64).abs() < 1e-14, "B_HAT, Σ b c^{}", q - 1);
        }
        // Σ b_i a_ij c_j = 1/6 (a non-bushy third-order condition).
        let s: f64 = (0..7)
            .map(|i| B[i] * (0..6).map(|j| A[i][j] * C[j]).sum::<f64>())
            .sum();
        assert!((s - 1.0 / 6.0).abs() < 1e-14);
    }

    /// The rhs error of the tests.
    #[derive(Debug, PartialEq)]
    struct Singular;

    fn oscillator(_t: f64, x: &[f64], d: &mut [f64]) -> Result<(), Singular> {
        d[0] = x[1];
        d[1] = -x[0];
        Ok(())
    }

    #[test]
    fn rk4_converges_with_order_four() {
        let err = |h: f64| {
            let mut last = vec![0.0; 2];
            rk4(oscillator, 0.0, &[1.0, 0.0], 2.0, h, |_, x| {
                last = x.to_vec()
            })
            .unwrap();
            (last[0] - 2.0f64.cos()).abs()
        };
        let order = (err(0.02) / err(0.01)).log2();
        assert!((order - 4.0).abs() < 0.1, "order {order}");
    }

    /// |x(t_end) − cos(t_end)| with fixed steps h: tolerances so loose
    /// that every step is accepted, so the error shows the method's order.
    fn fixed_step_error(dop853_method: bool, h: f64, t_end: f64) -> f64 {
        let o = Options {
            rtol: 1e3,
            atol: 1e3,
            first_step: Some(h),
            max_step: h,
            ..Options::default()
        };
        let mut last = vec![0.0; 2];
        let keep = |_: &DenseStep, x: &[f64]| last = x.to_vec();
        if dop853_method {
            dop853(oscillator, 0.0, &[1.0, 0.0], t_end, &o, keep).unwrap();
        } else {
            dopri5(oscillator, 0.0, &[1.0, 0.0], t_end, &o, keep).unwrap();
        }
        (last[0] - t_end.cos()).abs()
    }

    #[test]
    fn dopri5_converges_with_order_five() {
        let order =
            (fixed_step_error(false, 0.04, 2.0) / fixed_step_error(false, 0.02, 2.0)).log2();
        assert!((order - 5.0).abs() < 0.2, "order {order}");
    }

    #[test]
    fn dopri5_meets_its_tolerance_and_dense_output_interpolates() {
        let o = Options {
            rtol: 1e-10,
            atol: 1e-12,
            ..Options::default()
        };
        let mut worst: f64 = 0.0;
        let mut buf = [0.0; 2];
        let stats = dopri5(oscillator, 0.0, &[1.0, 0.0], 10.0, &o, |d, _| {
            for k in 0..=4 {
                let t = d.t0 + d.h * k as f64 / 4.0;
                d.eval(t, &mut buf);
                worst = worst.max((buf[0] - t.cos()).abs());
            }
        })
        .unwrap();
        assert!(worst < 1e-8, "dense output error {worst}");
        assert!(
            stats.accepted > 10
                && stats.rhs_evaluations == 6 * (stats.accepted + stats.rejected) + 2
        );
    }

    #[test]
    fn a_failing_rhs_stops_with_its_time_and_state() {
        let r = dopri5(
            |t, _x: &[f64], d: &mut [f64]| {
                d[0] = 1.0;
                if t > 0.5 { Err(Singular) } else { Ok(()) }
            },
            0.0,
            &[0.0],
            1.0,
            &Options::default(),
            |_, _| {},
        );
        match r {
            Err(IntegrateError::Rhs { t, error, .. }) => {
                assert!(t > 0.5);
                assert_eq!(error, Singular);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn dop853_tableau_is_consistent() {
        use dop853_tableau::*;
        for s in 0..16 {
            let row: f64 = A[s].iter().sum();
            assert!((row - C[s]).abs() < 1e-13, "row {s}: {row} vs {}", C[s]);
        }
        for q in 1..=8 {
            let sum: f64 = (0..12).map(|i| B[i] * C[i].powi(q - 1)).sum();
            assert!((sum - 1.0 / q as f64).abs() < 1e-13, "Σ b c^{}", q - 1);
        }
    }

    #[test]
    fn dop853_converges_with_order_eight() {
        let order = (fixed_step_error(true, 0.4, 4.0) / fixed_step_error(true, 0.2, 4.0)).log2();
        assert!((order - 8.0).abs() < 0.5, "order {order}");
    }

    #[test]
    fn fixed_and_dynamic_sizes_take_the_same_steps() {
        let o = Options {
            rtol: 1e-9,
            atol: 1e-9,
            ..Options::default()
        };
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let sa = dop853(oscillator, 0.0, &[1.0, 0.0], 5.0, &o, |d, x| {
            a.push((d.t1(), x.to_vec()))
        })
        .unwrap();
        let sb = dop853_fixed(oscillator, 0.0, &[1.0, 0.0], 5.0, &o, |d, x| {
            b.push((d.t1(), x.to_vec()))
        })
        .unwrap();
        assert_eq!(sa, sb);
        assert_eq!(a, b);
    }

    #[test]
    fn dop853_dense_output_is_accurate() {
        let o = Options {
            rtol: 1e-12,
            atol: 1e-12,
            ..Options::default()
        };
        let mut worst: f64 = 0.0;
        let mut buf = [0.0; 2];
        dop853(oscillator, 0.0, &[1.0, 0.0], 10.0, &o, |d, _| {
            for k in 0..=8 {
                let t = d.t0 + d.h * k as f64 / 8.0;
                d.eval(t, &mut buf);
                worst = worst
                    .max((buf[0] - t.cos()).abs())
                    .max((buf[1] + t.sin()).abs());
            }
        })
        .unwrap();
        assert!(worst < 1e-10, "dense output error {worst}");
    }

    #[test]
    fn an_event_is_located_to_1e_12_and_can_stop_the_run() {
        // x = cos t crosses zero first at π/2.
        let o = Options {
            rtol: 1e-12,
            atol: 1e-12,
            ..Options::default()
        };
        let mut found = None;
        let mut buf = [0.0; 2];
        let mut last_t = 0.0;
        dop853(oscillator, 0.0, &[1.0, 0.0], 10.0, &o, |d, _| {
            last_t = d.t1();
            match d.locate_sign_change(&mut buf, 1e-13, |_, x| x[0]) {
                Some(t) => {
                    found = Some(t);
                    Flow::Stop
                }
                None => Flow::Continue,
            }
        })
        .unwrap();
        let t = found.expect("an event");
        assert!((t - std::f64::consts::FRAC_PI_2).abs() < 1e-12, "{t}");
        assert!(last_t < 3.0, "the run stopped at the event's step");
    }

    #[test]
    fn per_component_tolerances_are_used_and_checked() {
        let loose = Options {
            rtol: 1e-13,
            atol: 1e-6,
            ..Options::default()
        };
        let mixed = Options {
            atol_each: Some(vec![1e-12, 1e-6]),
            ..loose.clone()
        };
        let steps = |o: &Options| {
            dop853(oscillator, 0.0, &[1.0, 0.0], 10.0, o, |_, _| {})
                .unwrap()
                .accepted
        };
        assert!(steps(&mixed) > steps(&loose));
        let wrong = Options {
            atol_each: Some(vec![1e-9]),
            ..loose
        };
        assert!(matches!(
            dopri5(oscillator, 0.0, &[1.0, 0.0], 1.0, &wrong, |_, _| {}),
            Err(IntegrateError::InvalidInput(_))
        ));
    }

    #[test]
    fn too_many_steps_is_an_error() {
        let o = Options {
            max_steps: 3,
            rtol: 1e-12,
            atol: 1e-12,
            ..Options::default()
        };
        let r = dopri5(oscillator, 0.0, &[1.0, 0.0], 100.0, &o, |_, _| {});
        assert!(
            matches!(r, Err(IntegrateError::TooManySteps { .. })),
            "{r:?}"
        );
    }
}
