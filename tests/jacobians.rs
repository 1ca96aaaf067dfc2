//! The exact derivatives (issue 14): ∂ẋ/∂x and ∂ẋ/∂u against central
//! differences of rhs, the implicit form against the explicit one, and the
//! declared sparsity patterns, on every example model and on random trees
//! with inputs and first-order states; the generated functions through the
//! tape (the C and Rust backends are checked against the tape elsewhere).

mod support;

use sinew_codegen::Model;
use sinew_codegen::optimize::tape::{Registers, Tape};
use sinew_codegen::optimize::{Derivatives, Kind, Program};
use support::{Rng, random_tree, root};

/// A model ready to run through the tape, with its parameters prepared.
struct Run {
    program: Program,
    tape: Tape,
    c: Vec<f64>,
    regs: Registers,
}

impl Run {
    fn new(model: &Model) -> Run {
        let program = Program::build_with(model, Derivatives::On);
        let tape = Tape::new(&program);
        let mut regs = Registers::default();
        let mut c = vec![0.0; program.nc];
        let p: Vec<f64> = program.parameters.iter().map(|p| p.1).collect();
        tape.run(Kind::Prepare, &[], &[], &[], &p, &mut c, &mut regs)
            .expect("prepare");
        Run {
            program,
            tape,
            c,
            regs,
        }
    }

    fn nx(&self) -> usize {
        self.program.nx()
    }

    fn call(&mut self, kind: Kind, x: &[f64], u: &[f64]) -> Option<Vec<f64>> {
        let mut out = vec![0.0; self.tape.n_out(kind)];
        self.tape
            .run_state(kind, x, u, &self.c, &[], &mut out, &mut self.regs)
            .ok()?;
        Some(out)
    }

    fn implicit(&mut self, kind: Kind, x: &[f64], xdot: &[f64], u: &[f64]) -> Option<Vec<f64>> {
        let mut out = vec![0.0; self.tape.n_out(kind)];
        self.tape
            .run_implicit(kind, x, xdot, u, &self.c, &mut out, &mut self.regs)
            .ok()?;
        Some(out)
    }

    /// A sparse function's entries as a dense row-major matrix.
    fn dense(&self, kind: Kind, values: &[f64]) -> Vec<f64> {
        let pat = self
            .program
            .function(kind)
            .pattern
            .clone()
            .expect("a pattern");
        let mut m = vec![0.0; pat.rows * pat.cols];
        for (k, &(i, j)) in pat.entries.iter().enumerate() {
            m[i as usize * pat.cols + j as usize] = values[k];
        }
        m
    }
}

/// Central differences of `f` in each argument, at steps h and h/2; `None`
/// where the two disagree (a switch nearby: the model is not smooth there).
fn central(
    f: &mut dyn FnMut(&[f64]) -> Option<Vec<f64>>,
    at: &[f64],
    n_out: usize,
) -> Option<Vec<f64>> {
    let mut d = vec![0.0; n_out * at.len()];
    for k in 0..at.len() {
        let mut col = |h: f64| -> Option<Vec<f64>> {
            let (mut a, mut b) = (at.to_vec(), at.to_vec());
            a[k] += h;
            b[k] -= h;
            let (fa, fb) = (f(&a)?, f(&b)?);
            Some((0..n_out).map(|i| (fa[i] - fb[i]) / (2.0 * h)).collect())
        };
        let h = 1e-5 * at[k].abs().max(1.0);
        let (c1, c2) = (col(h)?, col(h / 2.0)?);
        for i in 0..n_out {
            let scale = c2[i].abs().max(1.0);
            if (c1[i] - c2[i]).abs() > 1e-5 * scale {
                return None;
            }
            // Richardson: the h² error terms cancel.
            d[i * at.len() + k] = (4.0 * c2[i] - c1[i]) / 3.0;
        }
    }
    Some(d)
}

/// Compares a row-major matrix with its differences, row-scaled.
fn assert_near(what: &str, got: &[f64], want: &[f64], cols: usize, tol: f64) -> f64 {
    let mut worst: f64 = 0.0;
    for (r, (g, w)) in got.chunks(cols).zip(want.chunks(cols)).enumerate() {
        let scale = w.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        for (k, (a, b)) in g.iter().zip(w).enumerate() {
            let e = (a - b).abs() / scale;
            worst = worst.max(e);
            assert!(e <= tol, "{what}[{r}][{k}]: exact {a} vs differences {b}");
        }
    }
    worst
}

/// A random state near the initial one and inputs near their defaults.
fn random_point(run: &Run, model: &Model, rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let mut x: Vec<f64> = model
        .coordinates
        .iter()
        .map(|c| c.initial_value)
        .chain(model.coordinates.iter().map(|c| c.initial_speed))
        .chain(model.initial_states())
        .collect();
    for v in &mut x {
        *v += rng.range(-0.3, 0.3) * v.abs().max(0.5);
    }
    let mut u = model.default_inputs();
    for v in &mut u {
        *v += rng.range(-0.5, 0.5);
    }
    assert_eq!(x.len(), run.nx());
    (x, u)
}

/// Every check at `points` random states; returns how many were smooth
/// enough to difference.
fn check_model(name: &str, model: &Model, points: usize, seed: u64) -> usize {
    let mut run = Run::new(model);
    let (nx, nu) = (run.nx(), run.program.nu);
    let mut rng = Rng(seed | 1);
    let mut checked = 0;
    for _ in 0..points {
        let (x, u) = random_point(&run, model, &mut rng);
        let Some(xdot) = run.call(Kind::Rhs, &x, &u) else {
            continue;
        };
        let j = run
            .call(Kind::Jacobian, &x, &u)
            .expect("jacobian where rhs works");
        let b = run
            .call(Kind::InputJacobian, &x, &u)
            .expect("input jacobian");
        assert_eq!((j.len(), b.len()), (nx * nx, nx * nu));

        // The dense Jacobians' zeros outside their patterns are exact.
        for (kind, m, cols) in [(Kind::Jacobian, &j, nx), (Kind::InputJacobian, &b, nu)] {
            let pat = run.program.function(kind).pattern.clone().unwrap();
            let mut inside = vec![false; m.len()];
            for &(i, k) in &pat.entries {
                inside[i as usize * cols + k as usize] = true;
            }
            for (e, v) in m.iter().enumerate() {
                assert!(
                    inside[e] || *v == 0.0,
                    "{name}: {kind:?} entry {e} outside the pattern is {v}"
                );
            }
        }

        // The implicit form: r(x, ẋ(x)) = 0.
        let r = run
            .implicit(Kind::Residual, &x, &xdot, &u)
            .expect("residual");
        let scale = xdot.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        for v in &r {
            assert!(v.abs() <= 1e-12 * scale, "{name}: residual {r:?} at rhs");
        }
        let rx = run
            .implicit(Kind::ResidualJacobianX, &x, &xdot, &u)
            .unwrap();
        let rxd = run
            .implicit(Kind::ResidualJacobianXdot, &x, &xdot, &u)
            .unwrap();
        let (rx, rxd) = (
            run.dense(Kind::ResidualJacobianX, &rx),
            run.dense(Kind::ResidualJacobianXdot, &rxd),
        );
        // ∂ẋ/∂x = −(∂r/∂ẋ)⁻¹ ∂r/∂x.
        let implied = solve(&rxd, &rx, nx).expect("∂r/∂ẋ is regular");
        let implied: Vec<f64> = implied.iter().map(|v| -v).collect();
        assert_near(&format!("{name} implied"), &implied, &j, nx, 1e-10);

        let mut rhs = |xs: &[f64]| run.call(Kind::Rhs, xs, &u);
        let Some(fd) = central(&mut rhs, &x, nx) else {
            continue;
        };
        assert_near(&format!("{name} dxdot/dx"), &j, &fd, nx, 2e-6);
        let mut by_u = |us: &[f64]| run.call(Kind::Rhs, &x, us);
        if nu > 0 {
            let fd = central(&mut by_u, &u, nx).expect("smooth in u");
            assert_near(&format!("{name} dxdot/du"), &b, &fd, nu, 2e-6);
        }
        // The sparse Jacobians of r, entries outside their patterns included.
        let mut r_of_x = |xs: &[f64]| run.implicit(Kind::Residual, xs, &xdot, &u);
        if let Some(fd) = central(&mut r_of_x, &x, nx) {
            assert_near(&format!("{name} dr/dx"), &rx, &fd, nx, 2e-6);
        }
        let mut r_of_xd = |xd: &[f64]| run.implicit(Kind::Residual, &x, xd, &u);
        let fd = central(&mut r_of_xd, &xdot, nx).expect("r is linear in ẋ");
        assert_near(&format!("{name} dr/dxdot"), &rxd, &fd, nx, 2e-6);
        checked += 1;
    }
    checked
}

/// Solves A X = B (n × n, B n × n) by Gaussian elimination with pivoting.
fn solve(a: &[f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    let (mut a, mut b) = (a.to_vec(), b.to_vec());
    for k in 0..n {
        let p = (k..n).max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))?;
        if a[p * n + k] == 0.0 {
            return None;
        }
        for c in 0..n {
            a.swap(k * n + c, p * n + c);
            b.swap(k * n + c, p * n + c);
        }
        for i in k + 1..n {
            let f = a[i * n + k] / a[k * n + k];
            for c in 0..n {
                a[i * n + c] -= f * a[k * n + c];
                b[i * n + c] -= f * b[k * n + c];
            }
        }
    }
    for k in (0..n).rev() {
        for c in 0..n {
            let mut s = b[k * n + c];
            for j in k + 1..n {
                s -= a[k * n + j] * b[j * n + c];
            }
            b[k * n + c] = s / a[k * n + k];
        }
    }
    Some(b)
}

fn example_models() -> Vec<(String, Model)> {
    let mut names: Vec<_> = std::fs::read_dir(root().join("examples/models"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "rs"))
        .collect();
    names.sort();
    names
        .into_iter()
        .map(|p| {
            let m = sinew_codegen::parse_model_file(&p).unwrap_or_else(|e| panic!("{e}"));
            (p.file_stem().unwrap().to_string_lossy().into_owned(), m)
        })
        .collect()
}

#[test]
fn exact_jacobians_match_differences_on_every_example_model() {
    for (name, model) in example_models() {
        let checked = check_model(&name, &model, 40, 0x5eed);
        assert!(
            checked >= 20,
            "{name}: only {checked} of 40 points were smooth"
        );
    }
}

/// A random tree with an input, a first-order state driven by it and by the
/// configuration, and a torque from both: every column of ∂ẋ/∂x and ∂ẋ/∂u.
fn random_tree_with_states(seed: u64, formulation: &str) -> String {
    let src = random_tree(seed);
    let end = src.rfind('}').unwrap();
    format!(
        "{}    formulation(\"{formulation}\");\n    let u1 = input(\"u1\", 0.3);\n    let s1 = state(0.2);\n    rate(s1, (u1 - s1) * (1 + q1 * q1) + q1.dt());\n    torque(F1, (s1 + 0.5 * u1 * q1) * N.z);\n}}\n",
        &src[..end]
    )
}

#[test]
fn exact_jacobians_match_differences_on_random_trees_with_inputs_and_states() {
    let mut models = 0;
    for seed in 0..30 {
        for formulation in ["lagrange", "recursive"] {
            let src = random_tree_with_states(seed, formulation);
            let Ok(model) = sinew_codegen::parse_model(&src, "tree.rs") else {
                continue;
            };
            assert_eq!((model.states.len(), model.inputs.len()), (1, 1));
            let checked = check_model(&format!("tree {seed} {formulation}"), &model, 8, seed);
            assert!(checked >= 4, "tree {seed}: {checked} smooth points\n{src}");
            models += 1;
        }
    }
    assert!(models >= 40, "only {models} random models derived");
}

/// The model source a reference fixture was made for.
fn fixture_source(name: &str) -> std::path::PathBuf {
    for dir in [
        "examples/models",
        "tests/reference/trees",
        "tests/reference/jacobians",
    ] {
        let p = root().join(dir).join(format!("{name}.rs"));
        if p.exists() {
            return p;
        }
    }
    panic!("no model source for the fixture {name}")
}

#[test]
fn exact_jacobians_match_sympy_at_every_reference_point() {
    let dir = root().join("tests/reference/jacobians");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    assert!(files.len() >= 11, "{} fixtures", files.len());
    for path in files {
        let fx: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let name = fx["model"].as_str().unwrap();
        let model = sinew_codegen::parse_model_file(fixture_source(name)).unwrap();
        let mut run = Run::new(&model);
        let (nx, nu) = (run.nx(), run.program.nu);
        let pnames: Vec<String> = run.program.parameters.iter().map(|p| p.0.clone()).collect();
        let nums = |v: &serde_json::Value| -> Vec<f64> {
            v.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        let mut worst: f64 = 0.0;
        let points = fx["points"].as_array().unwrap();
        assert!(points.len() >= 200, "{name}: {} points", points.len());
        for pt in points {
            let p: Vec<f64> = pnames
                .iter()
                .map(|n| pt["params"][n].as_f64().unwrap())
                .collect();
            run.tape
                .run(Kind::Prepare, &[], &[], &[], &p, &mut run.c, &mut run.regs)
                .unwrap();
            let x: Vec<f64> = [nums(&pt["q"]), nums(&pt["qd"]), nums(&pt["z"])].concat();
            let u = nums(&pt["u"]);
            let j = run.call(Kind::Jacobian, &x, &u).unwrap();
            let b = run.call(Kind::InputJacobian, &x, &u).unwrap();
            for (what, got, rows, cols) in [("dxdot_dx", &j, nx, nx), ("dxdot_du", &b, nx, nu)] {
                let want = pt[what].as_array().unwrap();
                assert_eq!(want.len(), rows);
                for (i, row) in want.iter().enumerate() {
                    let row = nums(row);
                    assert_eq!(row.len(), cols);
                    for (k, w) in row.iter().enumerate() {
                        let e = (got[i * cols + k] - w).abs() / w.abs().max(1.0);
                        worst = worst.max(e);
                        assert!(
                            e <= 1e-10,
                            "{name} {what}[{i}][{k}]: {} vs SymPy {w}",
                            got[i * cols + k]
                        );
                    }
                }
            }
        }
        println!(
            "{name}: {} points, worst |Δ|/max(1, |ref|) = {worst:.1e}",
            points.len()
        );
    }
}

#[test]
fn the_derivatives_can_be_left_out_of_the_generated_code() {
    let model =
        sinew_codegen::parse_model_file(root().join("examples/models/driven_pendulum.rs")).unwrap();
    let with = Program::build(&model);
    let without = Program::build_with(&model, Derivatives::Off);
    assert!(with.has_derivatives() && !without.has_derivatives());
    for kind in [Kind::Rhs, Kind::MassMatrix, Kind::Forcing, Kind::Outputs] {
        // The simulation functions are the same either way.
        assert_eq!(
            with.function(kind).stmts,
            without.function(kind).stmts,
            "{kind:?}"
        );
    }
    let files = sinew_codegen::builder::render(&without, true, true, true);
    let text = |ext: &str| files.iter().find(|f| f.0 == ext).unwrap().1.clone();
    assert!(!text("h").contains("driven_pendulum_jacobian(") && !text("h").contains("_residual("));
    assert!(!text("h").contains("_NNZ"));
    assert!(!text("rs").contains("Jacobians") && !text("json").contains("\"jacobian\""));
    let files = sinew_codegen::builder::render(&with, true, true, true);
    let text = |ext: &str| files.iter().find(|f| f.0 == ext).unwrap().1.clone();
    for needle in [
        "int driven_pendulum_jacobian(double t,",
        "int driven_pendulum_residual_jacobian_xdot(double t,",
        "#define DRIVEN_PENDULUM_RESIDUAL_JACOBIAN_X_NNZ ",
        "static const int driven_pendulum_residual_jacobian_x_row_ptr[4] = {",
    ] {
        assert!(text("h").contains(needle), "the header lacks {needle}");
    }
    let manifest: serde_json::Value = serde_json::from_str(&text("json")).unwrap();
    let f = manifest["functions"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["name"] == "residual_jacobian_x")
        .unwrap();
    assert_eq!(f["pattern"]["storage"], "sparse");
    assert_eq!(f["pattern"]["row_ptr"].as_array().unwrap().len(), 4);
}

#[test]
fn auto_leaves_out_derivatives_over_the_budget_and_says_so() {
    use sinew_codegen::optimize::{DERIVATIVE_BUDGET, DerivativeStatus};
    let big =
        sinew_codegen::parse_model(&sinew_codegen::samples::n_link_chain(12), "chain.rs").unwrap();
    let auto = Program::build(&big);
    let DerivativeStatus::OverBudget {
        operations,
        estimated: false,
    } = auto.derivatives
    else {
        panic!("{:?}", auto.derivatives)
    };
    assert!(operations > DERIVATIVE_BUDGET && !auto.has_derivatives());
    let on = Program::build_with(&big, Derivatives::On);
    assert_eq!(on.derivatives, DerivativeStatus::Generated);
    let total: usize = on
        .functions
        .iter()
        .filter(|f| f.pattern.is_some() || f.kind == Kind::Residual)
        .map(|f| f.op_counts().total())
        .sum();
    assert_eq!(total, operations);
    // Leaving them out changes nothing else: prepare has no constants of theirs.
    assert_eq!(auto.function(Kind::Rhs).stmts, on.function(Kind::Rhs).stmts);
    let off = Program::build_with(&big, Derivatives::Off);
    assert_eq!(auto.nc, off.nc);
    let files = sinew_codegen::builder::render(&auto, false, true, true);
    for (ext, text) in &files {
        assert!(
            *ext == "c" || text.contains("over the budget of 25000"),
            "{ext}"
        );
    }
    // Far over the budget, Auto estimates instead of building them.
    let long =
        sinew_codegen::parse_model(&sinew_codegen::samples::spatial_chain(20), "chain.rs").unwrap();
    assert!(matches!(
        Program::build(&long).derivatives,
        DerivativeStatus::OverBudget { estimated: true, operations } if operations > 4 * DERIVATIVE_BUDGET
    ));
    // So does a chain whose rhs takes the articulated solve: its derivatives
    // use M's LDLᵀ, and the estimate counts that (the planar 20-link chain's
    // were built, 144,593 operations, and dropped: 0.25 s of a 0.27 s emit).
    let mut src = String::from(
        "fn planar() {\n    let N = ReferenceFrame::inertial();\n    let O = Point::fixed();\n",
    );
    let (mut frame, mut joint) = ("N".to_string(), "O".to_string());
    for i in 1..=20 {
        src.push_str(&format!(
            "    let q{i} = coordinate(0.1, 0.0);\n    let A{i} = {frame}.orient_axis({frame}.z, q{i});\n    let G{i} = {joint}.locate(0.5 * A{i}.x);\n    let P{i} = {joint}.locate(A{i}.x);\n    rigid_body(G{i}, A{i}, 1.0, inertia(A{i}, 0, 0, 0.08));\n"
        ));
        frame = format!("A{i}");
        joint = format!("P{i}");
    }
    src.push_str("    gravity(-9.81 * N.y);\n}\n");
    let planar = Program::build(&sinew_codegen::parse_model(&src, "planar.rs").unwrap());
    assert_eq!(
        planar.rhs_solve,
        sinew_codegen::optimize::RhsSolve::Articulated
    );
    assert!(matches!(
        planar.derivatives,
        DerivativeStatus::OverBudget {
            estimated: true,
            ..
        }
    ));
    let small = sinew_codegen::samples::n_link_chain(4);
    let small = sinew_codegen::parse_model(&small, "chain.rs").unwrap();
    assert_eq!(
        Program::build(&small).derivatives,
        DerivativeStatus::Generated
    );
}
