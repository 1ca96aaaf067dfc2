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
    if CASES.fetch_add(1, std::sync::atomic::Ordering::Relaxed) % 20 == 0
        && let Err(e) = strict_gcc(&p.model_name, &files)
    {
        panic!("generated C does not compile:\n{e}\n{src}");
    }
}

/// Writes rendered files to a fresh directory and compiles the C with gcc's
/// strictest C99 (`-O1 -Wall -Wextra -Wpedantic -Werror -c`): the object
/// code is built, not only the syntax checked, so that warnings only the
/// optimizer's analyses raise are caught too.
fn strict_gcc(name: &str, files: &[(&str, String)]) -> Result<(), String> {
    static DIRS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = DIRS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("sinew-fuzz-{}-{k}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (ext, text) in files {
        std::fs::write(dir.join(format!("{name}.{ext}")), text).unwrap();
    }
    let out = std::process::Command::new("gcc")
        .args([
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            "-Werror",
            "-O1",
            "-c",
            "-o",
        ])
        .arg(dir.join(format!("{name}.o")))
        .arg(dir.join(format!("{name}.c")))
        .output()
        .expect("gcc runs");
    let _ = std::fs::remove_dir_all(&dir);
    if out.status.success() {
        Ok(())
    } else {
        Err(String::from_utf8_lossy(&out.stderr).into_owned())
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
    let Some(f0) = rhs(&x) else {
        return 0;
    };
    // The rounding noise of each component of the rhs at x, from the DAG's
    // bounds on M, f and ż (through M⁻¹ for q̈): where differences at h
    // cannot resolve it (sin(q + 2⁶⁴) moves in steps of 2¹²) they say
    // nothing.
    let n = m.nq();
    let mut roots = m.mass_matrix.clone();
    roots.extend(&m.forcing);
    roots.extend(&m.state_rates);
    let inputs = Inputs {
        params: &params,
        q: &x[..n],
        qd: &x[n..2 * n],
        qdd: &[],
        z: &x[2 * n..],
        u: &u,
    };
    let Ok(b) = bounded_values(&m.arena, &roots, &inputs) else {
        return 0; // the DAG is wrong here: the comparisons of the DAG report it
    };
    let mm = nalgebra::DMatrix::from_fn(n, n, |i, j| b[i * n + j].0);
    let Some(minv) = mm.try_inverse() else {
        return 0;
    };
    let mut noise = vec![0.0; nx];
    for i in 0..n {
        noise[n + i] = (0..n)
            .map(|j| {
                let ej = b[n * n + j].1
                    + (0..n)
                        .map(|l| b[j * n + l].1 * f0[n + l].abs())
                        .sum::<f64>();
                minv[(i, j)].abs() * ej
            })
            .sum();
    }
    for (i, v) in b[n * n + n..].iter().enumerate() {
        noise[2 * n + i] = v.1;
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
        // Central differences, and the gap between the forward and the
        // backward ones, |f(x+h) − 2f(x) + f(x−h)|/h: h·|f''| where the rhs
        // is smooth, the jump of the slope at a kink (|ṡ| at ṡ = 0, where
        // the central difference is 0 at every h and the exact derivative
        // takes a side).
        type Col = (Vec<f64>, Vec<f64>);
        let col = |h: f64, rhs: &mut dyn FnMut(&[f64]) -> Option<Vec<f64>>| -> Option<Col> {
            let (mut a, mut b) = (x.clone(), x.clone());
            a[k] += h;
            b[k] -= h;
            let (fa, fb) = (rhs(&a)?, rhs(&b)?);
            Some((
                (0..nx).map(|i| (fa[i] - fb[i]) / (2.0 * h)).collect(),
                (0..nx)
                    .map(|i| (fa[i] - 2.0 * f0[i] + fb[i]).abs() / h)
                    .collect(),
            ))
        };
        let h = 1e-5 * x[k].abs().max(1.0);
        if h > 1e-2 {
            continue; // a step that long aliases anything periodic in x[k]
        }
        let (Some((c1, g1)), Some((c2, g2))) = (col(h, &mut rhs), col(h / 2.0, &mut rhs)) else {
            continue;
        };
        for i in 0..nx {
            let scale = c2[i].abs().max(1.0);
            if (c1[i] - c2[i]).abs() > 1e-6 * scale {
                continue; // not smooth here
            }
            // A gap that does not halve with h is a kink.
            let floor = 1e3 * f64::EPSILON * f0[i].abs() / h;
            if g2[i] > 0.6 * g1[i] + 1e-7 * scale + floor {
                continue;
            }
            if noise[i].is_nan() || noise[i] / h > 1e-6 * scale {
                continue; // differences at h cannot see the rhs move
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

#[test]
fn the_fuzzers_dag_check_compares_the_unmutated_models() {
    // Not vacuous: at the four states `downstream` uses, nearly every value
    // of M, f, the energy and the outputs of each seed model is compared
    // (finite in both and within the tolerance).
    for src in [SEED, PENDULUM, SINK, TREE, ELBOW] {
        let m = sinew_codegen::lang::parse_model(src, "fuzz.rs").unwrap();
        let p = sinew_codegen::optimize::Program::build(&m);
        let t = dag_matches_tape_at_a_few_states(&m, &p, src);
        let all = 4 * (m.nq() * m.nq() + m.nq() + 1 + m.outputs.len());
        assert!(t.agreed + t.widened >= all * 3 / 4, "{t:?} of {all}\n{src}");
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

// ---------------------------------------------------------------------------
// The DAG against the tape.
//
// The reference is the DAG as `Model::evaluator()` computes it: every node in
// id order, sums and products in their canonical operand order. The tape (the
// generated code, operation for operation) computes the optimized program:
// common factors pulled out of sums, integer powers as multiplication chains,
// shared reciprocals, parameter-only parts hoisted into `prepare`. Those
// rewrites reassociate and refactor, so the two round differently.
//
// The tolerance is |tape − dag| ≤ 1e-9·max(1, |dag|) + 8·err, where err is a
// first-order running bound on the rounding error of the DAG's own
// evaluation (below). For a well-conditioned value err is a few ulps and the
// 1e-9 term dominates: a reassociated sum or product of up to ~30 terms, or a
// power chain, moves a result by at most ~1e-13 relative, so 1e-9 leaves four
// decades of room for compounding through deep expressions while still
// catching any wrong rewrite (a dropped term, a wrong sign, a factor taken
// out twice is an O(1) change). Where the DAG itself cancels (Σ|terms| ≫ |Σ|)
// or sits close to a singularity, no evaluation order can promise 1e-9, and
// the bound (computed from the DAG alone, never from the tape) widens the
// tolerance by what floating point cannot determine there.
//
// "Both fail" means both are non-finite. A value counts as *undetermined*,
// and is not compared, only where floating point cannot decide it whichever
// way it is evaluated, i.e. within the tape's allowance (8×) of the DAG's
// rounding error: an argument that close to a domain boundary or a pole (√,
// ln, asin/acos, tan, a fractional power of ≈0 or of a negative base with an
// inexact exponent, x⁻ⁿ at x ≈ 0), a piecewise condition that close to 0
// whose branches differ, atan2 on its branch cut with a computed zero (whose
// sign rewrites may flip), a value within its error of overflow, partial
// sums or products that overflow in some order, and an infinity absorbed
// into a finite value (exp(−1/q²), atan(1/q)), whose sign or presence
// depends on the order of evaluation. A piecewise branch not taken is not a
// failure at all: the DAG, like the tape, computes it and discards it.
//
// One-sided failures: the tape failing where the DAG is finite (and
// determined) always fails the test. The DAG failing where the tape is
// finite is counted (`tape_only`) and allowed: the rewrites cancel x·x⁻¹
// and combine x^a·x^b exactly as the engine's own products do, so the
// program may be defined where the DAG as built is not (ln(√x·y)' has √x
// above and below). That the DAG itself is right is checked on the side:
// every power it evaluates is compared with `powf`.
// ---------------------------------------------------------------------------

use sinew_codegen::expr::{Arena, Evaluator, ExprId, Func, Inputs, Node, Symbol};
use sinew_codegen::optimize::tape::{Registers, Tape};
use sinew_codegen::optimize::{CODE_NON_FINITE, Kind};

/// Relative tolerance between the DAG and the tape (see above).
const REL: f64 = 1e-9;
/// How many of the DAG's own error bounds the tape may differ by.
const BOUNDS: f64 = 8.0;
/// The unit roundoff and the spacing of subnormals.
const U: f64 = f64::EPSILON / 2.0;
const ETA: f64 = 5e-324;

/// How the values of the comparisons went.
#[derive(Clone, Copy, Debug, Default)]
struct Tally {
    /// Finite in both, within 1e-9·max(1, |v|).
    agreed: usize,
    /// Finite in both, within the tolerance only thanks to the DAG's bound.
    widened: usize,
    /// Non-finite in both.
    both_failed: usize,
    /// Non-finite in the DAG only: a factor cancelled by the rewrites.
    tape_only: usize,
    /// Not decided by floating point; not compared.
    undetermined: usize,
    /// States at which `ModelEvaluator` returned an error (the values were
    /// then taken from the same DAG through `Evaluator`).
    evaluator_errors: usize,
    /// Random models the language rejected with a diagnostic.
    rejected: usize,
    models: usize,
    /// The deepest random expression, and the most terms of a sum or
    /// factors of a product in one.
    deepest: usize,
    widest: usize,
}

impl Tally {
    fn add(&mut self, o: Tally) {
        self.agreed += o.agreed;
        self.widened += o.widened;
        self.both_failed += o.both_failed;
        self.tape_only += o.tape_only;
        self.undetermined += o.undetermined;
        self.evaluator_errors += o.evaluator_errors;
        self.rejected += o.rejected;
        self.models += o.models;
        self.deepest = self.deepest.max(o.deepest);
        self.widest = self.widest.max(o.widest);
    }
}

/// The DAG's values of `roots`, each with a first-order bound on the
/// rounding error of computing it in that form: infinite where the value is
/// undetermined (see above), 0 for a non-finite value that is certain (a
/// pole hit exactly, a clear overflow, a domain error away from the
/// boundary). The values are the evaluator's bit for bit (checked by the
/// caller). An error where the DAG's evaluator itself computes a power
/// wrongly (against `powf`).
fn bounded_values(
    arena: &Arena,
    roots: &[ExprId],
    inputs: &Inputs<'_>,
) -> Result<Vec<(f64, f64)>, String> {
    let order = arena.reachable(roots);
    let mut slot = std::collections::HashMap::with_capacity(order.len());
    let mut vals: Vec<(f64, f64)> = Vec::with_capacity(order.len());
    let get = |xs: &[f64], i: u32| xs.get(i as usize).copied().unwrap_or(f64::NAN);
    let inf = f64::INFINITY;
    let log2_max = f64::MAX.log2();
    for (i, &id) in order.iter().enumerate() {
        slot.insert(id, i);
        let ops: Vec<(f64, f64)> = arena.operands(id).iter().map(|o| vals[slot[o]]).collect();
        // A zero whose sign a rewrite may flip: anything computed.
        let computed =
            |e: ExprId| !matches!(arena.node(e), Node::Sym(_) | Node::Rat(_) | Node::Float(_));
        let node = arena.node(id);
        // The value, its rounding bound while finite, whether floating point
        // leaves it undetermined, and (for a non-finite value from finite
        // operands) whether it only just overflowed.
        let (v, e, undetermined, just_overflowed) = match node {
            Node::Rat(r) => {
                let x = r.to_f64();
                // Exact when the denominator is a power of two.
                let exact = r.denom().count_ones() == 1 && r.numer().unsigned_abs() <= 1 << 53;
                (x, if exact { 0.0 } else { U * x.abs() }, false, false)
            }
            Node::Float(b) => (f64::from_bits(*b), 0.0, false, false),
            Node::Sym(s) => {
                let x = match *s {
                    Symbol::Param(j) => get(inputs.params, j),
                    Symbol::Coord(j) => get(inputs.q, j),
                    Symbol::Speed(j) => get(inputs.qd, j),
                    Symbol::Accel(j) => get(inputs.qdd, j),
                    Symbol::State(j) => get(inputs.z, j),
                    Symbol::Input(j) => get(inputs.u, j),
                };
                (x, 0.0, false, false)
            }
            Node::Add(_) => {
                let v: f64 = ops.iter().map(|o| o.0).sum();
                let mag: f64 = ops.iter().map(|o| o.0.abs()).sum();
                // Any order of the n − 1 additions errs by at most this (two
                // terms: once, correctly rounded); a sum whose terms together
                // overflow is left to the order.
                let rounding = if ops.len() == 2 {
                    U * v.abs()
                } else {
                    (ops.len() - 1) as f64 * (U * mag + ETA)
                };
                let e = ops.iter().map(|o| o.1).sum::<f64>() + rounding;
                // The exact sum, scaled out of overflow.
                let scale = 2f64.powi(-16);
                let scaled: f64 = ops.iter().map(|o| o.0 * scale).sum();
                let just = scaled.abs() - e * scale <= f64::MAX * scale * (1.0 + 1e-9);
                (v, e, mag.is_infinite(), just)
            }
            Node::Mul(_) => {
                let v: f64 = ops.iter().map(|o| o.0).product();
                let n = ops.len();
                let mut e = 0.0;
                let mut rel = n as f64 * U;
                for k in 0..n {
                    if ops[k].1 > 0.0 {
                        let others: f64 =
                            (0..n).filter(|&j| j != k).map(|j| ops[j].0.abs()).product();
                        e += ops[k].1 * others;
                        rel += ops[k].1 / ops[k].0.abs();
                    }
                }
                // Second order too: Π(|x| + e) − Π|x|.
                let wide: f64 = ops.iter().map(|o| o.0.abs() + o.1).product();
                e = e.max(wide - v.abs());
                // Partial products in another order: the large factors
                // together may overflow, the small ones underflow.
                let big: f64 = ops.iter().map(|o| o.0.abs().max(1.0)).product();
                e += (n - 1) as f64 * (U * v.abs() + ETA * big);
                let log2: f64 = ops.iter().map(|o| o.0.abs().log2()).sum();
                let just = log2 <= log2_max + 2.0 * rel / std::f64::consts::LN_2 + 1e-9;
                (v, e, big.is_infinite(), just)
            }
            Node::Pow(_, x) => {
                let ((a, ea), (y, ey)) = (ops[0], ops[1]);
                let v = sinew_codegen::expr::pow(a, y);
                // The evaluator's shortcuts (powi, √) against powf.
                let want = a.powf(y);
                // (x⁻ⁿ as 1/xⁿ loses what falls below the normal range.)
                let tol = 1e-9 * want.abs() + f64::MIN_POSITIVE;
                if a.is_finite()
                    && y.is_finite()
                    && (want.is_nan() != v.is_nan()
                        || want.is_finite() && !(v.is_infinite() || (v - want).abs() <= tol))
                {
                    return Err(format!(
                        "the DAG's evaluator computes {a:e}^{y:e} as {v:e}; powf gives {want:e}"
                    ));
                }
                let mut e = 0.0;
                let mut rel = 0.0;
                if ea > 0.0 {
                    e += if a != 0.0 {
                        (y * v / a).abs() * ea
                    } else if y >= 1.0 {
                        0.0
                    } else {
                        inf
                    };
                    rel += (y / a).abs() * ea;
                }
                if ey > 0.0 && v != 0.0 {
                    e += (v * a.abs().ln()).abs() * ey;
                    rel += a.abs().ln().abs() * ey;
                }
                let whole = y == y.trunc();
                let steps = if whole || (2.0 * y).fract() == 0.0 {
                    y.abs().min(1e3) + 3.0
                } else {
                    4.0
                };
                // The corners, where the errors are not small (and a NaN
                // within the tape's allowance: a domain boundary inside).
                let mut corner_nan = false;
                for (da, dy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
                    let w = sinew_codegen::expr::pow(a + da * ea, y + dy * ey);
                    if w.is_finite() && v.is_finite() {
                        e = e.max((w - v).abs());
                    }
                    let far = sinew_codegen::expr::pow(a + da * BOUNDS * ea, y + dy * BOUNDS * ey);
                    corner_nan |= far.is_nan() != v.is_nan();
                }
                e += steps * (U * v.abs() + ETA);
                rel += steps * U;
                let exact_int = whole && arena.as_num(*x).is_some();
                let near_zero = ea > 0.0 && a.abs() <= BOUNDS * ea;
                // A base within its error of 0 under anything but a constant
                // integer power (√ of ±ε, a pole), a negative base under an
                // inexact exponent (a whole or a fractional power?), 0^±ε.
                let undetermined = corner_nan
                    || (!exact_int && near_zero)
                    || (near_zero && y < 0.0)
                    || (a < 0.0 && ey > 0.0)
                    || (a == 0.0 && ey > 0.0 && y.abs() <= ey);
                let just = a != 0.0
                    && y * a.abs().log2() <= log2_max + 2.0 * rel / std::f64::consts::LN_2 + 1e-9;
                (v, e, undetermined, just)
            }
            Node::Func(f, _) => {
                let (a, ea) = ops[0];
                let v = f.apply(a);
                let slope = match f {
                    Func::Sin => a.cos().abs(),
                    Func::Cos => a.sin().abs(),
                    Func::Tan => 1.0 + v * v,
                    Func::Asin | Func::Acos => 1.0 / (1.0 - a * a).sqrt(),
                    Func::Atan => 1.0 / (1.0 + a * a),
                    Func::Exp => v.abs(),
                    Func::Ln => 1.0 / a.abs(),
                    Func::Abs => 1.0,
                    Func::Sinh => a.cosh(),
                    Func::Cosh => a.sinh().abs(),
                    Func::Tanh => 1.0 - v * v,
                    // Flat between its jumps; the ends below see a jump.
                    Func::Floor => 0.0,
                };
                let mut e = if ea > 0.0 { slope * ea } else { 0.0 };
                // The ends of the argument's interval, where its error is not
                // small (a NaN at one: the domain's boundary is inside).
                for w in [f.apply(a - ea), f.apply(a + ea)] {
                    if w.is_finite() && v.is_finite() {
                        e = e.max((w - v).abs());
                    }
                }
                // Within the tape's allowance of the argument's error.
                let wide = BOUNDS * ea;
                let crosses = [f.apply(a - wide), f.apply(a + wide)]
                    .iter()
                    .any(|w| w.is_nan() != v.is_nan())
                    || match f {
                        // Periodic: the ends do not bound the middle.
                        Func::Sin | Func::Cos => wide >= 0.5,
                        // A pole inside.
                        Func::Tan => {
                            wide >= 0.5 || (a - wide).cos().signum() != (a + wide).cos().signum()
                        }
                        _ => false,
                    };
                if *f != Func::Abs {
                    // libm within an ulp, the sin/cos kernel within 2 of it.
                    e += 4.0 * U * v.abs() + ETA;
                }
                let boundary = match f {
                    Func::Asin | Func::Acos => (a.abs() - 1.0).abs() <= wide,
                    Func::Ln => a.abs() <= wide,
                    _ => false,
                };
                let ln_max = f64::MAX.ln();
                let just = match f {
                    Func::Exp => a <= ln_max + 2.0 * ea + 1e-9,
                    Func::Sinh | Func::Cosh => a.abs() <= ln_max + 1.0 + 2.0 * ea,
                    _ => false,
                };
                (v, e, ea > 0.0 && (boundary || crosses), just)
            }
            Node::Atan2(y_id, _) => {
                let ((y, ey), (x, ex)) = (ops[0], ops[1]);
                // The generated code's atan2 (trig/atan2.rs), as the evaluator's.
                let v = sinew_codegen::trig::atan2(y, x);
                let r = x.hypot(y);
                let mut e = if ey > 0.0 || ex > 0.0 {
                    (x.abs() * ey + y.abs() * ex) / (r * r)
                } else {
                    0.0
                };
                for dy in [-ey, ey] {
                    for dx in [-ex, ex] {
                        let w = sinew_codegen::trig::atan2(y + dy, x + dx);
                        if w.is_finite() && v.is_finite() {
                            e = e.max((w - v).abs());
                        }
                    }
                }
                e += 4.0 * U * v.abs() + ETA;
                // The branch cut, x ≤ 0 at y = ±0.
                let on_cut = x <= BOUNDS * ex
                    && (y.abs() <= BOUNDS * ey && ey > 0.0 || y == 0.0 && computed(*y_id));
                (v, e, on_cut, false)
            }
            Node::Select(..) => {
                let ((c, ec), (a, ea), (b, eb)) = (ops[0], ops[1], ops[2]);
                let (v, e) = if c > 0.0 { (a, ea) } else { (b, eb) };
                // A condition that is ±∞ (a sign a rewrite may flip), or
                // within the tape's allowance of its error of 0, with
                // branches that differ.
                let unsure =
                    ec.is_infinite() || c.is_infinite() || ec > 0.0 && c.abs() <= BOUNDS * ec;
                if unsure && a.is_finite() && b.is_finite() && ea.max(eb).is_finite() {
                    (v, ea.max(eb) + (a - b).abs(), false, false)
                } else {
                    (v, e, unsure || e.is_infinite(), false)
                }
            }
            Node::Group(_) => (ops[0].0, ops[0].1, ops[0].1.is_infinite(), false),
            Node::Undefined => (f64::NAN, 0.0, false, false),
        };
        let select = matches!(node, Node::Select(..));
        // An operand the DAG cannot determine leaves this undetermined too
        // (a piecewise decides for itself which of its operands matter).
        let undetermined = undetermined || !select && ops.iter().any(|o| o.1.is_infinite());
        let e = if undetermined || v.is_finite() && e.is_nan() {
            inf
        } else if v.is_finite() {
            // An infinity absorbed into a finite value; a value within its
            // error of overflow.
            let absorbed = !select && ops.iter().any(|o| !o.0.is_finite());
            if absorbed || v.abs() + e > f64::MAX {
                inf
            } else {
                e
            }
        } else if select {
            e
        } else if ops.iter().any(|o| o.1.is_infinite()) {
            inf
        } else if ops.iter().all(|o| o.0.is_finite())
            && (v.is_infinite() && just_overflowed
                || v.is_nan() && matches!(node, Node::Add(_) | Node::Mul(_)))
        {
            // Only just overflowed; or ∞ − ∞, 0·∞ in partial sums and
            // products, which another order need not meet.
            inf
        } else {
            // Certain: a pole hit exactly, a clear overflow, a domain
            // error, or a non-finite operand that is itself certain.
            0.0
        };
        vals.push((v, e));
    }
    Ok(roots.iter().map(|r| vals[slot[r]]).collect())
}

/// A function of the tape at a state: its slots, which it fills before it
/// checks that they are finite (so a non-finite slot leaves the others
/// readable); all NaN on any other error.
fn tape_slots(tape: &Tape, kind: Kind, x: &[f64], u: &[f64], c: &[f64]) -> Vec<f64> {
    let mut out = vec![f64::NAN; tape.n_out(kind)];
    let mut regs = Registers::default();
    match tape.run_state(kind, x, u, c, &[], &mut out, &mut regs) {
        Ok(()) | Err(CODE_NON_FINITE) => out,
        Err(_) => vec![f64::NAN; out.len()],
    }
}

/// Compares M, f, the energy and the outputs of `m` by the DAG and by the
/// tape of `p` at one state, adding to `tally`; a description of the first
/// disagreement otherwise.
#[allow(clippy::too_many_arguments)]
fn compare_dag_and_tape(
    m: &sinew_codegen::Model,
    ev: &sinew_codegen::model::ModelEvaluator,
    tape: &Tape,
    params: &[f64],
    q: &[f64],
    qd: &[f64],
    src: &str,
    tally: &mut Tally,
) -> Result<(), String> {
    let n = m.nq();
    let (z, u) = (m.initial_states(), m.default_inputs());
    let mut c = vec![0.0; tape.nc];
    if tape
        .run(
            Kind::Prepare,
            &[],
            &[],
            &[],
            params,
            &mut c,
            &mut Registers::default(),
        )
        .is_err()
    {
        return Ok(());
    }
    let mut roots = m.mass_matrix.clone();
    roots.extend(&m.forcing);
    roots.extend([m.kinetic_energy, m.potential_energy]);
    roots.extend(m.outputs.iter().map(|o| o.expr));
    let inputs = Inputs {
        params,
        q,
        qd,
        qdd: &[],
        z: &z,
        u: &u,
    };
    // The DAG: the model's evaluator, or where it refuses (a non-finite M or
    // f, a singular M, a violated constraint) the same DAG through
    // `Evaluator`, so that the other values are still compared.
    let dag: Vec<f64> = match ev.evaluate_with(params, q, qd, &z, &u) {
        Ok(e) => {
            let mut v = e.mass_matrix;
            v.extend(e.forcing);
            v.extend([e.kinetic_energy, e.potential_energy]);
            v.extend(e.outputs);
            v
        }
        Err(_) => {
            tally.evaluator_errors += 1;
            Evaluator::new(&m.arena, &roots).eval(&inputs)
        }
    };
    let bounded = bounded_values(&m.arena, &roots, &inputs)
        .map_err(|e| format!("at params {params:?}, q {q:?}, qd {qd:?}: {e}\n{src}"))?;
    for (k, (d, (b, _))) in dag.iter().zip(&bounded).enumerate() {
        assert!(
            d == b || d.is_nan() && b.is_nan(),
            "the test's copy of the DAG evaluator gives {b} for root {k}, the evaluator {d}\n{src}"
        );
    }
    let x: Vec<f64> = q.iter().chain(qd).chain(&z).copied().collect();
    let mut tape_values = tape_slots(tape, Kind::MassMatrix, &x, &u, &c);
    tape_values.extend(tape_slots(tape, Kind::Forcing, &x, &u, &c));
    let energy = tape_slots(tape, Kind::Energy, &x, &u, &c)[0];
    let outputs = tape_slots(tape, Kind::Outputs, &x, &u, &c);
    // The energy is one root T + V of the program.
    let (t, v) = (bounded[n * n + n], bounded[n * n + n + 1]);
    let mut pairs: Vec<(String, f64, f64, f64)> = Vec::new();
    for (k, &tv) in tape_values.iter().enumerate() {
        let what = if k < n * n {
            format!("M[{}][{}]", k / n, k % n)
        } else {
            format!("f[{}]", k - n * n)
        };
        pairs.push((what, dag[k], bounded[k].1, tv));
    }
    let tv_sum = t.0 + v.0;
    pairs.push(("T + V".into(), tv_sum, t.1 + v.1 + U * tv_sum.abs(), energy));
    for (i, o) in m.outputs.iter().enumerate() {
        let k = n * n + n + 2 + i;
        pairs.push((
            format!("output {}", o.name),
            dag[k],
            bounded[k].1,
            outputs[i],
        ));
    }
    for (what, d, e, t) in pairs {
        let at = || {
            format!(
                "{what} at params {params:?}, q {q:?}, qd {qd:?}: the DAG gives {d:e} (rounding bound {e:e}), the tape {t:e}\n{src}"
            )
        };
        if !e.is_finite() {
            tally.undetermined += 1;
        } else if !d.is_finite() {
            if t.is_finite() {
                // The rewrites cancel x·x⁻¹ and combine x^a·x^b as the
                // engine's own products do (ln(√x·y)' has √x above and
                // below): the program may be defined where the DAG, as
                // built, is not. (The other way round is a failure.)
                tally.tape_only += 1;
            } else {
                tally.both_failed += 1;
            }
        } else if !t.is_finite() {
            return Err(format!("the tape fails where the DAG is finite: {}", at()));
        } else if (t - d).abs() <= REL * d.abs().max(1.0) {
            tally.agreed += 1;
        } else if (t - d).abs() <= REL * d.abs().max(1.0) + BOUNDS * e {
            tally.widened += 1;
        } else {
            return Err(format!("the tape and the DAG disagree: {}", at()));
        }
    }
    Ok(())
}

/// For [`downstream`]: a mutated model that derived, by the DAG and by the
/// tape at its initial state, at the zero state and at two states off it.
fn dag_matches_tape_at_a_few_states(
    m: &sinew_codegen::Model,
    p: &sinew_codegen::optimize::Program,
    src: &str,
) -> Tally {
    let tape = Tape::new(p);
    let ev = m.evaluator();
    let params = m.default_params();
    let q0: Vec<f64> = m.coordinates.iter().map(|c| c.initial_value).collect();
    let qd0: Vec<f64> = m.coordinates.iter().map(|c| c.initial_speed).collect();
    let zeros = vec![0.0; m.nq()];
    let off = |x: &[f64], d: f64| -> Vec<f64> {
        x.iter()
            .enumerate()
            .map(|(i, v)| v + d * (1.0 + 0.37 * i as f64))
            .collect()
    };
    let mut tally = Tally::default();
    for (q, qd) in [
        (q0.clone(), qd0.clone()),
        (zeros.clone(), zeros.clone()),
        (off(&q0, 0.31), off(&qd0, -0.7)),
        (off(&q0, -0.83), off(&qd0, 1.1)),
    ] {
        if let Err(e) = compare_dag_and_tape(m, &ev, &tape, &params, &q, &qd, src, &mut tally) {
            panic!("{e}");
        }
    }
    tally
}

// ---------------------------------------------------------------------------
// Random expressions.
// ---------------------------------------------------------------------------

/// A leaf of a random expression: a coordinate, a speed, the parameter, a
/// difference with a zero on a line the test evaluates at, or a literal
/// (edge literals included: i64's extremes, 1e308, subnormals, −0.0).
#[derive(Clone, Copy, Debug)]
enum Leaf {
    Q,
    S,
    K,
    Qd,
    Sd,
    /// q − s, zero at q = s.
    QmS,
    /// q + s.
    QpS,
    /// 1 − q.
    OneMQ,
    /// s + 1.
    SP1,
    /// k − 1.5, zero at the parameter's default.
    KmK0,
    Lit(&'static str, f64),
}

const K0: f64 = 1.5;

const COMMON_LITERALS: &[(&str, f64)] = &[
    ("0", 0.0),
    ("1", 1.0),
    ("2", 2.0),
    ("3", 3.0),
    ("0.5", 0.5),
    ("2.5", 2.5),
    ("0.1", 0.1),
    ("(-1)", -1.0),
    ("(-0.5)", -0.5),
    ("PI", std::f64::consts::PI),
    ("(1 / 3)", 1.0 / 3.0),
];

const EDGE_LITERALS: &[(&str, f64)] = &[
    ("(-0.0)", -0.0),
    ("1e-8", 1e-8),
    ("1e-15", 1e-15),
    ("1e308", 1e308),
    ("1e-300", 1e-300),
    ("5e-324", 5e-324),
    ("1e-320", 1e-320),
    ("1e20", 1e20),
    ("9223372036854775807", 9223372036854775807.0),
    ("(-9223372036854775807 - 1)", -9223372036854775808.0),
    ("18446744073709551616", 18446744073709551616.0),
    ("0.30000000000000004", 0.30000000000000004),
];

const FUNCTIONS: &[&str] = &[
    "sin", "cos", "tan", "exp", "ln", "log", "abs", "sqrt", "asin", "acos", "atan", "sinh", "cosh",
    "tanh",
];

const COMPARISONS: &[&str] = &[">", "<", ">=", "<="];

/// A random scalar expression of the model language.
#[derive(Clone, Debug)]
enum Ex {
    Leaf(Leaf),
    Neg(Box<Ex>),
    /// ± terms.
    Sum(Vec<(bool, Ex)>),
    Prod(Vec<Ex>),
    Div(Box<Ex>, Box<Ex>),
    Powi(Box<Ex>, i32),
    Powf(Box<Ex>, Box<Ex>),
    /// A function, called as `f(x)` or as the method `x.f()`.
    Call(&'static str, bool, Box<Ex>),
    /// `atan2(y, x)` or `y.atan2(x)`.
    Atan2(bool, Box<Ex>, Box<Ex>),
    /// `piecewise(a <cmp> b, c, d)`.
    Piecewise(&'static str, Box<[Ex; 4]>),
}

/// The names a random model gives its coordinates and its parameter:
/// keywords (raw), C's type names and the generated code's own argument
/// names among them.
const NAMES: &[[&str; 3]] = &[
    ["q", "s", "k"],
    ["r#match", "r#type", "r#fn"],
    ["double", "int", "float"],
    ["x", "c", "p"],
    ["out", "t", "u"],
    ["theta", "r#loop", "m"],
    ["q_1", "Q", "const_"],
];

/// The values of the leaves at one point.
#[derive(Clone, Copy, Debug)]
struct Env {
    q: f64,
    s: f64,
    k: f64,
    qd: f64,
    sd: f64,
}

impl Ex {
    fn render(&self, names: &[&str; 3], out: &mut String) {
        let [q, s, k] = names;
        match self {
            Ex::Leaf(l) => match l {
                Leaf::Q => out.push_str(q),
                Leaf::S => out.push_str(s),
                Leaf::K => out.push_str(k),
                Leaf::Qd => *out += &format!("{q}.dt()"),
                Leaf::Sd => *out += &format!("{s}.dt()"),
                Leaf::QmS => *out += &format!("({q} - {s})"),
                Leaf::QpS => *out += &format!("({q} + {s})"),
                Leaf::OneMQ => *out += &format!("(1 - {q})"),
                Leaf::SP1 => *out += &format!("({s} + 1)"),
                Leaf::KmK0 => *out += &format!("({k} - {K0})"),
                Leaf::Lit(text, _) => out.push_str(text),
            },
            Ex::Neg(a) => {
                out.push_str("(-");
                a.render(names, out);
                out.push(')');
            }
            Ex::Sum(ts) => {
                out.push('(');
                for (i, (minus, t)) in ts.iter().enumerate() {
                    match (i, minus) {
                        (0, true) => out.push('-'),
                        (0, false) => {}
                        (_, true) => out.push_str(" - "),
                        (_, false) => out.push_str(" + "),
                    }
                    t.render(names, out);
                }
                out.push(')');
            }
            Ex::Prod(fs) => {
                out.push('(');
                for (i, f) in fs.iter().enumerate() {
                    if i > 0 {
                        out.push_str(" * ");
                    }
                    f.render(names, out);
                }
                out.push(')');
            }
            Ex::Div(a, b) => {
                out.push('(');
                a.render(names, out);
                out.push_str(" / ");
                b.render(names, out);
                out.push(')');
            }
            Ex::Powi(a, n) => {
                a.receiver(names, out);
                *out += &format!(".powi({n})");
            }
            Ex::Powf(a, b) => {
                a.receiver(names, out);
                out.push_str(".powf(");
                b.render(names, out);
                out.push(')');
            }
            Ex::Call(f, method, a) => {
                if *method {
                    a.receiver(names, out);
                    *out += &format!(".{f}()");
                } else {
                    *out += &format!("{f}(");
                    a.render(names, out);
                    out.push(')');
                }
            }
            Ex::Atan2(method, y, x) => {
                if *method {
                    y.receiver(names, out);
                    out.push_str(".atan2(");
                } else {
                    out.push_str("atan2(");
                    y.render(names, out);
                    out.push_str(", ");
                }
                x.render(names, out);
                out.push(')');
            }
            Ex::Piecewise(cmp, xs) => {
                let [a, b, c, d] = &**xs;
                out.push_str("piecewise(");
                a.render(names, out);
                *out += &format!(" {cmp} ");
                b.render(names, out);
                out.push_str(", ");
                c.render(names, out);
                out.push_str(", ");
                d.render(names, out);
                out.push(')');
            }
        }
    }

    /// Renders as the receiver of a method call: a literal in parentheses
    /// (`2.sqrt()` is not Rust), anything else as it renders.
    fn receiver(&self, names: &[&str; 3], out: &mut String) {
        if let Ex::Leaf(Leaf::Lit(text, _)) = self {
            *out += &format!("({text})");
        } else {
            self.render(names, out);
        }
    }

    /// The value in plain f64 arithmetic (to find zeros; the DAG is the
    /// reference the test compares with).
    fn eval(&self, v: &Env) -> f64 {
        match self {
            Ex::Leaf(l) => match l {
                Leaf::Q => v.q,
                Leaf::S => v.s,
                Leaf::K => v.k,
                Leaf::Qd => v.qd,
                Leaf::Sd => v.sd,
                Leaf::QmS => v.q - v.s,
                Leaf::QpS => v.q + v.s,
                Leaf::OneMQ => 1.0 - v.q,
                Leaf::SP1 => v.s + 1.0,
                Leaf::KmK0 => v.k - K0,
                Leaf::Lit(_, x) => *x,
            },
            Ex::Neg(a) => -a.eval(v),
            Ex::Sum(ts) => ts
                .iter()
                .map(|(m, t)| if *m { -t.eval(v) } else { t.eval(v) })
                .sum(),
            Ex::Prod(fs) => fs.iter().map(|f| f.eval(v)).product(),
            Ex::Div(a, b) => a.eval(v) / b.eval(v),
            Ex::Powi(a, n) => a.eval(v).powi(*n),
            Ex::Powf(a, b) => a.eval(v).powf(b.eval(v)),
            Ex::Call(f, _, a) => {
                let x = a.eval(v);
                match *f {
                    "sin" => x.sin(),
                    "cos" => x.cos(),
                    "tan" => x.tan(),
                    "exp" => x.exp(),
                    "ln" | "log" => x.ln(),
                    "abs" => x.abs(),
                    "sqrt" => x.sqrt(),
                    "asin" => x.asin(),
                    "acos" => x.acos(),
                    "atan" => x.atan(),
                    "sinh" => x.sinh(),
                    "cosh" => x.cosh(),
                    _ => x.tanh(),
                }
            }
            Ex::Atan2(_, y, x) => y.eval(v).atan2(x.eval(v)),
            Ex::Piecewise(cmp, xs) => {
                let (a, b) = (xs[0].eval(v), xs[1].eval(v));
                let holds = match *cmp {
                    ">" => a - b > 0.0,
                    "<" => b - a > 0.0,
                    // At equality, and where the difference is NaN.
                    ">=" => b - a <= 0.0 || (b - a).is_nan(),
                    _ => a - b <= 0.0 || (a - b).is_nan(),
                };
                if holds { xs[2].eval(v) } else { xs[3].eval(v) }
            }
        }
    }

    /// Every subexpression, this one included.
    fn subexpressions<'a>(&'a self, out: &mut Vec<&'a Ex>) {
        out.push(self);
        match self {
            Ex::Leaf(_) => {}
            Ex::Neg(a) | Ex::Powi(a, _) | Ex::Call(_, _, a) => a.subexpressions(out),
            Ex::Sum(ts) => ts.iter().for_each(|t| t.1.subexpressions(out)),
            Ex::Prod(fs) => fs.iter().for_each(|f| f.subexpressions(out)),
            Ex::Div(a, b) | Ex::Powf(a, b) | Ex::Atan2(_, a, b) => {
                a.subexpressions(out);
                b.subexpressions(out);
            }
            Ex::Piecewise(_, xs) => xs.iter().for_each(|x| x.subexpressions(out)),
        }
    }

    /// The most terms of a sum or factors of a product in it.
    fn width(&self) -> usize {
        let mut subs = Vec::new();
        self.subexpressions(&mut subs);
        subs.iter()
            .map(|x| match x {
                Ex::Sum(ts) => ts.len(),
                Ex::Prod(fs) => fs.len(),
                _ => 1,
            })
            .max()
            .unwrap_or(1)
    }

    fn depth(&self) -> usize {
        let mut subs = Vec::new();
        match self {
            Ex::Leaf(_) => return 1,
            Ex::Neg(a) | Ex::Powi(a, _) | Ex::Call(_, _, a) => subs.push(&**a),
            Ex::Sum(ts) => subs.extend(ts.iter().map(|t| &t.1)),
            Ex::Prod(fs) => subs.extend(fs),
            Ex::Div(a, b) | Ex::Powf(a, b) | Ex::Atan2(_, a, b) => subs.extend([&**a, &**b]),
            Ex::Piecewise(_, xs) => subs.extend(xs.iter()),
        }
        1 + subs.iter().map(|x| x.depth()).max().unwrap_or(0)
    }
}

fn leaf(speeds: bool) -> impl Strategy<Value = Leaf> {
    let vars: &'static [Leaf] = if speeds {
        &[
            Leaf::Q,
            Leaf::S,
            Leaf::K,
            Leaf::Qd,
            Leaf::Sd,
            Leaf::QmS,
            Leaf::QpS,
            Leaf::OneMQ,
            Leaf::SP1,
            Leaf::KmK0,
        ]
    } else {
        &[
            Leaf::Q,
            Leaf::S,
            Leaf::K,
            Leaf::QmS,
            Leaf::QpS,
            Leaf::OneMQ,
            Leaf::SP1,
            Leaf::KmK0,
        ]
    };
    prop_oneof![
        6 => prop::sample::select(vars),
        3 => prop::sample::select(COMMON_LITERALS).prop_map(|(t, x)| Leaf::Lit(t, x)),
        1 => prop::sample::select(EDGE_LITERALS).prop_map(|(t, x)| Leaf::Lit(t, x)),
    ]
}

/// Expression trees up to `depth` levels deep, of about `size` nodes.
fn tree(speeds: bool, depth: u32, size: u32) -> BoxedStrategy<Ex> {
    leaf(speeds)
        .prop_map(Ex::Leaf)
        .prop_recursive(depth, size, 4, |inner| {
            let b = || inner.clone().prop_map(Box::new);
            prop_oneof![
                3 => prop::collection::vec((any::<bool>(), inner.clone()), 2..6).prop_map(Ex::Sum),
                3 => prop::collection::vec(inner.clone(), 2..5).prop_map(Ex::Prod),
                1 => b().prop_map(Ex::Neg),
                2 => (b(), b()).prop_map(|(a, c)| Ex::Div(a, c)),
                2 => (b(), -4..=5i32).prop_map(|(a, n)| Ex::Powi(a, n)),
                1 => (b(), prop_oneof![
                    3 => prop::sample::select(&["0.5", "1.5", "(-0.5)", "2.5", "(1 / 3)", "0.7", "(-1.25)", "3"][..])
                        .prop_map(|t| Box::new(Ex::Leaf(Leaf::Lit(t, t.trim_matches(&['(', ')'][..]).parse().unwrap_or(1.0 / 3.0))))),
                    1 => b(),
                ]).prop_map(|(a, e)| Ex::Powf(a, e)),
                4 => (prop::sample::select(FUNCTIONS), any::<bool>(), b())
                    .prop_map(|(f, m, a)| Ex::Call(f, m, a)),
                1 => (any::<bool>(), b(), b()).prop_map(|(m, y, x)| Ex::Atan2(m, y, x)),
                1 => (prop::sample::select(COMPARISONS), [inner.clone(), inner.clone(), inner.clone(), inner.clone()])
                    .prop_map(|(c, xs)| Ex::Piecewise(c, Box::new(xs))),
            ]
        })
        .boxed()
}

/// One step of a deep chain, applied to what is below it.
#[derive(Clone, Debug)]
enum Step {
    Call(&'static str, bool),
    Add(Leaf),
    Mul(Leaf),
    Over(Leaf),
    Under(Leaf),
    Powi(i32),
    Neg,
}

fn chain(speeds: bool) -> impl Strategy<Value = Ex> {
    let step = prop_oneof![
        4 => (prop::sample::select(FUNCTIONS), any::<bool>()).prop_map(|(f, m)| Step::Call(f, m)),
        1 => leaf(speeds).prop_map(Step::Add),
        1 => leaf(speeds).prop_map(Step::Mul),
        1 => leaf(speeds).prop_map(Step::Over),
        1 => leaf(speeds).prop_map(Step::Under),
        1 => (-3..=4i32).prop_map(Step::Powi),
        1 => Just(Step::Neg),
    ];
    (prop::collection::vec(step, 5..=9), tree(speeds, 2, 4)).prop_map(|(steps, x)| {
        steps.into_iter().fold(x, |x, st| {
            let b = Box::new(x);
            match st {
                Step::Call(f, m) => Ex::Call(f, m, b),
                Step::Add(l) => Ex::Sum(vec![(false, *b), (false, Ex::Leaf(l))]),
                Step::Mul(l) => Ex::Prod(vec![*b, Ex::Leaf(l)]),
                Step::Over(l) => Ex::Div(b, Box::new(Ex::Leaf(l))),
                Step::Under(l) => Ex::Div(Box::new(Ex::Leaf(l)), b),
                Step::Powi(n) => Ex::Powi(b, n),
                Step::Neg => Ex::Neg(b),
            }
        })
    })
}

/// A random expression: a tree up to 8 levels deep, a wide sum or product
/// of up to 30 small trees, or a chain of 5–9 functions and operations.
fn expression(speeds: bool) -> BoxedStrategy<Ex> {
    let small = tree(speeds, 3, 6);
    prop_oneof![
        5 => tree(speeds, 8, 64),
        1 => prop::collection::vec((any::<bool>(), small.clone()), 8..=30).prop_map(Ex::Sum),
        1 => prop::collection::vec(small, 8..=30).prop_map(Ex::Prod),
        2 => chain(speeds),
    ]
    .boxed()
}

/// A random model around random expressions: `y` an output and a
/// generalized force, `v` an output and the potential energy (so M/f carry
/// its gradient) and, with `heavy`, part of the mass (M_qq = 1 + v²).
#[derive(Clone)]
struct RandomModel {
    y: Ex,
    v: Ex,
    heavy: bool,
    names: [&'static str; 3],
    /// Subexpressions (by index) whose zeros, in q or in s, the model is
    /// evaluated at.
    zeros: Vec<(prop::sample::Index, bool)>,
    /// Random points (q, s).
    random: Vec<(f64, f64)>,
}

fn random_model() -> impl Strategy<Value = RandomModel> {
    (
        expression(true),
        expression(false),
        any::<bool>(),
        prop::sample::select(NAMES),
        prop::collection::vec((any::<prop::sample::Index>(), any::<bool>()), 3),
        prop::collection::vec((-3.0..3.0f64, -3.0..3.0f64), 2),
    )
        .prop_map(|(y, v, heavy, names, zeros, random)| RandomModel {
            y,
            v,
            heavy,
            names,
            zeros,
            random,
        })
}

/// A failing case shows as its model's source and its points.
impl std::fmt::Debug for RandomModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "\n{}", self.source())?;
        for p in self.points() {
            writeln!(f, "  {p:?}")?;
        }
        Ok(())
    }
}

impl RandomModel {
    fn source(&self) -> String {
        let [q, s, k] = self.names;
        let (mut y, mut v) = (String::new(), String::new());
        self.y.render(&self.names, &mut y);
        self.v.render(&self.names, &mut v);
        let mass = if self.heavy {
            format!("(1 + {v}.powi(2))")
        } else {
            "1".into()
        };
        format!(
            "fn random_expression() {{
    let {q} = coordinate(0.3, 0.1);
    let {s} = coordinate(-0.2, 0.0);
    let {k} = parameter({K0});
    kinetic_energy({mass} * {q}.dt().powi(2) / 2 + {s}.dt().powi(2) / 2);
    potential_energy({v});
    generalized_force({s}, {y});
    output(\"y\", {y});
    output(\"v\", {v});
}}
"
        )
    }

    /// The points (k, q, s, q̇, ṡ) to evaluate at: zeros of q, s, q − s,
    /// q + s, 1 − q, s + 1 and k − 1.5, tiny, subnormal, negative and
    /// random values, and zeros (sign changes) of random subexpressions.
    fn points(&self) -> Vec<Env> {
        let mut pts: Vec<(f64, f64)> = vec![
            (0.0, 0.0),
            (0.0, 0.7),
            (-1.3, 0.0),
            (0.6, 0.6),
            (-0.45, 0.45),
            (1.0, -1.0),
            (1e-300, 0.3),
            (-2.2, 1e-300),
            (5e-324, -1e-310),
            (1e-8, -1e-8),
            (-2.7, -0.35),
            (1.7, 2.9),
        ];
        pts.extend(&self.random);
        let speeds = [(0.0, 0.0), (0.7, -1.3), (-2.0, 0.4)];
        let mut out: Vec<Env> = pts
            .iter()
            .enumerate()
            .map(|(i, &(q, s))| {
                let (qd, sd) = speeds[i % 3];
                // k at its default (where k − 1.5 vanishes), and at 0 and −2.
                let k = [K0, K0, K0, K0, 0.0, -2.0][i % 6];
                Env { q, s, k, qd, sd }
            })
            .collect();
        let mut subs = Vec::new();
        self.y.subexpressions(&mut subs);
        self.v.subexpressions(&mut subs);
        for (i, &(pick, in_q)) in self.zeros.iter().enumerate() {
            let base = out[i];
            let at = |x: f64| {
                let mut e = base;
                if in_q {
                    e.q = x
                } else {
                    e.s = x
                }
                e
            };
            let g = subs[pick.index(subs.len())];
            if let Some(x) = sign_change(|x| g.eval(&at(x))) {
                out.push(at(x));
            }
        }
        out
    }
}

/// A point in [−3, 3] where `g` changes sign (a zero or a pole), to the
/// last bit by bisection; None when it keeps its sign on the grid.
fn sign_change(g: impl Fn(f64) -> f64) -> Option<f64> {
    let grid: Vec<f64> = (0..=48).map(|i| -3.0 + 0.125 * i as f64 + 0.0123).collect();
    let sign = |x: f64| {
        let v = g(x);
        if v.is_nan() { None } else { Some(v > 0.0) }
    };
    for w in grid.windows(2) {
        let (mut a, mut b) = (w[0], w[1]);
        let (Some(sa), Some(sb)) = (sign(a), sign(b)) else {
            continue;
        };
        if sa == sb {
            continue;
        }
        for _ in 0..80 {
            let mid = 0.5 * (a + b);
            if mid == a || mid == b {
                break;
            }
            match sign(mid) {
                Some(sm) if sm == sa => a = mid,
                Some(_) => b = mid,
                None => break,
            }
        }
        return Some(if g(a).abs() <= g(b).abs() { a } else { b });
    }
    None
}

fn random_expression_cases() -> u32 {
    // Twice the mutation tests' count: a case derives a small model and
    // evaluates it at ~17 points, a few milliseconds at opt-level 1.
    2 * fuzz_cases()
}

/// Derives a random model, compares the DAG and the tape at its points, and
/// (every eighth) sends it on through the whole pipeline.
fn check_random_model(case: &RandomModel, tally: &mut Tally) -> Result<(), String> {
    static MODELS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let src = case.source();
    tally.deepest = case.y.depth().max(case.v.depth());
    tally.widest = case.y.width().max(case.v.width());
    let m = match sinew_codegen::parse_model(&src, "random.rs") {
        Ok(m) => m,
        Err(e) => {
            // A diagnostic, not a panic: overflowing constants (1e308²), a
            // literal division by zero, a literal √−1 …
            let msg = e.to_string();
            assert!(!msg.contains("internal error"), "{msg}\n{src}");
            tally.rejected += 1;
            return Ok(());
        }
    };
    tally.models += 1;
    let p =
        sinew_codegen::optimize::Program::build_with(&m, sinew_codegen::optimize::Derivatives::Off);
    let tape = Tape::new(&p);
    let ev = m.evaluator();
    for e in case.points() {
        compare_dag_and_tape(
            &m,
            &ev,
            &tape,
            &[e.k],
            &[e.q, e.s],
            &[e.qd, e.sd],
            &src,
            tally,
        )?;
    }
    if MODELS.fetch_add(1, std::sync::atomic::Ordering::Relaxed) % 8 == 0 {
        downstream_model(&m, &src);
    }
    Ok(())
}

#[test]
fn random_expressions_evaluate_alike_in_the_dag_and_the_tape() {
    use proptest::test_runner::{Config, TestCaseError, TestRng, TestRunner};
    let config = Config {
        cases: random_expression_cases(),
        source_file: Some(file!()),
        ..Config::default()
    };
    let total = std::cell::RefCell::new(Tally::default());
    // The same cases on every run (CI), unless SINEW_FUZZ_RANDOM is set for
    // an exploring run with fresh ones.
    let mut runner = if std::env::var_os("SINEW_FUZZ_RANDOM").is_some() {
        TestRunner::new(config)
    } else {
        let rng = TestRng::deterministic_rng(config.rng_algorithm);
        TestRunner::new_with_rng(config, rng)
    };
    let result = runner.run(&random_model(), |case| {
        let mut t = Tally::default();
        check_random_model(&case, &mut t).map_err(TestCaseError::fail)?;
        total.borrow_mut().add(t);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let t = total.into_inner();
    eprintln!("{t:?}");
    let compared = t.agreed + t.widened;
    let all = compared + t.both_failed + t.tape_only + t.undetermined;
    // Not a test that skips everything: most random models derive, and
    // most of their values are compared.
    assert!(t.models >= 2 * t.rejected, "{t:?}");
    assert!(2 * compared >= all, "{t:?}");
    // And deep and wide expressions among them.
    if random_expression_cases() >= 200 {
        assert!(t.deepest >= 8 && t.widest >= 20, "{t:?}");
    }
}

// ---------------------------------------------------------------------------
// Defects the random expressions found, each a regression test now: the
// comment says what was wrong, the test what is right (the random property
// above found them all, and would again).
// ---------------------------------------------------------------------------

/// A model of one output `y` over the coordinates q and s.
fn one_output(y: &str) -> String {
    format!(
        "fn one_output() {{
            let q = coordinate(0.3, 0.0);
            let s = coordinate(0.2, 0.0);
            kinetic_energy(q.dt().powi(2) / 2 + s.dt().powi(2) / 2);
            output(\"y\", {y});
        }}"
    )
}

fn derive(src: &str) -> sinew_codegen::Model {
    sinew_codegen::parse_model(src, "defect.rs").unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn factoring_a_rational_out_of_a_sum_does_not_overflow_its_other_terms() {
    // Regression (found by the random expressions): the common-factor
    // pass takes a rational out of a sum and multiplies the other terms by
    // its inverse. q − 3/2 becomes (2q − 3)/2 with the 2 folded into the
    // numerator, so 1e308/(q − 1.5) is NaN/(2q − 3) — a NaN literal in the
    // program, NaN at every q where the model is finite (−6.7e307 at
    // q = 0); −(1e308 + q) + s/2 becomes (s − 2·(1e308 + q))/2, −∞ where
    // the model is −1e308; and 1/q + s/4096 becomes (4096/q + s)/4096, ∞
    // at q = 1e-305 where the model is 1e305. Scaling by the factor taken
    // out is not reassociation: the program overflows where no order of
    // the model's own operations does, and the factor can be large (a
    // float literal's power-of-two denominator; the fuzzer met 1/(3·2¹⁹),
    // which overflowed a force of 5e301).
    for (y, q, want) in [
        ("1e308 / (q - 1.5)", 0.0, 1e308 / -1.5),
        ("-(1e308 + q) + s / 2", 0.0, -1e308),
        ("1 / q + s / 4096", 1e-305, 1e305),
    ] {
        let m = derive(&one_output(y));
        let (dag, tape) = output_both_ways(&m, &[q, 0.0]);
        assert_eq!(dag, want, "{y}");
        assert!(
            tape.is_some_and(|t| (t - want).abs() <= 1e-12 * want.abs()),
            "{y} at q = {q}, s = 0: the model is {want:e}, the program {tape:?}"
        );
    }
}

#[test]
fn a_constant_with_no_real_value_is_refused_or_renders() {
    // Regression (found by the random expressions): √2 stays exact, so
    // acos(√2) is not folded to "no real value" and the language accepts
    // it; the model derives with NaN outputs (or a NaN force), and
    // rendering Rust panics in proc_macro2 (`Literal::f64_unsuffixed`:
    // "assertion failed: f.is_finite()") on the NaN constant. Either is
    // right: a diagnostic at the constant, or files that render.
    for src in [
        one_output("q * acos(sqrt(2))"),
        "fn nan_force() {
            let q = coordinate(0.3, 0.0);
            kinetic_energy(q.dt().powi(2) / 2);
            potential_energy(q * acos(sqrt(2)));
        }"
        .to_string(),
    ] {
        if let Ok(m) = sinew_codegen::parse_model(&src, "nan.rs") {
            let p = sinew_codegen::optimize::Program::build(&m);
            let files = sinew_codegen::builder::render(&p, true, true, true);
            assert_eq!(files.len(), 4, "{src}");
        }
    }
}

#[test]
fn raw_identifier_names_are_refused_or_make_c_that_compiles() {
    // Regression (found by the random expressions through `downstream`):
    // `let r#loop = coordinate(…)` is accepted and named "r#loop", and the
    // C header says `#define RAW_Q_r#loop 0` ("ISO C99 requires whitespace
    // after the macro name"; without -Werror it silently defines RAW_Q_r).
    // A raw model name is refused with a diagnostic; a raw coordinate or
    // parameter name should be too, or reach C without its `r#`.
    let src = "fn raw() {
        let r#loop = coordinate(0.1, 0.0);
        let r#type = parameter(2.0);
        kinetic_energy(r#type * r#loop.dt().powi(2) / 2);
        output(\"y\", r#loop);
    }";
    if let Ok(m) = sinew_codegen::parse_model(src, "raw.rs") {
        let p = sinew_codegen::optimize::Program::build(&m);
        let files = sinew_codegen::builder::render(&p, true, true, true);
        if let Err(e) = strict_gcc(&p.model_name, &files) {
            panic!("generated C does not compile:\n{e}");
        }
    }
}

#[test]
fn the_dag_evaluates_whole_powers_above_64() {
    // Regression (found by the random expressions): `expr::eval::pow`
    // multiplies out x^e only for |e| ≤ 64; a larger whole e falls into the
    // branch for halves, √x^(2e) with 2e cast to i32 (saturating), so the
    // model's evaluator gives NaN for (−1)^65 and (−1)^100, and
    // 1.0000001^(3·10⁹) = 4.3e46 instead of e^300 = 1.9e130. The program
    // (powf, multiplication chains) is right.
    // Nested powers reach such exponents without a large literal.
    for (y, q, e) in [
        ("q.powi(9).powi(8)", -1.3, 72.0),
        ("q.powi(65)", -1.0, 65.0),
        ("q.powf(100)", -1.0, 100.0),
        ("q.powf(3e9)", 1.0000001, 3e9),
    ] {
        let want = f64::powf(q, e);
        let (dag, tape) = output_both_ways(&derive(&one_output(y)), &[q, 0.0]);
        assert!(
            tape.is_some_and(|t| (t - want).abs() <= 1e-9 * want.abs()),
            "{y} at q = {q}: the program {tape:?}, want {want:e}"
        );
        assert!(
            (dag - want).abs() <= 1e-9 * want.abs(),
            "{y} at q = {q}: the DAG gives {dag:e}, want {want:e}"
        );
    }
}

#[test]
fn the_dag_evaluator_survives_a_large_negative_exponent() {
    // Regression (found by the random expressions): the same branch of
    // `expr::eval::pow` casts 2e = −2·10¹⁰ to i32::MIN and takes its
    // `abs()`: "attempt to negate with overflow" in a debug build (and a
    // meaningless power in release), for q^(−10¹⁰) at every q.
    let (dag, tape) = output_both_ways(&derive(&one_output("q.powf(-1e10)")), &[2.0, 0.0]);
    assert_eq!((dag, tape), (0.0, Some(0.0)));
}

#[test]
fn a_coefficient_that_overflows_in_a_product_is_a_model_error() {
    // Regression (found by the random expressions): `1e308 * 4 * q` is
    // refused (the literal product has no real value) but `q * 1e308 * 4`
    // derives: `Arena::mul` collects the coefficient 4e308 = ∞ as
    // Undefined and interns Mul(Undefined, q) instead of returning
    // Undefined, so the language's check, which looks at the top node,
    // misses it. The output is NaN; inside a piecewise condition the DAG
    // takes the else branch (NaN > 0 is false) while the program folds the
    // whole piecewise to a NaN literal.
    assert!(sinew_codegen::parse_model(&one_output("1e308 * 4 * q"), "ovf.rs").is_err());
    for y in ["q * 1e308 * 4", "piecewise(q * 1e308 * 4 > 1, 2, 0)"] {
        if let Ok(m) = sinew_codegen::parse_model(&one_output(y), "ovf.rs") {
            panic!(
                "{y} derives; the DAG and the program give {:?} at q = 0.5",
                output_both_ways(&m, &[0.5, 0.0])
            );
        }
    }
}

#[test]
fn factoring_does_not_round_a_subnormal_coefficient_to_zero() {
    // Regression (found by the random expressions): taking 1/2 out of
    // q + 0.5 halves the coefficient 5e-324 to 0 (round to even), and the
    // product is then dropped whole, √s included: the program's output is
    // the literal 0 where the model's is NaN (s < 0), and a piecewise on it
    // takes the other branch — 1 where the model is 0 (its condition is
    // NaN). Negligible as a value; not as a NaN turned into a branch.
    let y = "piecewise((q + 0.5) * 5e-324 * sqrt(s) < 1, 1, 0)";
    let (dag, tape) = output_both_ways(&derive(&one_output(y)), &[0.3, -1.0]);
    assert_eq!((dag, tape), (0.0, Some(0.0)), "{y} at q = 0.3, s = −1");
}

#[test]
fn factoring_under_a_power_does_not_turn_a_zero_into_nan() {
    // Regression (found by the random expressions at q = 1e-300): the
    // common-factor pass writes s/q + s as s·(1 + 1/q), and the square of
    // that product is then distributed, s²·(1 + 1/q)², so at s = 0 the
    // program computes 0·∞ = NaN where the model squares 0/q + 0 = 0.
    let y = "(s / q + s).powi(2)";
    let (dag, tape) = output_both_ways(&derive(&one_output(y)), &[1e-300, 0.0]);
    assert_eq!((dag, tape), (0.0, Some(0.0)), "{y} at q = 1e-300, s = 0");
}

#[test]
fn factoring_leaves_sums_with_extreme_coefficients_alone() {
    // Regression (found by the random expressions with fresh seeds): taking
    // q out of 1e308·q·(q + s) + 1e308·q·(s + 1) made q·(1e308·(q + s) +
    // 1e308·(s + 1)), so the program computed 1e308·1.7 = ∞ and then 0·∞ =
    // NaN at q = 0 where the model is 0, and ∞ at q = s = 0.6 where the
    // model is −1.68e308.
    let src = "fn random_expression() {
    let q = coordinate(0.3, 0.1);
    let s = coordinate(-0.2, 0.0);
    let k = parameter(1.5);
    kinetic_energy(1 * q.dt().powi(2) / 2 + s.dt().powi(2) / 2);
    potential_energy(((1e308 * (q + s) * q * (s + 1)) + q + q + q + q + q + q + q));
    generalized_force(s, (q + q + q + q + q + q + q + q));
    output(\"y\", (q + q + q + q + q + q + q + q));
    output(\"v\", ((1e308 * (q + s) * q * (s + 1)) + q + q + q + q + q + q + q));
}";
    let m = sinew_codegen::parse_model(src, "extreme.rs").unwrap();
    let p =
        sinew_codegen::optimize::Program::build_with(&m, sinew_codegen::optimize::Derivatives::Off);
    let tape = Tape::new(&p);
    let ev = m.evaluator();
    let mut t = Tally::default();
    for (q, s, qd, sd) in [
        (0.0, 0.7, 0.7, -1.3),
        (0.6, 0.6, 0.0, 0.0),
        (-1.3, 0.0, -2.0, 0.4),
    ] {
        compare_dag_and_tape(&m, &ev, &tape, &[1.5], &[q, s], &[qd, sd], src, &mut t)
            .unwrap_or_else(|e| panic!("{e}"));
    }
    assert!(t.agreed >= 20, "{t:?}");
}
