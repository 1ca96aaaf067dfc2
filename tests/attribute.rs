//! `#[sinew::model]` on the seed and the double pendulum (from their model
//! files) and on an inline model, run and compared with SymPy.

#[sinew::model(file = "models/sphere_muscle.rs")]
pub struct Seed;

#[sinew::model(file = "models/double_pendulum.rs")]
pub struct Pendulum2;

/// An inline model: a particle on a spring in a plane.
#[sinew::model]
fn planar_spring() {
    let x = coordinate(1.0, 0.0);
    let y = coordinate(0.0, 0.5);
    let m = parameter(2.0);
    let k = parameter(8.0);
    let N = ReferenceFrame::inertial();
    let O = Point::fixed();
    let P = O.locate(x * N.x + y * N.y);
    particle(P, m);
    let r = P.pos_from(O).magnitude();
    linear_spring(k, r, 0);
    output(r);
}

fn fixture(name: &str) -> serde_json::Value {
    let p = format!(
        "{}/../tests/reference/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    );
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-11 * b.abs().max(1.0)
}

macro_rules! against_sympy {
    ($ty:ty, $name:literal, $np:literal) => {{
        let fx = fixture($name);
        let pnames: Vec<&str> = fx["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert_eq!(<$ty>::PARAMETERS.to_vec(), pnames);
        for p in fx["points"].as_array().unwrap() {
            let nums = |v: &serde_json::Value| -> Vec<f64> {
                v.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            };
            let params: [f64; $np] = pnames
                .iter()
                .map(|n| p["params"][n].as_f64().unwrap())
                .collect::<Vec<_>>()
                .try_into()
                .unwrap();
            let q = nums(&p["q"]);
            let qd = nums(&p["qd"]);
            let x = [q[0], q[1], qd[0], qd[1]];
            let c = <$ty>::prepare(&params);
            let xd = <$ty>::rhs(0.0, &x, &[], &c).unwrap();
            for (a, b) in xd[2..].iter().zip(nums(&p["qdd"])) {
                assert!(close(*a, b), "{} qdd {a} vs {b}", $name);
            }
            let m = <$ty>::mass_matrix(&[q[0], q[1]], &c).unwrap();
            let mref: Vec<f64> = p["M"]
                .as_array()
                .unwrap()
                .iter()
                .flat_map(|r| nums(r))
                .collect();
            for (a, b) in m.iter().zip(&mref) {
                assert!(close(*a, *b), "{} M {a} vs {b}", $name);
            }
            let e = <$ty>::energy(&x, &c).unwrap();
            assert!(close(
                e,
                p["T"].as_f64().unwrap() + p["V"].as_f64().unwrap()
            ));
        }
    }};
}

#[test]
fn seed_by_attribute_matches_sympy() {
    against_sympy!(Seed, "sphere_muscle", 10);
}

#[test]
fn double_pendulum_by_attribute_matches_sympy() {
    against_sympy!(Pendulum2, "double_pendulum", 14);
}

#[test]
fn inline_model_runs() {
    // A free particle on a zero-length spring: q̈ = −(k/m) q.
    let c = PlanarSpring::prepare(&PlanarSpring::DEFAULTS);
    let xd = PlanarSpring::rhs(0.0, &PlanarSpring::INITIAL_STATE, &[], &c).unwrap();
    assert_eq!(xd[1], 0.5);
    assert!((xd[2] + 4.0).abs() < 1e-12);
    assert_eq!(
        PlanarSpring::outputs(&PlanarSpring::INITIAL_STATE, &[], &c).unwrap(),
        [1.0]
    );
    assert_eq!(<PlanarSpring as sinew::System>::NAME, "planar_spring");
}
