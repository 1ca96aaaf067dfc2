//! The generated Rust and the generated C (linked by examples/build.rs)
//! against the SymPy fixtures, and against each other.

use sinew_examples::{
    c, cylinder_muscle::CylinderMuscle, double_pendulum::DoublePendulum,
    rigid_body_3d::RigidBody3d, sphere_muscle::SphereMuscle,
};

fn fixture(name: &str) -> serde_json::Value {
    let p = format!(
        "{}/../tests/reference/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    );
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn close(got: f64, want: f64, tol: f64) -> bool {
    (got - want).abs() <= tol * want.abs().max(1.0)
}

struct Point {
    params: Vec<f64>,
    x: Vec<f64>,
    m: Vec<f64>,
    f: Vec<f64>,
    qdd: Vec<f64>,
    e: f64,
    y: Vec<f64>,
}

fn points(name: &str) -> Vec<Point> {
    let fx = fixture(name);
    let nums = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let pnames: Vec<String> = fx["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    let onames: Vec<String> = fx["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    fx["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| Point {
            params: pnames
                .iter()
                .map(|n| p["params"][n].as_f64().unwrap())
                .collect(),
            x: nums(&p["q"]).into_iter().chain(nums(&p["qd"])).collect(),
            m: p["M"].as_array().unwrap().iter().flat_map(nums).collect(),
            f: nums(&p["f"]),
            qdd: nums(&p["qdd"]),
            e: p["T"].as_f64().unwrap() + p["V"].as_f64().unwrap(),
            y: onames
                .iter()
                .map(|n| p["outputs"][n].as_f64().unwrap())
                .collect(),
        })
        .collect()
}

/// Checks one model's generated Rust (`$ty`) and C (`$prefix_*`) at every
/// fixture point: both against SymPy to 1e-11, and Rust against C to 1e-14.
macro_rules! check_model {
    ($name:literal, $ty:ty, $nq:literal, $np:literal, $nc:expr, $ny:literal,
     $prep:ident, $mm:ident, $fo:ident, $rhs:ident, $en:ident, $out:ident) => {{
        const NX: usize = 2 * $nq;
        for (k, pt) in points($name).iter().enumerate() {
            let p: [f64; $np] = pt.params.clone().try_into().unwrap();
            let x: [f64; NX] = pt.x.clone().try_into().unwrap();
            let q: [f64; $nq] = x[..$nq].try_into().unwrap();
            let cr = <$ty>::prepare(&p);
            let m = <$ty>::mass_matrix(&q, &cr).unwrap();
            let f = <$ty>::forcing(&x, &[], &cr).unwrap();
            let xd = <$ty>::rhs(0.0, &x, &[], &cr).unwrap();
            let e = <$ty>::energy(&x, &cr).unwrap();
            let y = <$ty>::outputs(&x, &[], &cr).unwrap();
            let mut cc = [0.0; $nc];
            let (mut mc, mut fc, mut xdc, mut yc) =
                ([0.0; $nq * $nq], [0.0; $nq], [0.0; NX], [0.0; $ny]);
            // SAFETY: every array has the length the generated header declares.
            let ec = unsafe {
                c::$prep(p.as_ptr(), cc.as_mut_ptr());
                assert_eq!(c::$mm(q.as_ptr(), cc.as_ptr(), mc.as_mut_ptr()), 0);
                assert_eq!(
                    c::$fo(x.as_ptr(), std::ptr::null(), cc.as_ptr(), fc.as_mut_ptr()),
                    0
                );
                assert_eq!(
                    c::$rhs(
                        0.0,
                        x.as_ptr(),
                        std::ptr::null(),
                        cc.as_ptr(),
                        xdc.as_mut_ptr()
                    ),
                    0
                );
                assert_eq!(
                    c::$out(x.as_ptr(), std::ptr::null(), cc.as_ptr(), yc.as_mut_ptr()),
                    0
                );
                let mut e = 0.0;
                assert_eq!(c::$en(x.as_ptr(), cc.as_ptr(), &mut e), 0);
                e
            };
            let pairs = m
                .iter()
                .zip(&pt.m)
                .map(|(a, b)| ("M", *a, *b))
                .chain(f.iter().zip(&pt.f).map(|(a, b)| ("f", *a, *b)))
                .chain(xd[$nq..].iter().zip(&pt.qdd).map(|(a, b)| ("qdd", *a, *b)))
                .chain(std::iter::once(("energy", e, pt.e)))
                .chain(y.iter().zip(&pt.y).map(|(a, b)| ("output", *a, *b)));
            for (what, got, want) in pairs {
                assert!(
                    close(got, want, 1e-11),
                    "{} point {k}: Rust {what} = {got}, SymPy {want}",
                    $name
                );
            }
            let rust_c = m
                .iter()
                .zip(&mc)
                .chain(f.iter().zip(&fc))
                .chain(xd.iter().zip(&xdc))
                .chain(y.iter().zip(&yc))
                .chain(std::iter::once((&e, &ec)));
            for (a, b) in rust_c {
                assert!(
                    close(*a, *b, 1e-14),
                    "{} point {k}: Rust {a} vs C {b}",
                    $name
                );
            }
        }
    }};
}

#[test]
fn seed_generated_rust_and_c_match_sympy_and_each_other() {
    check_model!(
        "sphere_muscle",
        SphereMuscle,
        2,
        10,
        SphereMuscle::NC,
        1,
        sphere_muscle_prepare,
        sphere_muscle_mass_matrix,
        sphere_muscle_forcing,
        sphere_muscle_rhs,
        sphere_muscle_energy,
        sphere_muscle_outputs
    );
}

#[test]
fn double_pendulum_generated_rust_and_c_match_sympy_and_each_other() {
    check_model!(
        "double_pendulum",
        DoublePendulum,
        2,
        14,
        DoublePendulum::NC,
        1,
        double_pendulum_prepare,
        double_pendulum_mass_matrix,
        double_pendulum_forcing,
        double_pendulum_rhs,
        double_pendulum_energy,
        double_pendulum_outputs
    );
}

#[test]
fn cylinder_generated_rust_and_c_match_sympy_and_each_other() {
    check_model!(
        "cylinder_muscle",
        CylinderMuscle,
        2,
        8,
        CylinderMuscle::NC,
        1,
        cylinder_muscle_prepare,
        cylinder_muscle_mass_matrix,
        cylinder_muscle_forcing,
        cylinder_muscle_rhs,
        cylinder_muscle_energy,
        cylinder_muscle_outputs
    );
}

#[test]
fn rigid_body_3d_generated_rust_and_c_match_sympy_and_each_other() {
    check_model!(
        "rigid_body_3d",
        RigidBody3d,
        3,
        13,
        RigidBody3d::NC,
        1,
        rigid_body_3d_prepare,
        rigid_body_3d_mass_matrix,
        rigid_body_3d_forcing,
        rigid_body_3d_rhs,
        rigid_body_3d_energy,
        rigid_body_3d_outputs
    );
}

#[test]
fn singular_mass_matrix_is_an_error_code_not_a_nan() {
    // θ = 0 is the sphere's pole: M = diag(mR², 0).
    let cr = SphereMuscle::prepare(&SphereMuscle::DEFAULTS);
    let x = [0.0, 0.3, 0.1, 0.1];
    assert_eq!(
        SphereMuscle::rhs(0.0, &x, &[], &cr),
        Err(sinew::Error::SingularMassMatrix)
    );
    let mut xd = [0.0; 4];
    // SAFETY: arrays of the header's sizes.
    let code = unsafe {
        c::sphere_muscle_rhs(
            0.0,
            x.as_ptr(),
            std::ptr::null(),
            cr.as_ptr(),
            xd.as_mut_ptr(),
        )
    };
    assert_eq!(code, 1);
}

#[test]
fn a_declared_parameter_constraint_is_checked_by_rust_c_and_prepare() {
    use sinew::System;
    assert_eq!(
        SphereMuscle::check_parameters(&SphereMuscle::DEFAULTS),
        Ok(())
    );
    // The origin A = (0.5, 0.2, 0.1) inside the bone of radius 1.
    let mut p = SphereMuscle::DEFAULTS;
    (p[4], p[5], p[6]) = (0.5, 0.2, 0.1);
    let want = Err(sinew::Error::InvalidParameters {
        constraint: "Ax * Ax + Ay * Ay + Az * Az > R * R",
    });
    assert_eq!(SphereMuscle::check_parameters(&p), want);
    let mut c = [0.0; SphereMuscle::NC];
    assert_eq!(<SphereMuscle as System>::prepare(&p, &mut c), want);
    let mut violated = -1;
    // SAFETY: an array of the header's size and one int.
    let code = unsafe { c::sphere_muscle_check_parameters(p.as_ptr(), &mut violated) };
    assert_eq!((code, violated), (3, 1));
    // A NaN radius breaks `R > 0`, and NULL is allowed for the index.
    p = SphereMuscle::DEFAULTS;
    p[0] = f64::NAN;
    assert_eq!(
        SphereMuscle::check_parameters(&p),
        Err(sinew::Error::InvalidParameters {
            constraint: "R > 0"
        })
    );
    // SAFETY: as above; the index pointer may be null.
    let code = unsafe { c::sphere_muscle_check_parameters(p.as_ptr(), std::ptr::null_mut()) };
    assert_eq!(code, 3);
    assert_eq!(
        sinew::Error::from_code(3).map(|e| matches!(e, sinew::Error::InvalidParameters { .. })),
        Some(true)
    );
}

#[test]
fn non_finite_input_is_an_error_code() {
    let cr = SphereMuscle::prepare(&SphereMuscle::DEFAULTS);
    let x = [1.0, f64::NAN, 0.1, 0.1];
    assert_eq!(
        SphereMuscle::rhs(0.0, &x, &[], &cr),
        Err(sinew::Error::NonFinite)
    );
    let mut y = [0.0; 1];
    // SAFETY: arrays of the header's sizes.
    let code = unsafe {
        c::sphere_muscle_outputs(x.as_ptr(), std::ptr::null(), cr.as_ptr(), y.as_mut_ptr())
    };
    assert_eq!(code, 2);
}

#[test]
fn the_system_trait_mirrors_the_inherent_functions() {
    use sinew::System;
    let mut cr = vec![0.0; <SphereMuscle as System>::NC];
    <SphereMuscle as System>::prepare(<SphereMuscle as System>::DEFAULTS, &mut cr).unwrap();
    let mut xd = [0.0; 4];
    <SphereMuscle as System>::rhs(
        0.0,
        <SphereMuscle as System>::INITIAL_STATE,
        &[],
        &cr,
        &mut xd,
    )
    .unwrap();
    let direct = SphereMuscle::rhs(
        0.0,
        &SphereMuscle::INITIAL_STATE,
        &[],
        &SphereMuscle::prepare(&SphereMuscle::DEFAULTS),
    )
    .unwrap();
    assert_eq!(xd, direct);
    let mut short = [0.0; 3];
    assert_eq!(
        <SphereMuscle as System>::rhs(0.0, &[0.0; 4], &[], &cr, &mut short),
        Err(sinew::Error::WrongLength)
    );
    // SAFETY: no arguments.
    assert_eq!(unsafe { c::sphere_muscle_abi_version() }, 5);
}

#[test]
fn the_c_program_prints_what_the_rust_program_prints() {
    let root = format!("{}/..", env!("CARGO_MANIFEST_DIR"));
    let out = std::env::temp_dir().join(format!("sinew-seed-c-{}", std::process::id()));
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let status = std::process::Command::new(&cc)
        .args([
            "-std=c99",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            "-Werror",
            "-I",
            sinew_examples::OUT_DIR,
        ])
        .arg(format!("{root}/examples/c/seed.c"))
        .arg(format!("{}/sphere_muscle.c", sinew_examples::OUT_DIR))
        .arg("-lm")
        .arg("-o")
        .arg(&out)
        .status()
        .expect("a C compiler runs");
    assert!(status.success(), "compiling examples/c/seed.c failed");
    let text =
        String::from_utf8(std::process::Command::new(&out).output().unwrap().stdout).unwrap();
    let c_vals: Vec<f64> = text
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    let cr = SphereMuscle::prepare(&SphereMuscle::DEFAULTS);
    let x = SphereMuscle::INITIAL_STATE;
    let mut rust_vals: Vec<f64> = SphereMuscle::rhs(0.0, &x, &[], &cr).unwrap().to_vec();
    rust_vals.push(SphereMuscle::energy(&x, &cr).unwrap());
    rust_vals.push(SphereMuscle::outputs(&x, &[], &cr).unwrap()[0]);
    assert_eq!(c_vals.len(), rust_vals.len(), "{text}");
    for (a, b) in c_vals.iter().zip(&rust_vals) {
        assert!(close(*a, *b, 1e-14), "C {a} vs Rust {b}");
    }
    let _ = std::fs::remove_file(out);
}

#[test]
fn the_tape_computes_what_the_generated_rust_computes() {
    use sinew_codegen::optimize::tape::{Registers, Tape};
    use sinew_codegen::optimize::{Kind, Program};
    let path = format!("{}/models/sphere_muscle.rs", env!("CARGO_MANIFEST_DIR"));
    let program = Program::build(&sinew_codegen::parse_model_file(path).unwrap());
    let tape = Tape::new(&program);
    let mut regs = Registers::default();
    let mut c = vec![0.0; program.nc];
    tape.run(
        Kind::Prepare,
        &[],
        &[],
        &[],
        &SphereMuscle::DEFAULTS,
        &mut c,
        &mut regs,
    )
    .unwrap();
    assert_eq!(c, SphereMuscle::prepare(&SphereMuscle::DEFAULTS).to_vec());
    for pt in points("sphere_muscle").iter().take(50) {
        let mut xd = [0.0; 4];
        tape.run(
            Kind::Rhs,
            &pt.x[..2],
            &pt.x[2..],
            &c,
            &[],
            &mut xd,
            &mut regs,
        )
        .unwrap();
        let x: [f64; 4] = pt.x.clone().try_into().unwrap();
        // Same operations in the same order: bit-for-bit equal.
        assert_eq!(
            xd,
            SphereMuscle::rhs(
                0.0,
                &x,
                &[],
                &SphereMuscle::prepare(&SphereMuscle::DEFAULTS)
            )
            .unwrap()
        );
    }
}

#[test]
fn every_language_function_agrees_between_tape_and_generated_rust() {
    use sinew_codegen::optimize::tape::{Registers, Tape};
    use sinew_codegen::optimize::{Kind, Program};
    use sinew_examples::kitchen_sink::KitchenSink;
    let path = format!("{}/models/kitchen_sink.rs", env!("CARGO_MANIFEST_DIR"));
    let model = sinew_codegen::parse_model_file(path).unwrap();
    let program = Program::build(&model);
    let tape = Tape::new(&program);
    let mut regs = Registers::default();
    let mut c = vec![0.0; program.nc];
    tape.run(
        Kind::Prepare,
        &[],
        &[],
        &[],
        &KitchenSink::DEFAULTS,
        &mut c,
        &mut regs,
    )
    .unwrap();
    let cr = KitchenSink::prepare(&KitchenSink::DEFAULTS);
    for (i, x) in [
        [0.3, 0.5, 0.1, 0.0],
        [-0.7, 0.1, 1.0, -0.5],
        [1.2, 0.9, -0.3, 0.4],
    ]
    .iter()
    .enumerate()
    {
        let mut xd = [0.0; 4];
        tape.run(Kind::Rhs, &x[..2], &x[2..], &c, &[], &mut xd, &mut regs)
            .unwrap();
        assert_eq!(xd, KitchenSink::rhs(0.0, x, &[], &cr).unwrap(), "state {i}");
        // And against the model's own evaluator (the DAG, not the program).
        let e = model
            .evaluate(&KitchenSink::DEFAULTS, &x[..2], &x[2..])
            .unwrap();
        for (a, b) in xd[2..].iter().zip(&e.qdd) {
            assert!(close(*a, *b, 1e-12), "state {i}: {a} vs {b}");
        }
        let mut y = [0.0; 2];
        tape.run(Kind::Outputs, &x[..2], &x[2..], &c, &[], &mut y, &mut regs)
            .unwrap();
        assert_eq!(y, KitchenSink::outputs(x, &[], &cr).unwrap());
    }
}

#[test]
fn the_static_system_gives_the_array_functions_on_nalgebra_types() {
    use sinew::StaticSystem;
    use sinew::nalgebra::SVector;
    use sinew_examples::double_pendulum::DoublePendulum as D;
    let p = D::default_parameters();
    let c = D::constants(&p).unwrap();
    assert_eq!(c.as_slice(), D::prepare(&D::DEFAULTS));
    let x = D::initial_state();
    let cr = D::prepare(&D::DEFAULTS);
    let xa: [f64; 4] = x.as_slice().try_into().unwrap();
    assert_eq!(
        D::rhs_at(0.0, &x, &SVector::zeros(), &c)
            .unwrap()
            .as_slice(),
        D::rhs(0.0, &xa, &[], &cr).unwrap()
    );
    let q = SVector::<f64, 2>::new(x[0], x[1]);
    let m = D::mass_matrix_at(&q, &c).unwrap();
    let ma = D::mass_matrix(&[x[0], x[1]], &cr).unwrap();
    // Row-major array, (row, column) matrix.
    for (i, j) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
        assert_eq!(m[(i, j)], ma[2 * i + j]);
    }
    assert!(ma[1] != 0.0, "the double pendulum couples its coordinates");
    assert_eq!(
        D::forcing_at(&x, &D::default_inputs(), &c)
            .unwrap()
            .as_slice(),
        D::forcing(&xa, &[], &cr).unwrap()
    );
    assert_eq!(D::energy_at(&x, &c).unwrap(), D::energy(&xa, &cr).unwrap());
    assert_eq!(
        D::outputs_at(&x, &SVector::zeros(), &c).unwrap().as_slice(),
        D::outputs(&xa, &[], &cr).unwrap()
    );
}

/// Runs every derivative function of a generated model three ways: the
/// generated Rust (through `sinew::Jacobians`), the tape, and the generated C.
struct DerivativeCalls {
    c_jac: unsafe extern "C" fn(f64, *const f64, *const f64, *const f64, *mut f64) -> i32,
    c_input_jac: unsafe extern "C" fn(f64, *const f64, *const f64, *const f64, *mut f64) -> i32,
    c_residual: ImplicitFn,
    c_rjx: ImplicitFn,
    c_rjxd: ImplicitFn,
}

type ImplicitFn =
    unsafe extern "C" fn(f64, *const f64, *const f64, *const f64, *const f64, *mut f64) -> i32;

fn derivatives_agree<S: sinew::Jacobians>(file: &str, calls: DerivativeCalls) {
    use sinew_codegen::optimize::tape::{Registers, Tape};
    use sinew_codegen::optimize::{Kind, Program};
    let path = format!("{}/models/{file}.rs", env!("CARGO_MANIFEST_DIR"));
    let program = Program::build(&sinew_codegen::parse_model_file(path).unwrap());
    let tape = Tape::new(&program);
    let mut regs = Registers::default();
    let mut c = vec![0.0; S::NC];
    S::prepare(S::DEFAULTS, &mut c).unwrap();
    let (nx, nu) = (S::INITIAL_STATE.len(), S::NU);
    let u: Vec<f64> = S::INPUT_DEFAULTS.iter().map(|v| v + 0.3).collect();
    let c_close = |a: &[f64], b: &[f64], what: &str| {
        for (k, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                close(*x, *y, 1e-12),
                "{file} {what}[{k}]: C {x} vs Rust {y}"
            );
        }
    };
    let mut ran = 0;
    for i in 0..20 {
        let x: Vec<f64> = S::INITIAL_STATE
            .iter()
            .enumerate()
            .map(|(k, v)| {
                let w = ((i * 7 + k * 3) % 11) as f64 / 10.0 - 0.5;
                v * (1.0 + 0.2 * w) + 0.05 * w
            })
            .collect();
        let mut xdot = vec![0.0; nx];
        if S::rhs(0.0, &x, &u, &c, &mut xdot).is_err() {
            continue;
        }
        ran += 1;
        let mut j = vec![0.0; nx * nx];
        let mut b = vec![0.0; nx * nu];
        S::jacobian(0.0, &x, &u, &c, &mut j).unwrap();
        S::input_jacobian(0.0, &x, &u, &c, &mut b).unwrap();
        let mut r = vec![0.0; nx];
        S::residual(0.0, &x, &xdot, &u, &c, &mut r).unwrap();
        let mut rjx = vec![0.0; S::RESIDUAL_JACOBIAN_X_COLS.len()];
        let mut rjxd = vec![0.0; S::RESIDUAL_JACOBIAN_XDOT_COLS.len()];
        S::residual_jacobian_x(0.0, &x, &xdot, &u, &c, &mut rjx).unwrap();
        S::residual_jacobian_xdot(0.0, &x, &xdot, &u, &c, &mut rjxd).unwrap();
        // The tape: the same operations in the same order, bit for bit.
        for (kind, rust) in [(Kind::Jacobian, &j), (Kind::InputJacobian, &b)] {
            let mut t = vec![0.0; rust.len()];
            tape.run_state(kind, &x, &u, &c, &[], &mut t, &mut regs)
                .unwrap();
            assert_eq!(&t, rust, "{file} {kind:?}");
        }
        for (kind, rust) in [
            (Kind::Residual, &r),
            (Kind::ResidualJacobianX, &rjx),
            (Kind::ResidualJacobianXdot, &rjxd),
        ] {
            let mut t = vec![0.0; rust.len()];
            tape.run_implicit(kind, &x, &xdot, &u, &c, &mut t, &mut regs)
                .unwrap();
            assert_eq!(&t, rust, "{file} {kind:?}");
        }
        // The C, and the patterns the header and the Rust constants share.
        let mut cj = vec![0.0; nx * nx];
        let mut cb = vec![0.0; nx * nu];
        let mut cr = vec![0.0; nx];
        let mut cjx = vec![0.0; rjx.len()];
        let mut cjxd = vec![0.0; rjxd.len()];
        // SAFETY: every array has the length the model's sizes give.
        unsafe {
            let (xp, up, cp, xdp) = (x.as_ptr(), u.as_ptr(), c.as_ptr(), xdot.as_ptr());
            assert_eq!((calls.c_jac)(0.0, xp, up, cp, cj.as_mut_ptr()), 0);
            assert_eq!((calls.c_input_jac)(0.0, xp, up, cp, cb.as_mut_ptr()), 0);
            assert_eq!((calls.c_residual)(0.0, xp, xdp, up, cp, cr.as_mut_ptr()), 0);
            assert_eq!((calls.c_rjx)(0.0, xp, xdp, up, cp, cjx.as_mut_ptr()), 0);
            assert_eq!((calls.c_rjxd)(0.0, xp, xdp, up, cp, cjxd.as_mut_ptr()), 0);
        }
        c_close(&cj, &j, "jacobian");
        c_close(&cb, &b, "input_jacobian");
        c_close(&cr, &r, "residual");
        c_close(&cjx, &rjx, "residual_jacobian_x");
        c_close(&cjxd, &rjxd, "residual_jacobian_xdot");
    }
    assert!(ran >= 15, "{file}: rhs failed at {} of 20 states", 20 - ran);
    let pat = program
        .function(Kind::ResidualJacobianX)
        .pattern
        .clone()
        .unwrap();
    assert_eq!(
        S::RESIDUAL_JACOBIAN_X_ROW_PTR,
        pat.row_pointers().as_slice()
    );
    let header = std::fs::read_to_string(format!("{}/{file}.h", sinew_examples::OUT_DIR)).unwrap();
    let up = file.to_ascii_uppercase();
    assert!(header.contains(&format!(
        "#define {up}_RESIDUAL_JACOBIAN_X_NNZ {}",
        pat.entries.len()
    )));
}

#[test]
fn the_derivatives_agree_between_generated_rust_c_and_the_tape() {
    use sinew_examples::driven_pendulum::DrivenPendulum;
    use sinew_examples::elbow_muscles::ElbowMuscles;
    derivatives_agree::<SphereMuscle>(
        "sphere_muscle",
        DerivativeCalls {
            c_jac: c::sphere_muscle_jacobian,
            c_input_jac: c::sphere_muscle_input_jacobian,
            c_residual: c::sphere_muscle_residual,
            c_rjx: c::sphere_muscle_residual_jacobian_x,
            c_rjxd: c::sphere_muscle_residual_jacobian_xdot,
        },
    );
    derivatives_agree::<DrivenPendulum>(
        "driven_pendulum",
        DerivativeCalls {
            c_jac: c::driven_pendulum_jacobian,
            c_input_jac: c::driven_pendulum_input_jacobian,
            c_residual: c::driven_pendulum_residual,
            c_rjx: c::driven_pendulum_residual_jacobian_x,
            c_rjxd: c::driven_pendulum_residual_jacobian_xdot,
        },
    );
    derivatives_agree::<ElbowMuscles>(
        "elbow_muscles",
        DerivativeCalls {
            c_jac: c::elbow_muscles_jacobian,
            c_input_jac: c::elbow_muscles_input_jacobian,
            c_residual: c::elbow_muscles_residual,
            c_rjx: c::elbow_muscles_residual_jacobian_x,
            c_rjxd: c::elbow_muscles_residual_jacobian_xdot,
        },
    );
}

/// `piecewise(x >= y, a, b)` takes `a` at x = y, and `<=` likewise: the DAG
/// and the tape (so the generated code, which the tape equals) agree on
/// each comparison at, above and below the switch.
/// Regression: `>=` and `<=` selected as `>` and `<`.
#[test]
fn piecewise_non_strict_conditions_take_the_true_branch_at_equality() {
    use sinew_codegen::optimize::tape::{Registers, Tape};
    use sinew_codegen::optimize::{Kind, Program};
    let src = "fn switches() {
    let q = coordinate(0.0, 0.0);
    let y = parameter(0.5);
    particle(Point::fixed().locate(q * ReferenceFrame::inertial().x), 1.0);
    output(\"ge\", piecewise(q >= y, 1.0, 2.0));
    output(\"le\", piecewise(q <= y, 1.0, 2.0));
    output(\"gt\", piecewise(q > y, 1.0, 2.0));
    output(\"lt\", piecewise(q < y, 1.0, 2.0));
}
";
    let model = sinew_codegen::parse_model(src, "switches.rs").unwrap();
    let program = Program::build(&model);
    let tape = Tape::new(&program);
    let mut regs = Registers::default();
    let p = [0.5];
    let mut c = vec![0.0; program.nc];
    tape.run(Kind::Prepare, &[], &[], &[], &p, &mut c, &mut regs)
        .unwrap();
    for (q, want) in [
        (0.5, [1.0, 1.0, 2.0, 2.0]),
        (0.7, [1.0, 2.0, 1.0, 2.0]),
        (0.3, [2.0, 1.0, 2.0, 1.0]),
    ] {
        let dag = model
            .evaluator()
            .evaluate_with(&p, &[q], &[0.0], &[], &[])
            .unwrap()
            .outputs;
        assert_eq!(dag, want, "DAG at q = {q}");
        let mut y = [0.0; 4];
        tape.run_state(Kind::Outputs, &[q, 0.0], &[], &c, &p, &mut y, &mut regs)
            .unwrap();
        assert_eq!(y, want, "tape at q = {q}");
    }
}

/// 37 states near the initial one through `rhs_batch` and one by one: the
/// same bits; then state 29 made NaN: the batch names it, with the error
/// `rhs` gives, and the states before it are written.
macro_rules! batch_agrees {
    ($ty:ty) => {{
        type M = $ty;
        const N: usize = 37;
        let c = M::prepare(&M::DEFAULTS);
        let mut x = vec![0.0; M::NX * N];
        let mut u = vec![0.0; M::NU * N];
        for k in 0..N {
            for (i, x0) in M::INITIAL_STATE.iter().enumerate() {
                x[i * N + k] = x0 + 0.02 * (1.3 * k as f64 + 0.7 * i as f64).sin();
            }
            for (i, u0) in M::INPUT_DEFAULTS.iter().enumerate() {
                u[i * N + k] = u0 + 0.1 * (0.9 * k as f64 + i as f64).cos();
            }
        }
        let one = |x: &[f64], k: usize| {
            let xs: [f64; M::NX] = std::array::from_fn(|i| x[i * N + k]);
            let us: [f64; M::NU] = std::array::from_fn(|i| u[i * N + k]);
            M::rhs(0.0, &xs, &us, &c)
        };
        let mut xdot = vec![0.0; M::NX * N];
        M::rhs_batch(0.0, &x, &u, &c, &mut xdot).unwrap();
        for k in 0..N {
            let want = one(&x, k).unwrap();
            for i in 0..M::NX {
                assert_eq!(
                    xdot[i * N + k].to_bits(),
                    want[i].to_bits(),
                    "{} state {k}",
                    M::NAME
                );
            }
        }
        x[(M::NX - 1) * N + 29] = f64::NAN;
        let mut xdot = vec![0.0; M::NX * N];
        let err = M::rhs_batch(0.0, &x, &u, &c, &mut xdot).unwrap_err();
        assert_eq!(err.state, 29, "{}", M::NAME);
        assert_eq!(Err(err.error), one(&x, 29), "{}", M::NAME);
        for k in 0..29 {
            let want = one(&x, k).unwrap();
            assert_eq!(
                xdot[(M::NX - 1) * N + k].to_bits(),
                want[M::NX - 1].to_bits()
            );
        }
        let short = M::rhs_batch(0.0, &x[1..], &u, &c, &mut xdot).unwrap_err();
        assert_eq!(short.error, sinew::Error::WrongLength);
    }};
}

#[test]
fn the_rust_batch_gives_every_state_the_bits_of_the_one_state_rhs() {
    use sinew_examples::*;
    batch_agrees!(SphereMuscle);
    batch_agrees!(sphere_muscle_libm::SphereMuscle);
    batch_agrees!(DoublePendulum);
    batch_agrees!(CylinderMuscle);
    batch_agrees!(RigidBody3d);
    batch_agrees!(kitchen_sink::KitchenSink);
    batch_agrees!(spring::Spring);
    batch_agrees!(elbow_wrap::ElbowWrap);
    batch_agrees!(sphere_muscle_wrapped::SphereMuscleWrapped);
    batch_agrees!(driven_pendulum::DrivenPendulum);
    batch_agrees!(elbow_muscles::ElbowMuscles);
}
