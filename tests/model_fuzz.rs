//! Mutated model sources never panic any stage: they derive a model or
//! return a diagnostic, and a model that derives goes on through printing,
//! optimizing and rendering Rust, C and the manifest (a sample of the C is
//! compiled with gcc).

use proptest::prelude::*;

const SEED: &str = include_str!("../examples/models/sphere_muscle.rs");
const PENDULUM: &str = include_str!("../examples/models/double_pendulum.rs");
const SINK: &str = include_str!("../examples/models/kitchen_sink.rs");
const TREE: &str = include_str!("../tests/reference/trees/branched_tree.rs");
const ELBOW: &str = include_str!("../examples/models/elbow_wrap.rs");

const TOKENS: &[&str] = &[
    ".wrap(",
    ".side(",
    ".around(",
    ".via(",
    "LinearPathway::new(",
    "path_force(",
    ".tangent_points()",
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ";",
    ",",
    ".",
    "+",
    "-",
    "*",
    "/",
    "=",
    "let ",
    "0",
    "1.5",
    "-0.0",
    "1e308",
    "N",
    "N.x",
    "O",
    "theta",
    "R",
    "sin(",
    "powi(",
    "normalize()",
    "magnitude()",
    "Point::new()",
    "coordinate(",
    "parameter(",
    "\"XYZ\"",
    "/ 0",
    "sqrt(-1)",
    "acos(2)",
    "for",
    "|x|",
    "?",
    "&",
    "!",
    "::",
    "fn f() {}",
    "'a",
    "0x1",
    "1u8",
    "9223372036854775807",
    "(-9223372036854775807 - 1)",
    "1e-320",
    "r#match",
    "fn r#int() {",
    "formulation(\"recursive\"); ",
    "formulation(\"lagrange\"); ",
    ".powf(0.5)",
    "piecewise(q - 1 > 0, ln(q), sqrt(q))",
    "/ 1099511627775",
];

/// Runs a source through every stage that follows a successful parse.
fn downstream(src: &str) {
    let Ok(m) = sinew_codegen::lang::parse_model(src, "fuzz.rs") else {
        return;
    };
    downstream_model(&m, src);
}

/// [`downstream`] of a model that derived: printing, optimizing, the DAG
/// against the tape at a few states, the Jacobian against differences,
/// rendering every file and (every 20th model) compiling the C.
fn downstream_model(m: &sinew_codegen::Model, src: &str) {
    static CASES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let mut roots = vec![m.kinetic_energy, m.potential_energy];
    roots.extend(&m.mass_matrix);
    roots.extend(&m.forcing);
    let _ = m
        .arena
        .print_shared(&roots, sinew_codegen::expr::Notation::Sympy);
    let _ = m
        .arena
        .print_shared(&roots, sinew_codegen::expr::Notation::Latex);
    let p = sinew_codegen::optimize::Program::build(m);
    dag_matches_tape_at_a_few_states(m, &p, src);
    if p.has_derivatives() {
        let _ = jacobian_matches_differences(m, &p, src);
    }
    let files = sinew_codegen::builder::render(&p, true, true, true);
    // Every 20th derived model's C through the strict compiler.
    if CASES.fetch_add(1, std::sync::atomic::Ordering::Relaxed) % 20 == 0 {
        let dir = std::env::temp_dir().join(format!("sinew-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (ext, text) in &files {
            std::fs::write(dir.join(format!("{}.{ext}", p.model_name)), text).unwrap();
        }
        let out = std::process::Command::new("gcc")
            .args([
                "-std=c99",
                "-Wall",
                "-Wextra",
                "-Wpedantic",
                "-Werror",
                "-fsyntax-only",
            ])
            .arg(dir.join(format!("{}.c", p.model_name)))
            .output()
            .expect("gcc runs");
        assert!(
            out.status.success(),
            "generated C does not compile:\n{}\n{src}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// The exact Jacobian of a mutant at its initial state against central
/// differences of its rhs (Richardson-extrapolated), where the rhs is
/// smooth there (differences at h and h/2 agree) and both are finite.
/// Returns how many entries it compared.
fn jacobian_matches_differences(
    m: &sinew_codegen::Model,
    p: &sinew_codegen::optimize::Program,
    src: &str,
) -> usize {
    use sinew_codegen::optimize::Kind;
    use sinew_codegen::optimize::tape::{Registers, Tape};
    let tape = Tape::new(p);
    let mut regs = Registers::default();
    let mut c = vec![0.0; p.nc];
    let params: Vec<f64> = p.parameters.iter().map(|x| x.1).collect();
    if tape
        .run(Kind::Prepare, &[], &[], &[], &params, &mut c, &mut regs)
        .is_err()
        || c.iter().any(|v| !v.is_finite())
    {
        return 0;
    }
    let x: Vec<f64> = m
        .coordinates
        .iter()
        .map(|q| q.initial_value)
        .chain(m.coordinates.iter().map(|q| q.initial_speed))
        .chain(m.initial_states())
        .collect();
    let u = m.default_inputs();
    let nx = x.len();
    let mut rhs = |xs: &[f64]| -> Option<Vec<f64>> {
        let mut out = vec![0.0; nx];
        tape.run_state(Kind::Rhs, xs, &u, &c, &[], &mut out, &mut regs)
            .ok()?;
        out.iter()
            .all(|v| v.is_finite() && v.abs() < 1e12)
            .then_some(out)
    };
    if rhs(&x).is_none() {
        return 0;
    }
    let mut j = vec![0.0; nx * nx];
    let mut regs2 = Registers::default();
    if tape
        .run_state(Kind::Jacobian, &x, &u, &c, &[], &mut j, &mut regs2)
        .is_err()
    {
        return 0;
    }
    let mut compared = 0;
    for k in 0..nx {
        let col = |h: f64, rhs: &mut dyn FnMut(&[f64]) -> Option<Vec<f64>>| -> Option<Vec<f64>> {
            let (mut a, mut b) = (x.clone(), x.clone());
            a[k] += h;
            b[k] -= h;
            let (fa, fb) = (rhs(&a)?, rhs(&b)?);
            Some((0..nx).map(|i| (fa[i] - fb[i]) / (2.0 * h)).collect())
        };
        let h = 1e-5 * x[k].abs().max(1.0);
        let (Some(c1), Some(c2)) = (col(h, &mut rhs), col(h / 2.0, &mut rhs)) else {
            continue;
        };
        for i in 0..nx {
            let scale = c2[i].abs().max(1.0);
            if (c1[i] - c2[i]).abs() > 1e-6 * scale {
                continue; // not smooth here
            }
            let fd = (4.0 * c2[i] - c1[i]) / 3.0;
            let exact = j[i * nx + k];
            assert!(
                (exact - fd).abs() <= 1e-5 * scale,
                "d xdot[{i}]/d x[{k}]: exact {exact} vs differences {fd}\n{src}"
            );
            compared += 1;
        }
    }
    compared
}

#[test]
fn the_fuzzers_jacobian_check_compares_the_unmutated_models_whole() {
    for src in [SEED, PENDULUM, SINK, TREE, ELBOW] {
        let m = sinew_codegen::lang::parse_model(src, "fuzz.rs").unwrap();
        let p = sinew_codegen::optimize::Program::build_with(
            &m,
            sinew_codegen::optimize::Derivatives::On,
        );
        let nx = p.nx();
        let compared = jacobian_matches_differences(&m, &p, src);
        assert!(
            4 * compared >= 3 * nx * nx,
            "{compared} of {} entries\n{src}",
            nx * nx
        );
    }
}

fn fuzz_cases() -> u32 {
    std::env::var("SINEW_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300)
}

fn mutate(src: &str, ops: &[(u8, usize, usize)]) -> String {
    let mut s: Vec<char> = src.chars().collect();
    for &(kind, a, b) in ops {
        if s.is_empty() {
            break;
        }
        let i = a % s.len();
        match kind % 3 {
            0 => {
                let j = (i + b % 12).min(s.len());
                s.drain(i..j);
            }
            1 => {
                let t = TOKENS[b % TOKENS.len()];
                for (k, c) in t.chars().enumerate() {
                    s.insert(i + k, c);
                }
            }
            _ => {
                let j = b % s.len();
                s.swap(i, j);
            }
        }
    }
    s.into_iter().collect()
}

proptest! {
    // 300 cases each in CI; `SINEW_FUZZ_CASES=5000 cargo test --release
    // --test model_fuzz` for a longer run.
    #![proptest_config(ProptestConfig { cases: fuzz_cases(), .. ProptestConfig::default() })]

    #[test]
    fn mutated_seed_never_panics(ops in prop::collection::vec((any::<u8>(), any::<usize>(), any::<usize>()), 1..6)) {
        let src = mutate(SEED, &ops);
        // The library's own entry point, on this thread, so a panic fails the test.
        downstream(&src);
    }

    #[test]
    fn mutated_pendulum_never_panics(ops in prop::collection::vec((any::<u8>(), any::<usize>(), any::<usize>()), 1..6)) {
        downstream(&mutate(PENDULUM, &ops));
    }

    #[test]
    fn mutated_kitchen_sink_never_panics(ops in prop::collection::vec((any::<u8>(), any::<usize>(), any::<usize>()), 1..6)) {
        downstream(&mutate(SINK, &ops));
    }

    #[test]
    fn mutated_tree_never_panics(ops in prop::collection::vec((any::<u8>(), any::<usize>(), any::<usize>()), 1..4)) {
        downstream(&mutate(TREE, &ops));
    }

    #[test]
    fn mutated_wrapping_model_never_panics(ops in prop::collection::vec((any::<u8>(), any::<usize>(), any::<usize>()), 1..6)) {
        downstream(&mutate(ELBOW, &ops));
    }

    #[test]
    fn arbitrary_text_never_panics(s in "\\PC{0,200}") {
        let _ = sinew_codegen::lang::parse_model(&s, "fuzz.rs");
        let wrapped = format!("fn m() {{ let q = coordinate(0.0, 0.0); {s} }}");
        let _ = sinew_codegen::lang::parse_model(&wrapped, "fuzz.rs");
    }
}

/// Parses, derives, prints, optimizes and renders every file of `src`.
fn through_the_pipeline(src: &str) -> sinew_codegen::Model {
    let m = sinew_codegen::parse_model(src, "edge.rs").unwrap_or_else(|e| panic!("{e}"));
    for e in [m.forcing[0], m.potential_energy, m.kinetic_energy] {
        let _ = m.arena.to_sympy(e);
        let _ = m.arena.to_latex(e);
    }
    let p = sinew_codegen::optimize::Program::build(&m);
    let _ = sinew_codegen::builder::render(&p, true, true, true);
    m
}

#[test]
fn i64_min_as_a_coefficient_does_not_overflow() {
    // Regression: `show` panicked in print.rs and `emit` in factor.rs on
    // abs(i64::MIN).
    let m = through_the_pipeline(
        "fn edge() {
            let q = coordinate(0.1, 0.0);
            kinetic_energy(q.dt().powi(2) / 2);
            potential_energy((-9223372036854775807 - 1) * q);
        }",
    );
    let e = m.evaluate(&[], &[0.1], &[0.0]).unwrap();
    assert_eq!(e.forcing[0], 9223372036854775808.0);
}

#[test]
fn rational_denominators_whose_lcm_leaves_i64_do_not_wrap() {
    // Regression: the common-factor pass multiplied the two denominators in
    // i64, which wraps in a release build (a wrong result).
    let m = through_the_pipeline(
        "fn edge() {
            let q = coordinate(0.1, 0.0);
            kinetic_energy(q.dt().powi(2) / 2);
            potential_energy(q.powi(2) / 1099511627775 + q.powi(3) / 9223372036854775783);
        }",
    );
    let q = 0.7f64;
    let want = -(2.0 * q / 1099511627775.0 + 3.0 * q * q / 9223372036854775783.0);
    let e = m.evaluate(&[], &[q], &[0.0]).unwrap();
    assert!(
        (e.forcing[0] - want).abs() <= 1e-15 * want.abs(),
        "{} vs {want}",
        e.forcing[0]
    );
    use sinew_codegen::optimize::tape::{Registers, Tape};
    use sinew_codegen::optimize::{Kind, Program};
    let p = Program::build(&m);
    let tape = Tape::new(&p);
    let mut regs = Registers::default();
    let mut c = vec![0.0; p.nc];
    tape.run(Kind::Prepare, &[], &[], &[], &[], &mut c, &mut regs)
        .unwrap();
    let mut f = [0.0];
    tape.run(Kind::Forcing, &[q], &[0.0], &c, &[], &mut f, &mut regs)
        .unwrap();
    assert!(
        (f[0] - want).abs() <= 1e-14 * want.abs(),
        "tape {} vs {want}",
        f[0]
    );
}

/// Evaluates output 0 of `m` by the DAG and by the optimized program (the
/// tape), at a state: (DAG value, tape value or None on an error code).
fn output_both_ways(m: &sinew_codegen::Model, q: &[f64]) -> (f64, Option<f64>) {
    use sinew_codegen::optimize::tape::{Registers, Tape};
    use sinew_codegen::optimize::{Kind, Program};
    let n = m.nq();
    let qd = vec![0.0; n];
    let e = m.evaluate(&[], q, &qd).unwrap();
    let p = Program::build(m);
    let tape = Tape::new(&p);
    let mut regs = Registers::default();
    let mut c = vec![0.0; p.nc];
    tape.run(Kind::Prepare, &[], &[], &[], &[], &mut c, &mut regs)
        .unwrap();
    let mut y = vec![0.0; p.ny];
    let r = tape.run(Kind::Outputs, q, &qd, &c, &[], &mut y, &mut regs);
    (e.outputs[0], r.ok().map(|_| y[0]))
}

#[test]
fn factoring_never_divides_by_what_the_model_did_not() {
    // Regression: √s·q + √s·q² + q became q·(1 + s·(s^(−½) + q·s^(−½))),
    // so the generated code failed at s = 0 where the model is 0.
    let src = "fn fs() {
        let q = coordinate(0.3, 0.0);
        let s = coordinate(0.0, 0.0);
        kinetic_energy(q.dt().powi(2) / 2 + s.dt().powi(2) / 2);
        output(\"y\", sqrt(s) * q + sqrt(s) * q * q + q);
    }";
    let m = sinew_codegen::parse_model(src, "fs.rs").unwrap();
    assert_eq!(output_both_ways(&m, &[0.5, 0.0]), (0.5, Some(0.5)));
}

#[test]
fn random_sums_of_powers_evaluate_alike_before_and_after_optimizing() {
    // Sums of c·q^a·s^b·(1+s)^d with half-integer and negative exponents,
    // at points that include the zeros of q and s: the optimized code
    // agrees with the DAG wherever the DAG is finite.
    let exps = ["0.5", "1", "1.5", "2", "3"];
    let mut seed = 0x1234_5678_9abc_def1u64;
    let mut next = |n: usize| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed % n as u64) as usize
    };
    for case in 0..150 {
        let mut terms = Vec::new();
        for _ in 0..2 + next(4) {
            let mut t = format!("{}", 1 + next(5));
            for base in ["q", "s", "(1 + s)"] {
                if next(3) > 0 {
                    t += &format!(" * {base}.powf({})", exps[next(exps.len())]);
                }
            }
            if next(4) == 0 {
                t += " / (2 + q)";
            }
            terms.push(t);
        }
        let src = format!(
            "fn sums() {{
                let q = coordinate(0.3, 0.0);
                let s = coordinate(0.2, 0.0);
                kinetic_energy(q.dt().powi(2) / 2 + s.dt().powi(2) / 2);
                output(\"y\", {});
            }}",
            terms.join(" + ")
        );
        let m = sinew_codegen::parse_model(&src, "sums.rs").unwrap_or_else(|e| panic!("{e}"));
        for point in [[0.0, 0.0], [0.7, 0.0], [0.0, 0.4], [1.3, 2.1]] {
            let (dag, tape) = output_both_ways(&m, &point);
            if !dag.is_finite() {
                continue;
            }
            let got = tape.unwrap_or_else(|| panic!("case {case} at {point:?}: the optimized code failed where the model is {dag}\n{src}"));
            assert!(
                (got - dag).abs() <= 1e-12 * dag.abs().max(1.0),
                "case {case} at {point:?}: {got} vs {dag}\n{src}"
            );
        }
    }
}

#[test]
fn a_constant_that_overflows_in_the_derivation_is_a_model_error() {
    // Regression (found by the fuzzer): `(1 + s²).powf(1.51e308)` is finite,
    // but differentiating it twice multiplies the exponents into an
    // infinite constant, and the Rust emitter panicked on the literal.
    let src = "fn big() {
        let s = coordinate(0.5, 0.0);
        kinetic_energy(s.dt().powi(2));
        potential_energy((1 + s.powi(2)).powf(1.51e308) * s.dt().powi(2));
    }";
    let err = sinew_codegen::parse_model(src, "big.rs")
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("big.rs:1:4: error: the equations of motion have no real value"),
        "{err}"
    );
}
