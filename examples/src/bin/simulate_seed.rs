//! The seed for 10 s through its generated Rust and DOP853 (rtol = atol =
//! 1e-10 unless given), repeated; prints one JSON line with the steps, rhs
//! evaluations, energy drift and the median wall time. Used by
//! tests/peers/simulate_bench.py to compare with CasADi and SciPy.
//!
//!     cargo run --release -p sinew-examples --bin simulate_seed [-- TOL [REPEATS]]

use std::time::Instant;

use sinew::integrate::{Options, dop853_fixed};
use sinew_examples::sphere_muscle::SphereMuscle;

fn main() {
    let mut args = std::env::args().skip(1);
    let tol: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(1e-10);
    let repeats: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(50);
    let c = SphereMuscle::prepare(&SphereMuscle::DEFAULTS);
    let x0 = SphereMuscle::INITIAL_STATE;
    let e0 = SphereMuscle::energy(&x0, &c).expect("the initial energy is finite");
    // Drift is measured at the steps, so the 7th-order interpolant is not needed.
    let opts = Options {
        rtol: tol,
        atol: tol,
        dense_output: false,
        ..Options::default()
    };
    let rhs = |_t: f64, x: &[f64], xd: &mut [f64]| {
        let x: &[f64; 4] = x.try_into().map_err(|_| sinew::Error::WrongLength)?;
        xd.copy_from_slice(&SphereMuscle::rhs(0.0, x, &[], &c)?);
        Ok::<(), sinew::Error>(())
    };
    // The drift at every step, in a run of its own (not timed).
    let mut drift: f64 = 0.0;
    let stats = dop853_fixed(rhs, 0.0, &x0, 10.0, &opts, |_, x| {
        let x: [f64; 4] = [x[0], x[1], x[2], x[3]];
        let e = SphereMuscle::energy(&x, &c).expect("the energy stays finite");
        drift = drift.max((e - e0).abs() / e0.abs());
    })
    .expect("the seed integrates");
    // The integrator alone: replay the derivatives the real run computed,
    // in order, so that it takes exactly the same steps with an rhs that
    // costs a copy. The rest of the wall time is the rhs.
    let mut recorded: Vec<[f64; 4]> = Vec::new();
    dop853_fixed(
        |_t, x: &[f64], xd: &mut [f64]| {
            let d = SphereMuscle::rhs(0.0, &[x[0], x[1], x[2], x[3]], &[], &c)?;
            recorded.push(d);
            xd.copy_from_slice(&d);
            Ok::<(), sinew::Error>(())
        },
        0.0,
        &x0,
        10.0,
        &opts,
        |_, _| {},
    )
    .expect("the seed integrates");
    // Real runs and replays interleaved, so that both see the same machine
    // state; the overhead is the median over the pairs.
    let (mut walls, mut replays, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..repeats {
        let start = Instant::now();
        dop853_fixed(rhs, 0.0, &x0, 10.0, &opts, |_, _| {}).expect("the seed integrates");
        let wall = start.elapsed().as_secs_f64();
        let mut next = 0;
        let start = Instant::now();
        dop853_fixed(
            |_t, _x: &[f64], xd: &mut [f64]| {
                xd.copy_from_slice(&recorded[next]);
                next += 1;
                Ok::<(), sinew::Error>(())
            },
            0.0,
            &x0,
            10.0,
            &opts,
            |_, _| {},
        )
        .expect("the replay integrates");
        let replay = start.elapsed().as_secs_f64();
        walls.push(wall);
        replays.push(replay);
        ratios.push(replay / (wall - replay));
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (wall, integrator, overhead) = (
        median(&mut walls),
        median(&mut replays),
        median(&mut ratios),
    );
    println!(
        "{{\"path\": \"generated Rust + dop853\", \"rtol\": {tol:e}, \"steps\": {}, \"rejected\": {}, \"rhs_evaluations\": {}, \"energy_drift\": {drift:e}, \"wall_ms\": {}, \"rhs_ms\": {}, \"integrator_ms\": {}, \"integrator_overhead_vs_rhs\": {overhead:.3}}}",
        stats.accepted,
        stats.rejected,
        stats.rhs_evaluations,
        wall * 1e3,
        (wall - integrator) * 1e3,
        integrator * 1e3,
    );
}
