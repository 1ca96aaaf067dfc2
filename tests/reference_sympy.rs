//! M, f, q̈, T, V and the outputs against SymPy 1.14's LagrangesMethod at 200
//! random states and parameter sets per model (tests/reference/*.json, made
//! by tests/reference/sympy_reference.py).

mod support;

use support::{close, fixture, load_model};

const TOL: f64 = 1e-11;

fn check(name: &str) {
    check_against(&load_model(name), &fixture(name), name);
}

/// A relative-angle tree of tests/reference/trees/, derived with the given
/// formulation, against its SymPy fixture (KanesMethod, which gives
/// LagrangesMethod's M and f; tests/reference/sympy_trees.py).
fn check_tree(name: &str, formulation: &str) {
    let dir = support::root().join("tests/reference/trees");
    let src = std::fs::read_to_string(dir.join(format!("{name}.rs"))).unwrap();
    let open = src.find('{').unwrap();
    let src = format!(
        "{}{{\n    formulation(\"{formulation}\");{}",
        &src[..open],
        &src[open + 1..]
    );
    let model =
        sinew_codegen::parse_model(&src, &format!("{name}.rs")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(model.formulation.name(), formulation);
    let text = std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap();
    let fx: serde_json::Value = serde_json::from_str(&text).unwrap();
    check_against(&model, &fx, &format!("{name} ({formulation})"));
}

fn check_against(model: &sinew_codegen::Model, fx: &serde_json::Value, name: &str) {
    let names: Vec<&str> = fx["coordinates"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let mine: Vec<&str> = model.coordinates.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, mine, "coordinate order");
    let pnames: Vec<&str> = fx["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let mine: Vec<&str> = model.parameters.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(pnames, mine, "parameter order");
    let ev = model.evaluator();
    let n = model.nq();
    let nums = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let mut worst: f64 = 0.0;
    let points = fx["points"].as_array().unwrap();
    assert!(points.len() >= 200);
    for (k, p) in points.iter().enumerate() {
        let q = nums(&p["q"]);
        let qd = nums(&p["qd"]);
        let params: Vec<f64> = pnames
            .iter()
            .map(|n| p["params"][n].as_f64().unwrap())
            .collect();
        let e = ev
            .evaluate(&params, &q, &qd)
            .unwrap_or_else(|err| panic!("{name} point {k}: {err}"));
        let mut pairs: Vec<(String, f64, f64)> = Vec::new();
        let m_ref: Vec<f64> = p["M"].as_array().unwrap().iter().flat_map(nums).collect();
        assert_eq!(m_ref.len(), n * n);
        for (i, (a, b)) in e.mass_matrix.iter().zip(&m_ref).enumerate() {
            pairs.push((format!("M[{i}]"), *a, *b));
        }
        // Lengths and names first: a zip would silently compare a prefix.
        assert_eq!(nums(&p["f"]).len(), n, "{name}: f length");
        assert_eq!(nums(&p["qdd"]).len(), n, "{name}: qdd length");
        let out_names: Vec<&String> = p["outputs"].as_object().unwrap().keys().collect();
        let mut mine: Vec<&String> = model.outputs.iter().map(|o| &o.name).collect();
        let mut theirs = out_names.clone();
        mine.sort();
        theirs.sort();
        assert_eq!(mine, theirs, "{name}: output names");
        for (i, (a, b)) in e.forcing.iter().zip(nums(&p["f"])).enumerate() {
            pairs.push((format!("f[{i}]"), *a, b));
        }
        for (i, (a, b)) in e.qdd.iter().zip(nums(&p["qdd"])).enumerate() {
            pairs.push((format!("qdd[{i}]"), *a, b));
        }
        pairs.push(("T".into(), e.kinetic_energy, p["T"].as_f64().unwrap()));
        pairs.push(("V".into(), e.potential_energy, p["V"].as_f64().unwrap()));
        for (o, y) in model.outputs.iter().zip(&e.outputs) {
            pairs.push((o.name.clone(), *y, p["outputs"][&o.name].as_f64().unwrap()));
        }
        for (what, got, want) in pairs {
            assert!(
                close(got, want, TOL),
                "{name} point {k}: {what} = {got}, SymPy {want}"
            );
            worst = worst.max((got - want).abs() / want.abs().max(1.0));
        }
    }
    // The README's "measured worst case" is this line
    // (`cargo test -p sinew-codegen --test reference_sympy -- --nocapture`).
    eprintln!("{name}: worst |sinew - SymPy| / max(1, |SymPy|) = {worst:.1e}");
}

#[test]
fn seed_sphere_muscle_matches_sympy() {
    check("sphere_muscle");
}

#[test]
fn double_pendulum_matches_sympy() {
    check("double_pendulum");
}

#[test]
fn cylinder_muscle_matches_sympy() {
    check("cylinder_muscle");
}

#[test]
fn seed_declares_the_seed_names() {
    let m = load_model("sphere_muscle");
    let names: Vec<&str> = m.parameters.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(
        names,
        ["R", "m", "k", "L0", "Ax", "Ay", "Az", "Bx", "By", "Bz"]
    );
    assert_eq!(m.outputs[0].name, "L_tot");
}

#[test]
fn seed_tangent_points_are_proven_on_the_sphere() {
    // R·unit(A) is on the sphere for every parameter value, so no run-time
    // surface constraint is left behind: only the three declared ones.
    let m = load_model("sphere_muscle");
    assert_eq!(m.constraints.len(), 3);
}

#[test]
fn seed_mass_matrix_is_a_particle_on_a_sphere() {
    let m = load_model("sphere_muscle");
    // The mass matrix of a particle on a sphere: diag(m R², m R² sin²θ).
    let e = m
        .evaluate(&m.default_params(), &[0.7, 0.1], &[0.0, 0.0])
        .unwrap();
    assert!(close(e.mass_matrix[0], 1.0, 1e-14));
    assert!(close(e.mass_matrix[3], 0.7f64.sin().powi(2), 1e-14));
    assert_eq!(e.mass_matrix[1], 0.0);
}

#[test]
fn rigid_body_3d_matches_sympy() {
    // Body-fixed XYZ angles, a full inertia tensor, a force and a damper.
    check("rigid_body_3d");
}

#[test]
fn kitchen_sink_matches_sympy() {
    // Every scalar function of the language (piecewise, atan2, exp, ln, abs,
    // tan, asin, acos, powf, …), body-fixed ZXZ angles, a damper and a force.
    check("kitchen_sink");
}

#[test]
fn spring_matches_sympy() {
    // Explicit energies, no parameters and no outputs.
    check("spring");
}

/// A model whose outputs are a geodesic's length and end vectors between two
/// fixed points, written with literal numbers.
fn geodesic_model(surface: &str, p1: &[f64], p2: &[f64]) -> sinew_codegen::Model {
    let v = |p: &[f64]| format!("{:?} * N.x + {:?} * N.y + {:?} * N.z", p[0], p[1], p[2]);
    let src = format!(
        "fn geodesic() {{
            let q = coordinate(0.0, 0.0);
            kinetic_energy(q.dt().powi(2));
            let N = ReferenceFrame::inertial();
            let O = Point::fixed();
            let s = {surface};
            let P1 = O.locate({});
            let P2 = O.locate({});
            let length = s.geodesic_length(P1, P2);
            let (v1, v2) = s.geodesic_end_vectors(P1, P2);
            output(length);
            output(\"v1x\", v1.dot(N.x)); output(\"v1y\", v1.dot(N.y)); output(\"v1z\", v1.dot(N.z));
            output(\"v2x\", v2.dot(N.x)); output(\"v2y\", v2.dot(N.y)); output(\"v2z\", v2.dot(N.z));
        }}",
        v(p1),
        v(p2)
    );
    sinew_codegen::parse_model(&src, "geodesic.rs").unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn geodesic_lengths_and_end_vectors_match_sympy() {
    let fx = fixture("geodesic_end_vectors");
    let nums = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    for (kind, ctor) in [
        ("sphere", "WrappingSphere::new({r}, O)"),
        ("cylinder", "WrappingCylinder::new({r}, O, N.z)"),
    ] {
        for (k, rec) in fx[kind].as_array().unwrap().iter().enumerate() {
            let r = rec["r"].as_f64().unwrap();
            let surface = ctor.replace("{r}", &format!("{r:?}"));
            let m = geodesic_model(&surface, &nums(&rec["p1"]), &nums(&rec["p2"]));
            let e = m.evaluate(&[], &[0.0], &[0.0]).unwrap();
            let want: Vec<f64> = std::iter::once(rec["length"].as_f64().unwrap())
                .chain(nums(&rec["v1"]))
                .chain(nums(&rec["v2"]))
                .collect();
            assert_eq!(e.outputs.len(), want.len(), "{kind} {k}: outputs");
            for (i, (a, b)) in e.outputs.iter().zip(&want).enumerate() {
                // The inputs are the fixture's points rounded to f64: 1e-12.
                assert!(
                    close(*a, *b, 1e-12),
                    "{kind} {k} output {i}: {a} vs SymPy {b}"
                );
            }
        }
    }
}

#[test]
fn relative_angle_trees_match_sympy_by_both_derivations() {
    for name in [
        "planar_chain_3",
        "planar_chain_6",
        "spatial_chain_3",
        "spatial_chain_6",
        "branched_tree",
        "cart_pendulum",
    ] {
        for formulation in ["recursive", "lagrange"] {
            check_tree(name, formulation);
        }
    }
}
