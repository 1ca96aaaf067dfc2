//! The recursive derivation (composite rigid bodies + Newton–Euler) against
//! Lagrange's method on the same model: M, f, T and V agree at random
//! states, on every example model that is a tree and on trees written
//! here (relative and absolute angles, 3-D axes, sliders, branches).

mod support;

use sinew_codegen::optimize::{Kind, Program, RhsSolve};
use sinew_codegen::{Formulation, Model, parse_model};
use support::{Rng, close, model_path, random_tree};

const TOL: f64 = 1e-11;

/// The model's source with `formulation(which)` as its first statement.
fn with_formulation(src: &str, which: &str) -> String {
    let open = src.find('{').expect("a model has a body");
    format!(
        "{}{{\n    formulation(\"{which}\");{}",
        &src[..open],
        &src[open + 1..]
    )
}

fn parse(src: &str) -> Model {
    parse_model(src, "model.rs").unwrap_or_else(|e| panic!("{e}\n{src}"))
}

/// A small deterministic generator (xorshift), no dependency needed.
/// Compares both derivations of `src` at 50 random states; returns the
/// recursive model.
fn agree(src: &str) -> Model {
    let rec = parse(&with_formulation(src, "recursive"));
    assert_eq!(rec.formulation, Formulation::Recursive);
    let lag = parse(&with_formulation(src, "lagrange"));
    assert_eq!(lag.formulation, Formulation::Lagrange);
    let (er, el) = (rec.evaluator(), lag.evaluator());
    let n = rec.nq();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let defaults = rec.default_params();
    for k in 0..50 {
        let q: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.range(-1.5, 1.5)).collect();
        let p: Vec<f64> = defaults.iter().map(|d| d * rng.range(0.8, 1.25)).collect();
        let (Ok(a), Ok(b)) = (er.evaluate(&p, &q, &qd), el.evaluate(&p, &q, &qd)) else {
            continue;
        };
        let pairs = a
            .mass_matrix
            .iter()
            .zip(&b.mass_matrix)
            .map(|(x, y)| ("M", *x, *y))
            .chain(a.forcing.iter().zip(&b.forcing).map(|(x, y)| ("f", *x, *y)))
            .chain([
                ("T", a.kinetic_energy, b.kinetic_energy),
                ("V", a.potential_energy, b.potential_energy),
            ])
            .chain(a.outputs.iter().zip(&b.outputs).map(|(x, y)| ("y", *x, *y)));
        for (what, x, y) in pairs {
            assert!(
                close(x, y, TOL),
                "{} point {k}: {what} recursive {x} vs Lagrange {y}",
                rec.name
            );
        }
    }
    parse(src)
}

fn example(name: &str) -> String {
    std::fs::read_to_string(model_path(name)).expect("example model")
}

#[test]
fn example_trees_agree_both_ways_and_auto_keeps_the_shorter() {
    for (name, auto) in [
        ("double_pendulum", Formulation::Recursive),
        ("rigid_body_3d", Formulation::Recursive),
        ("cylinder_muscle", Formulation::Recursive),
        // A particle on a sphere: Lagrange's canonical forms are shorter.
        ("sphere_muscle", Formulation::Lagrange),
    ] {
        let m = agree(&example(name));
        assert_eq!(m.formulation, auto, "{name}: {}", m.formulation_reason);
    }
}

#[test]
fn models_with_their_own_kinetic_energy_take_lagrange() {
    for name in ["spring", "kitchen_sink"] {
        let m = parse(&example(name));
        assert_eq!(m.formulation, Formulation::Lagrange, "{name}");
    }
}

/// Both paths agree on each chain; from four links on, auto takes the
/// recursion without comparing (smaller trees are derived both ways).
fn chains_agree(make: impl Fn(usize) -> String, sizes: &[usize]) {
    for &n in sizes {
        let m = agree(&make(n));
        if n >= 4 {
            assert_eq!(
                m.formulation,
                Formulation::Recursive,
                "{}",
                m.formulation_reason
            );
        }
    }
}

#[test]
fn relative_planar_chains_agree() {
    chains_agree(sinew_codegen::samples::n_link_chain, &[1, 2, 3, 4, 5, 6]);
}

/// A 3-D chain with joint axes x, y, z in turn, full inertia tensors and
/// mass centres off the link axis, a force at the tip and a spring.
fn loaded_spatial_chain(n: usize) -> String {
    let mut s = String::from("fn spatial_chain() {\n");
    for i in 1..=n {
        s += &format!(
            "    let q{i} = coordinate({:.2}, {:.2});\n",
            0.2 * i as f64,
            -0.1 * i as f64
        );
        s += &format!(
            "    let l{i} = parameter({:.2});\n    let m{i} = parameter({:.2});\n    let d{i} = parameter(0.1);\n",
            1.0 - 0.05 * i as f64,
            1.0 + 0.1 * i as f64
        );
    }
    s +=
        "    let g = parameter(9.81);\n    let F = parameter(2.0);\n    let k = parameter(30.0);\n";
    s += "    let N = ReferenceFrame::inertial();\n    let O = Point::fixed();\n";
    let (mut frame, mut joint) = ("N".to_string(), "O".to_string());
    for i in 1..=n {
        let ax = ["x", "y", "z"][(i - 1) % 3];
        s += &format!("    let A{i} = {frame}.orient_axis({frame}.{ax}, q{i});\n");
        s += &format!("    let G{i} = {joint}.locate(l{i} / 2 * A{i}.x + d{i} * A{i}.z);\n");
        s += &format!("    let P{i} = {joint}.locate(l{i} * A{i}.x);\n");
        s += &format!(
            "    rigid_body(G{i}, A{i}, m{i}, inertia(A{i}, 0.02 * m{i}, 0.08, 0.09, 0.01, -0.005, 0.003));\n"
        );
        frame = format!("A{i}");
        joint = format!("P{i}");
    }
    s += "    gravity(-g * N.z);\n";
    s += &format!("    force({joint}, F * N.y);\n");
    s += "    let C = O.locate(0.5 * N.x + 0.5 * N.y);\n";
    s += &format!(
        "    let L = {joint}.pos_from(C).magnitude();\n    linear_spring(k, L, 1);\n    output(L);\n}}\n"
    );
    s
}

#[test]
fn spatial_chains_agree() {
    chains_agree(loaded_spatial_chain, &[1, 2, 3, 5]);
}

#[test]
fn a_branched_tree_on_a_slider_agrees_and_its_branches_do_not_couple() {
    // A torso on a slider (a translational joint), two arms of two links
    // each from two points of the torso, a particle hand and a spring
    // between the hands.
    let src = "fn branched() {
        let x = coordinate(0.2, 0.3);
        let t = coordinate(0.4, -0.2);
        let a1 = coordinate(0.5, 0.1);
        let a2 = coordinate(-0.3, 0.4);
        let b1 = coordinate(0.7, -0.5);
        let b2 = coordinate(0.2, 0.2);
        let m = parameter(2.0);
        let g = parameter(9.81);
        let N = ReferenceFrame::inertial();
        let O = Point::fixed();
        let C = O.locate(x * N.x);
        particle(C, 3 * m);
        let T = N.orient_axis(N.z, t);
        let S = C.locate(0.5 * T.y);
        rigid_body(S, T, m, inertia(T, 0.1, 0.2, 0.3));
        let L1 = T.orient_axis(T.x, a1);
        let L2 = L1.orient_axis(L1.y, a2);
        let E1 = S.locate(0.3 * T.x + 0.5 * T.y);
        let G1 = E1.locate(0.25 * L1.y);
        rigid_body(G1, L1, m / 2, inertia(L1, 0.02, 0.01, 0.02, 0.001, 0, 0));
        let W1 = E1.locate(0.5 * L1.y);
        let H1 = W1.locate(0.3 * L2.z);
        particle(H1, m / 4);
        let R1 = T.orient_axis(T.x, b1);
        let R2 = R1.orient_axis(R1.z, b2);
        let E2 = S.locate(-0.3 * T.x + 0.5 * T.y);
        let G2 = E2.locate(0.25 * R1.y);
        rigid_body(G2, R1, m / 2, inertia(R1, 0.02, 0.01, 0.02));
        let W2 = E2.locate(0.5 * R1.y);
        let H2 = W2.locate(0.3 * R2.x);
        particle(H2, m / 4);
        gravity(-g * N.y);
        let L = H1.pos_from(H2).magnitude();
        linear_spring(5, L, 0.5);
        linear_damper(0.3, L);
        output(L);
    }";
    let m = agree(src);
    assert_eq!(
        m.formulation,
        Formulation::Recursive,
        "{}",
        m.formulation_reason
    );
    // a1, a2 (one arm) and b1, b2 (the other) are unrelated: structural zeros.
    let n = m.nq();
    for (i, j) in [(2, 4), (2, 5), (3, 4), (3, 5)] {
        assert!(m.arena.is_zero(m.mass_matrix[i * n + j]), "M[{i}][{j}]");
    }
}

#[test]
fn absolute_angles_are_not_a_tree_of_rigid_joints() {
    // Each link's frame turned from N: q1 turns P1 about O but only carries
    // P2 along, so no single twist moves all the bodies q1 moves.
    let src = "fn absolute() {
            let q1 = coordinate(0.3, 0.1);
            let q2 = coordinate(-0.5, 0.2);
            let q3 = coordinate(0.9, -0.3);
            let N = ReferenceFrame::inertial();
            let O = Point::fixed();
            let A = N.orient_axis(N.z, q1);
            let B = N.orient_axis(N.z, q2);
            let C = N.orient_axis(N.z, q3);
            let P1 = O.locate(A.x);
            let P2 = P1.locate(0.8 * B.x);
            let P3 = P2.locate(0.6 * C.x);
            particle(P1, 1);
            particle(P2, 2);
            rigid_body(P3, C, 1.5, inertia(C, 0, 0, 0.1));
            gravity(-9.81 * N.y);
        }";
    let m = parse(src);
    assert_eq!(m.formulation, Formulation::Lagrange);
    assert!(
        m.formulation_reason.contains("does not turn with"),
        "{}",
        m.formulation_reason
    );
}

#[test]
fn sliders_on_rods_and_a_cart_pendulum_agree() {
    let models = [
        // A bead sliding along a spinning rod, the rod on a pin.
        "fn bead() {
            let th = coordinate(0.4, 1.0);
            let s = coordinate(0.6, -0.2);
            let N = ReferenceFrame::inertial();
            let O = Point::fixed();
            let A = N.orient_axis(N.y, th);
            rigid_body(O.locate(0.5 * A.x), A, 1, inertia(A, 0.01, 0.1, 0.1));
            let P = O.locate(s * A.x + 0.1 * A.z);
            particle(P, 0.5);
            gravity(-9.81 * N.z);
            linear_spring(20, s, 0.5);
        }",
        // Angles that are functions of the coordinates, not the coordinates.
        "fn geared() {
            let a = coordinate(0.3, 0.7);
            let b = coordinate(-0.4, 0.2);
            let N = ReferenceFrame::inertial();
            let O = Point::fixed();
            let A = N.orient_axis(N.z, 2 * a + 0.3);
            let B = A.orient_axis(A.x, sin(b) + b);
            let P = O.locate(0.8 * A.x);
            rigid_body(P, A, 1, inertia(A, 0.1, 0.2, 0.3));
            let Q = P.locate(0.5 * B.y + 0.1 * A.z);
            rigid_body(Q, B, 0.7, inertia(B, 0.05, 0.02, 0.04, 0.01, 0, 0));
            gravity(-9.81 * N.y);
        }",
        // A cart with a double pendulum, relative angles.
        "fn cart() {
            let x = coordinate(0.1, 0.5);
            let a = coordinate(0.3, -0.4);
            let b = coordinate(-0.2, 0.3);
            let N = ReferenceFrame::inertial();
            let O = Point::fixed();
            let C = O.locate(x * N.x);
            particle(C, 4);
            let A = N.orient_axis(N.z, a);
            let B = A.orient_axis(A.z, b);
            let P = C.locate(-1 * A.y);
            particle(P, 1);
            let Q = P.locate(-0.7 * B.y);
            rigid_body(Q, B, 0.8, inertia(B, 0, 0, 0.02));
            gravity(-9.81 * N.y);
            force(C, -0.5 * x.dt() * N.x);
        }",
    ];
    for src in models {
        // `agree` derives each both ways (small models may keep either by
        // auto, whichever is shorter).
        agree(src);
    }
}

#[test]
fn a_non_tree_falls_back_to_lagrange_and_asking_for_recursive_says_why() {
    // One coordinate moves two places: not a tree.
    let src = "fn shared() {
        let q = coordinate(0.3, 0.0);
        let N = ReferenceFrame::inertial();
        let O = Point::fixed();
        let A = N.orient_axis(N.z, q);
        let P = O.locate(q * N.x + A.y);
        particle(P, 1);
    }";
    let m = parse(src);
    assert_eq!(m.formulation, Formulation::Lagrange);
    assert!(
        m.formulation_reason.contains("moves both"),
        "{}",
        m.formulation_reason
    );
    let err = parse_model(&with_formulation(src, "recursive"), "shared.rs").unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("shared.rs:2:"), "{msg}");
    assert!(msg.contains("needs a kinematic tree"), "{msg}");
}

/// The rhs (straight-line code through the tape) against an LU solve of
/// the evaluated M and f at 30 random states; returns how it solved and at
/// how many of the states M was singular.
fn rhs_solves_what_the_evaluator_solves(
    name: &str,
    src: &str,
    solve: Option<RhsSolve>,
) -> (RhsSolve, usize) {
    use sinew_codegen::optimize::Derivatives;
    use sinew_codegen::optimize::tape::{Registers, Tape};
    let model = parse(src);
    let program = match solve {
        None => Program::build(&model),
        Some(s) => Program::build_solving(&model, Derivatives::Off, s),
    };
    let tape = Tape::new(&program);
    let mut regs = Registers::default();
    let p = model.default_params();
    let mut c = vec![0.0; program.nc];
    tape.run(Kind::Prepare, &[], &[], &[], &p, &mut c, &mut regs)
        .unwrap();
    let ev = model.evaluator();
    let n = model.nq();
    let mut rng = Rng(7);
    let mut singular = 0;
    for _ in 0..30 {
        let q: Vec<f64> = (0..n).map(|_| rng.range(-1.5, 1.5)).collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
        let mut xd = vec![0.0; 2 * n];
        let rc = tape.run(Kind::Rhs, &q, &qd, &c, &[], &mut xd, &mut regs);
        let how = program.rhs_solve;
        let e = match (rc, ev.evaluate(&p, &q, &qd)) {
            (Ok(()), Ok(e)) => e,
            // A configuration where M is singular (a random tree's joint
            // axes lined up); the rhs's pivot tolerance may still pass it.
            (_, Err(_)) => {
                singular += 1;
                continue;
            }
            (rc, e) => panic!("{name} ({how:?}) at q = {q:?}: rhs {rc:?}, evaluator {e:?}"),
        };
        let scale = e.qdd.iter().fold(1.0f64, |s, x| s.max(x.abs()));
        for (i, (a, b)) in xd[n..].iter().zip(&e.qdd).enumerate() {
            assert!(
                (a - b).abs() <= 1e-10 * scale,
                "{name} ({how:?}) qdd[{i}]: {a} vs {b}",
            );
        }
    }
    (program.rhs_solve, singular)
}

#[test]
fn generated_rhs_of_trees_solves_what_the_evaluator_solves() {
    // LDLᵀ (in a fill-reducing order for branched trees) or the
    // articulated-body solve, whichever the program took.
    let dir = support::root().join("tests/reference/trees");
    for name in [
        "branched_tree",
        "planar_chain_6",
        "spatial_chain_6",
        "cart_pendulum",
    ] {
        let src = std::fs::read_to_string(dir.join(format!("{name}.rs"))).unwrap();
        assert_eq!(parse(&src).formulation, Formulation::Recursive, "{name}");
        for solve in [None, Some(RhsSolve::Ldlt), Some(RhsSolve::Articulated)] {
            let (how, singular) = rhs_solves_what_the_evaluator_solves(name, &src, solve);
            assert_eq!(singular, 0, "{name}");
            assert!(solve.is_none_or(|s| s == how), "{name}");
        }
    }
}

#[test]
fn the_articulated_body_solve_takes_long_chains_and_solves_what_lu_solves() {
    // O(n) against the LDLᵀ's O(n³): the longer the chain, the surer the win.
    let src = loaded_spatial_chain(20);
    let how = rhs_solves_what_the_evaluator_solves("spatial chain 20", &src, None);
    assert_eq!(how, (RhsSolve::Articulated, 0), "spatial chain 20");
    let src = sinew_codegen::samples::n_link_chain(12);
    let how = rhs_solves_what_the_evaluator_solves("planar chain 12", &src, None);
    assert_eq!(how, (RhsSolve::Articulated, 0), "planar chain 12");
    // Branched trees with sliders, points off the axes and several
    // coordinates moving one body, as the random trees build them: small,
    // so the articulated solve is asked for.
    let mut by_tree = 0;
    for seed in 0..80 {
        let src = random_tree(seed);
        let Ok(m) = parse_model(&with_formulation(&src, "recursive"), "tree.rs") else {
            continue;
        };
        if m.formulation != Formulation::Recursive {
            continue;
        }
        let src = with_formulation(&src, "recursive");
        let (how, singular) = rhs_solves_what_the_evaluator_solves(
            &format!("random tree {seed}"),
            &src,
            Some(RhsSolve::Articulated),
        );
        assert_eq!(how, RhsSolve::Articulated);
        if singular < 10 {
            by_tree += 1;
        }
    }
    assert!(by_tree >= 50, "only {by_tree} random trees were solved");
}

#[test]
fn random_trees_agree_with_lagrange() {
    let mut recursive = 0;
    for seed in 0..80 {
        let src = random_tree(seed);
        // A joint whose bodies sit on its axis can leave a coordinate with
        // no inertia: a model error, not a tree to compare.
        if parse_model(&with_formulation(&src, "lagrange"), "tree.rs").is_err() {
            continue;
        }
        let rec = parse_model(&with_formulation(&src, "recursive"), "tree.rs");
        match rec {
            Ok(_) => {
                agree(&src);
                recursive += 1;
            }
            // A model the recursion refuses must be refused for a reason.
            Err(e) => assert!(
                e.to_string().contains("needs a kinematic tree"),
                "{e}\n{src}"
            ),
        }
    }
    assert!(
        recursive >= 65,
        "only {recursive} of 80 random trees took the recursion"
    );
}
