//! Trajectories of the seed and the double pendulum against SciPy's
//! solve_ivp (DOP853, rtol = atol = 1e-12; tests/reference/scipy_trajectories.py),
//! integrated here by DOP853 and by Dormand–Prince 5(4) over the compiled tape.

mod support;

use sinew_codegen::optimize::tape::{Registers, Tape};
use sinew_codegen::optimize::{Kind, Program};
use sinew_integrate::{Options, dop853, dopri5};

fn check(name: &str, method: &str) {
    let fx = support::fixture(&format!("{name}_trajectory"));
    let model = support::load_model(name);
    let nums = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let params: Vec<f64> = model
        .parameters
        .iter()
        .map(|p| fx["params"][&p.name].as_f64().unwrap())
        .collect();
    let x0 = nums(&fx["x0"]);
    let times = nums(&fx["t"]);
    let want: Vec<Vec<f64>> = fx["x"].as_array().unwrap().iter().map(nums).collect();
    let n = model.nq();
    let program = Program::build(&model);
    let tape = Tape::new(&program);
    let mut regs = Registers::default();
    let mut c = vec![0.0; program.nc];
    tape.run(Kind::Prepare, &[], &[], &[], &params, &mut c, &mut regs)
        .unwrap();
    let rhs = |_t: f64, x: &[f64], out: &mut [f64]| {
        tape.run(Kind::Rhs, &x[..n], &x[n..], &c, &[], out, &mut regs)
    };
    let opts = Options {
        rtol: 1e-13,
        atol: 1e-13,
        ..Options::default()
    };
    let mut got: Vec<Vec<f64>> = vec![x0.clone()];
    let mut next = 1;
    let mut buf = vec![0.0; 2 * n];
    let t_end = *times.last().unwrap();
    let sample = |step: &sinew_integrate::DenseStep, _: &[f64]| {
        while next < times.len() && times[next] <= step.t1() + 1e-12 {
            step.eval(times[next], &mut buf);
            got.push(buf.clone());
            next += 1;
        }
    };
    if method == "dop853" {
        dop853(rhs, 0.0, &x0, t_end, &opts, sample).unwrap();
    } else {
        dopri5(rhs, 0.0, &x0, t_end, &opts, sample).unwrap();
    }
    assert_eq!(got.len(), times.len());
    let mut worst: f64 = 0.0;
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        for (a, b) in g.iter().zip(w) {
            let e = (a - b).abs() / b.abs().max(1.0);
            worst = worst.max(e);
            assert!(e <= 1e-8, "{name} at t = {}: {a} vs SciPy {b}", times[k]);
        }
    }
    eprintln!("{name} ({method}): worst relative difference from SciPy {worst:.2e}");
}

#[test]
fn seed_trajectory_matches_scipy() {
    check("sphere_muscle", "dop853");
    check("sphere_muscle", "dopri5");
}

#[test]
fn double_pendulum_trajectory_matches_scipy() {
    check("double_pendulum", "dop853");
    check("double_pendulum", "dopri5");
}
