//! A stiff musculotendon model (elbow_muscles: 15 ms activation against a
//! ~1 s limb, elastic tendons) through diffsol's BDF, with the exact
//! generated Jacobian against forward differences of the rhs, at two
//! tolerances. Prints each run's counters once, then times the runs.

use criterion::{Criterion, criterion_group, criterion_main};
use sinew::integrate::{Options, Stats, implicit};
use sinew::{Jacobians, System};
use sinew_examples::elbow_muscles::ElbowMuscles;

const T_END: f64 = 2.0;

fn inputs() -> Vec<f64> {
    // The flexor fully excited: the forearm lifts.
    let mut u = ElbowMuscles::INPUT_DEFAULTS.to_vec();
    let k = ElbowMuscles::INPUTS
        .iter()
        .position(|n| *n == "e_flexor")
        .unwrap();
    u[k] = 1.0;
    u
}

fn run(exact: bool, tol: f64, c: &[f64], u: &[f64]) -> (Stats, f64) {
    let opts = Options {
        rtol: tol,
        atol: tol,
        ..Options::default()
    };
    let rhs = |t: f64, x: &[f64], xd: &mut [f64]| <ElbowMuscles as System>::rhs(t, x, u, c, xd);
    let jac =
        |t: f64, x: &[f64], j: &mut [f64]| <ElbowMuscles as Jacobians>::jacobian(t, x, u, c, j);
    let x0 = ElbowMuscles::INITIAL_STATE;
    let mut last = 0.0;
    let observe = |_t: f64, x: &[f64]| last = x[0];
    let stats = if exact {
        implicit::bdf_with_jacobian(rhs, jac, 0.0, &x0, T_END, &opts, observe)
    } else {
        implicit::bdf(rhs, 0.0, &x0, T_END, &opts, observe)
    }
    .unwrap();
    (stats, last)
}

fn bdf(cr: &mut Criterion) {
    let c = ElbowMuscles::prepare(&ElbowMuscles::DEFAULTS);
    let u = inputs();
    for tol in [1e-6, 1e-9] {
        for exact in [true, false] {
            let (s, angle) = run(exact, tol, &c, &u);
            let which = if exact { "exact" } else { "differences" };
            println!(
                "elbow_muscles bdf rtol {tol:e} jacobian {which}: {} steps ({} rejected), {} rhs, {} exact Jacobians, angle(2 s) = {angle:.9}",
                s.accepted, s.rejected, s.rhs_evaluations, s.jacobian_evaluations
            );
            cr.bench_function(
                &format!("elbow_muscles/bdf rtol {tol:e} jacobian {which}"),
                |b| b.iter(|| run(exact, tol, &c, &u)),
            );
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bdf
}
criterion_main!(benches);
