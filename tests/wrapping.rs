//! True wrapping: paths over spheres and cylinders against OpenSim 4.6
//! (tests/reference/opensim_wrapping.py), against an independent numerical
//! shortest path (tests/reference/cylinder_shortest_path.py), and against
//! sinew's own derivatives and continuity claims.

mod support;

use support::{fixture, root};

fn nums(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

fn vec_src(frame: &str, p: &[f64]) -> String {
    format!(
        "{:?} * {frame}.x + {:?} * {frame}.y + {:?} * {frame}.z",
        p[0], p[1], p[2]
    )
}

/// The OpenSim fixture's model: a body on a pin about N.z through the
/// origin, a path from a ground point to a body point over one obstacle.
fn pin_model(case: &serde_json::Value) -> sinew_codegen::Model {
    let r = case["radius"].as_f64().unwrap();
    let frame = if case["center_on"] == "arm" { "B" } else { "N" };
    let center = vec_src(frame, &nums(&case["center"]));
    let axis = vec_src(frame, &nums(&case["axis"]));
    let obstacle = if case["kind"] == "sphere" {
        format!("WrappingSphere::new({r:?}, C)")
    } else {
        format!("WrappingCylinder::new({r:?}, C, {axis})")
    };
    let src = format!(
        "fn pin_wrap() {{
            let q = coordinate(0.0, 1.3);
            let N = ReferenceFrame::inertial();
            let O = Point::fixed();
            let B = N.orient_axis(N.z, q);
            rigid_body(O, B, 1.0, inertia(B, 1.0, 1.0, 1.0));
            let C = O.locate({center});
            let A = O.locate({});
            let P = O.locate({});
            let path = {obstacle}.wrap(A, P);
            let length = path.length();
            let moment_arm = path.moment_arm(q);
            let speed = path.lengthening_speed();
            let wraps = path.wraps();
            output(length);
            output(moment_arm);
            output(speed);
            output(wraps);
        }}",
        vec_src("N", &nums(&case["origin"])),
        vec_src("B", &nums(&case["insertion_body"])),
    );
    sinew_codegen::parse_model(&src, "pin_wrap.rs").unwrap_or_else(|e| panic!("{e}"))
}

/// OpenSim drops the wrap within this distance of the collinear tie
/// (|q| ≤ 2.0e-5 rad, measured by the fixture script): there it is wrong.
const OPENSIM_TIE_BAND: f64 = 2.1e-5;

#[test]
fn sphere_and_planar_cylinder_match_opensim() {
    let fx = fixture("wrapping/opensim");
    let qdot = fx["qdot"].as_f64().unwrap();
    let mut worst = [0.0f64; 3];
    let mut beaten = 0;
    for case in fx["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        // OpenSim only approximates the axial rise: loose bounds there.
        let rise = name == "cylinder_rise";
        let (tl, tm) = if rise { (1e-6, 1e-4) } else { (1e-9, 1e-9) };
        let m = pin_model(case);
        let ev = m.evaluator();
        for s in case["samples"].as_array().unwrap() {
            let q = s["q"].as_f64().unwrap();
            let y = ev.evaluate(&[], &[q], &[qdot]).unwrap().outputs;
            let (l, ma, v, w) = (y[0], y[1], y[2], y[3]);
            assert!(y.iter().all(|x| x.is_finite()), "{name} q={q}: {y:?}");
            if name == "sphere_collinear" && q.abs() <= OPENSIM_TIE_BAND {
                // OpenSim takes the straight line through the sphere here;
                // sinew keeps wrapping, continuous with its neighbours.
                let cf = s["closed_form_length"].as_f64().unwrap();
                assert!((l - cf).abs() <= 1e-12, "{name} q={q}: {l} vs {cf}");
                assert_eq!(w, 1.0, "{name} q={q} wraps");
                if (s["length"].as_f64().unwrap() - l).abs() > 1e-3 {
                    beaten += 1;
                }
                continue;
            }
            let want = [
                s["length"].as_f64().unwrap(),
                s["moment_arm"].as_f64().unwrap(),
                s["lengthening_speed"].as_f64().unwrap(),
            ];
            for (k, (got, want, tol)) in [(l, want[0], tl), (ma, want[1], tm), (v, want[2], tm)]
                .into_iter()
                .enumerate()
            {
                let d = (got - want).abs();
                assert!(d <= tol, "{name} q={q} output {k}: {got} vs OpenSim {want}");
                if !rise {
                    worst[k] = worst[k].max(d);
                }
            }
            if let Some(ow) = s["wraps"].as_bool() {
                assert_eq!(w == 1.0, ow, "{name} q={q}: wraps");
            }
        }
    }
    assert!(beaten >= 5, "OpenSim's tie band is in the fixture");
    eprintln!(
        "worst against OpenSim: length {:.1e} m, moment arm {:.1e} m, lengthening speed {:.1e} m/s",
        worst[0], worst[1], worst[2]
    );
}

/// A model with the cylinder and both ends as parameters.
fn cylinder_model(sided: bool) -> sinew_codegen::Model {
    let obstacle = if sided {
        "WrappingCylinder::new(R, C, ux * N.x + uy * N.y + uz * N.z).side(sx * N.x + sy * N.y + sz * N.z)"
    } else {
        "WrappingCylinder::new(R, C, ux * N.x + uy * N.y + uz * N.z)"
    };
    let src = "fn cyl() {
        let q = coordinate(0.0, 0.0);
        kinetic_energy(q.dt().powi(2));
        let R = parameter(0.03);
        let cx = parameter(0.0); let cy = parameter(0.0); let cz = parameter(0.0);
        let ux = parameter(0.0); let uy = parameter(0.0); let uz = parameter(1.0);
        let ax = parameter(-0.1); let ay = parameter(0.02); let az = parameter(0.0);
        let bx = parameter(0.1); let by = parameter(0.0); let bz = parameter(0.0);
        let sx = parameter(0.0); let sy = parameter(1.0); let sz = parameter(0.0);
        let N = ReferenceFrame::inertial();
        let O = Point::fixed();
        let C = O.locate(cx * N.x + cy * N.y + cz * N.z);
        let A = O.locate(ax * N.x + ay * N.y + az * N.z);
        let B = O.locate(bx * N.x + by * N.y + bz * N.z);
        let path = OBSTACLE.wrap(A, B);
        let length = path.length();
        let wraps = path.wraps();
        let arc = path.arc_length();
        let (T1, T2) = path.tangent_points();
        output(length);
        output(wraps);
        output(arc);
        output(\"t1x\", T1.pos_from(O).dot(N.x));
        output(\"t1y\", T1.pos_from(O).dot(N.y));
        output(\"t1z\", T1.pos_from(O).dot(N.z));
        output(\"t2x\", T2.pos_from(O).dot(N.x));
        output(\"t2y\", T2.pos_from(O).dot(N.y));
        output(\"t2z\", T2.pos_from(O).dot(N.z));
    }"
    .replace("OBSTACLE", obstacle);
    sinew_codegen::parse_model(&src, "cyl.rs").unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn cylinder_matches_a_numerical_shortest_path() {
    let path = root().join("tests/reference/wrapping/cylinder.json");
    if !path.exists() {
        panic!("missing fixture {}", path.display());
    }
    let fx = fixture("wrapping/cylinder");
    let m = cylinder_model(false);
    let ev = m.evaluator();
    let (mut worst_l, mut worst_t, mut n_wrap) = (0.0f64, 0.0f64, 0);
    for (k, c) in fx["cases"].as_array().unwrap().iter().enumerate() {
        let mut p = vec![c["radius"].as_f64().unwrap()];
        for key in ["center", "axis", "a", "b"] {
            p.extend(nums(&c[key]));
        }
        p.extend([0.0, 1.0, 0.0]);
        let y = ev.evaluate(&p, &[0.0], &[0.0]).unwrap().outputs;
        let want = c["length"].as_f64().unwrap();
        let kind = c["kind"].as_str().unwrap_or("");
        assert!(
            (y[0] - want).abs() <= 1e-9,
            "case {k} ({kind}): length {} vs {want}",
            y[0]
        );
        worst_l = worst_l.max((y[0] - want).abs());
        let wraps = c["wraps"].as_bool().unwrap();
        assert_eq!(y[1] == 1.0, wraps, "case {k} ({kind}): wraps");
        if wraps {
            n_wrap += 1;
            let arc = c["arc_length"].as_f64().unwrap();
            assert!(
                (y[2] - arc).abs() <= 1e-8,
                "case {k}: arc {} vs {arc}",
                y[2]
            );
            for (i, t) in nums(&c["t1"]).into_iter().chain(nums(&c["t2"])).enumerate() {
                assert!(
                    (y[3 + i] - t).abs() <= 1e-12,
                    "case {k} tangent {i}: {} vs {t}",
                    y[3 + i]
                );
                worst_t = worst_t.max((y[3 + i] - t).abs());
            }
        }
    }
    assert!(n_wrap > 50, "the fixture exercises wrapping");
    eprintln!(
        "worst against the numerical shortest path: length {worst_l:.1e} m, tangent points {worst_t:.1e} m"
    );
}

/// The pin model of one OpenSim case, by name.
fn opensim_case(name: &str) -> serde_json::Value {
    let fx = fixture("wrapping/opensim");
    fx["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no case {name}"))
        .clone()
}

/// (length, moment arm, lengthening speed, wraps) of a pin model at q.
fn at(ev: &sinew_codegen::model::ModelEvaluator, q: f64, qd: f64) -> [f64; 4] {
    let y = ev.evaluate(&[], &[q], &[qd]).unwrap().outputs;
    [y[0], y[1], y[2], y[3]]
}

/// The q in [lo, hi] where `wraps` changes, to the last bit.
fn switch_point(ev: &sinew_codegen::model::ModelEvaluator, mut lo: f64, mut hi: f64) -> (f64, f64) {
    let w0 = at(ev, lo, 0.0)[3];
    assert_ne!(w0, at(ev, hi, 0.0)[3], "no switch in [{lo}, {hi}]");
    loop {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            return (lo, hi);
        }
        if at(ev, mid, 0.0)[3] == w0 {
            lo = mid
        } else {
            hi = mid
        }
    }
}

#[test]
fn onset_and_lift_off_are_c1_and_never_nan() {
    let ev = pin_model(&opensim_case("sphere_partial")).evaluator();
    // Scan for every contact change over a turn.
    let n = 4000;
    let qs: Vec<f64> = (0..=n)
        .map(|k| -std::f64::consts::PI + 2.0 * std::f64::consts::PI * k as f64 / n as f64)
        .collect();
    let mut switches = 0;
    for w in qs.windows(2) {
        if at(&ev, w[0], 0.0)[3] == at(&ev, w[1], 0.0)[3] {
            continue;
        }
        switches += 1;
        let (lo, hi) = switch_point(&ev, w[0], w[1]);
        let (a, b) = (at(&ev, lo, 0.0), at(&ev, hi, 0.0));
        // Length continuous, moment arm continuous: the grazing path is both
        // the straight one and the wrapped one.
        assert!(
            (a[0] - b[0]).abs() <= 1e-14,
            "length jumps at {lo}: {a:?} {b:?}"
        );
        assert!(
            (a[1] - b[1]).abs() <= 1e-7,
            "moment arm jumps at {lo}: {a:?} {b:?}"
        );
        // No band of wrong values: a dense sweep across the switch agrees
        // with a smooth interpolation of its neighbours.
        let h = 1e-7;
        for k in -50..=50 {
            let q = lo + h * k as f64 / 50.0;
            let y = at(&ev, q, 1.0);
            assert!(y.iter().all(|x| x.is_finite()), "q={q}: {y:?}");
            let predicted = a[0] - a[1] * (q - lo);
            assert!(
                (y[0] - predicted).abs() <= 1e-12,
                "q={q}: {} vs {predicted}",
                y[0]
            );
        }
    }
    assert_eq!(switches, 2, "one onset and one lift-off over a turn");
}

#[test]
fn collinear_tie_flips_side_with_continuous_length() {
    let ev = pin_model(&opensim_case("sphere_collinear")).evaluator();
    let zero = at(&ev, 0.0, 1.0);
    assert!(zero.iter().all(|x| x.is_finite()), "{zero:?}");
    for eps in [1e-3, 1e-6, 1e-9, 1e-12] {
        let (m, p) = (at(&ev, -eps, 1.0), at(&ev, eps, 1.0));
        assert!(
            (m[0] - p[0]).abs() <= 1e-9 * eps.max(1e-6),
            "length at ±{eps}"
        );
        assert_eq!((m[3], p[3]), (1.0, 1.0));
        // The path jumps from one side to the other: so does its moment arm.
        assert!(
            (m[1] - p[1]).abs() > 1e-2,
            "moment arm at ±{eps}: {} {}",
            m[1],
            p[1]
        );
        assert!((m[1] + p[1]).abs() <= 1e-6, "symmetric: {} {}", m[1], p[1]);
    }
}

#[test]
fn an_end_inside_the_obstacle_goes_straight() {
    let case = opensim_case("sphere_inside");
    let ev = pin_model(&case).evaluator();
    let (c, r) = (nums(&case["center"]), case["radius"].as_f64().unwrap());
    let (a, pb) = (nums(&case["origin"]), nums(&case["insertion_body"]));
    let mut inside = 0;
    for k in 0..=2000 {
        let q = -1.0 + k as f64 / 1000.0;
        let b = [
            pb[0] * q.cos() - pb[1] * q.sin(),
            pb[0] * q.sin() + pb[1] * q.cos(),
            pb[2],
        ];
        let d2: f64 = (0..3).map(|i| (b[i] - c[i]).powi(2)).sum();
        let y = at(&ev, q, 1.0);
        assert!(y.iter().all(|x| x.is_finite()), "q={q}: {y:?}");
        if d2 < r * r {
            inside += 1;
            assert_eq!(y[3], 0.0, "q={q}: wraps while the end is inside");
            let straight: f64 = (0..3).map(|i| (b[i] - a[i]).powi(2)).sum::<f64>().sqrt();
            assert!((y[0] - straight).abs() <= 1e-15, "q={q}");
        }
    }
    assert!(inside > 100);
    // The entry, located by bisection on |b − c|² − R²: just inside the
    // path is the chord (no contact), just outside it may wrap, so the
    // length may jump there (OpenSim's convention); finite on both sides.
    let d2 = |q: f64| {
        let b = [
            pb[0] * q.cos() - pb[1] * q.sin(),
            pb[0] * q.sin() + pb[1] * q.cos(),
            pb[2],
        ];
        (0..3).map(|i| (b[i] - c[i]).powi(2)).sum::<f64>() - r * r
    };
    let (mut lo, mut hi) = (0.0, 1.0); // inside at 0, outside at 1
    assert!(d2(lo) < 0.0 && d2(hi) > 0.0);
    while hi - lo > 1e-15 {
        let mid = 0.5 * (lo + hi);
        if d2(mid) < 0.0 { lo = mid } else { hi = mid }
    }
    let (inner, outer) = (at(&ev, lo, 1.0), at(&ev, hi, 1.0));
    assert_eq!(inner[3], 0.0);
    assert!(inner.iter().chain(&outer).all(|x| x.is_finite()));
    assert!(outer[0] >= inner[0] - 1e-15, "the chord is never longer");
}

/// elbow_wrap's moment arms are −∂L/∂q: against central differences of its
/// own lengths, away from contact changes.
#[test]
fn moment_arms_are_minus_dl_dq_and_speeds_follow() {
    let m = support::load_model("elbow_wrap");
    let ev = m.evaluator();
    let names: Vec<&str> = m.outputs.iter().map(|o| o.name.as_str()).collect();
    let idx = |n: &str| names.iter().position(|x| *x == n).unwrap();
    let p = m.default_params();
    let out = |q: &[f64]| ev.evaluate(&p, q, &[0.0, 0.0]).unwrap().outputs;
    let mut rng = 0x2545_F491_4F6C_DD1Du64;
    let mut unit = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut checked = 0;
    for _ in 0..300 {
        let q = [-0.5 + 1.5 * unit(), 0.05 + 2.4 * unit()];
        let h = 1e-6;
        let y = out(&q);
        let (mut wp, mut wm) = (q, q);
        wp[1] += h;
        wm[1] -= h;
        let (yp, ym) = (out(&wp), out(&wm));
        let same = |a: &[f64], b: &[f64]| {
            a[idx("flexor_wraps")] == b[idx("flexor_wraps")]
                && a[idx("extensor_wraps")] == b[idx("extensor_wraps")]
        };
        if !(same(&y, &yp) && same(&y, &ym)) {
            continue; // an event within the stencil
        }
        for (len, arm) in [
            ("flexor_length", "flexor_arm_elbow"),
            ("extensor_length", "extensor_arm_elbow"),
        ] {
            let fd = -(yp[idx(len)] - ym[idx(len)]) / (2.0 * h);
            assert!(
                (fd - y[idx(arm)]).abs() <= 1e-7,
                "{arm} at {q:?}: {} vs central difference {fd}",
                y[idx(arm)]
            );
        }
        checked += 1;
    }
    assert!(checked > 200, "{checked} states away from events");
}

#[test]
fn pin_lengthening_speed_is_minus_moment_arm_times_speed() {
    for name in ["sphere_partial", "sphere_on_body", "cylinder_rise"] {
        let ev = pin_model(&opensim_case(name)).evaluator();
        for k in 0..200 {
            let q = -3.0 + 0.03 * k as f64;
            let qd = 0.5 + 0.01 * k as f64;
            let y = at(&ev, q, qd);
            assert!(
                (y[2] + y[1] * qd).abs() <= 1e-15 * qd.abs().max(1.0),
                "{name} q={q}"
            );
        }
    }
}

#[test]
fn a_prescribed_side_takes_the_other_way_round_when_the_short_way_is_barred() {
    // Side vectors towards and away from the short arc's middle: the path
    // keeps its shorter side, or goes the other way round (the fixture's
    // other_side_length, from the same numerical minimization).
    let fx = fixture("wrapping/cylinder");
    let ev = cylinder_model(true).evaluator();
    let mut n = 0;
    for (k, c) in fx["cases"].as_array().unwrap().iter().enumerate() {
        if !c["wraps"].as_bool().unwrap() || c["kind"] == "tie" {
            continue;
        }
        let (ctr, u) = (nums(&c["center"]), nums(&c["axis"]));
        let unit_perp = |p: &[f64]| {
            let r: Vec<f64> = (0..3).map(|i| p[i] - ctr[i]).collect();
            let z: f64 = (0..3).map(|i| r[i] * u[i]).sum();
            let v: Vec<f64> = (0..3).map(|i| r[i] - z * u[i]).collect();
            let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            v.into_iter().map(|x| x / n).collect::<Vec<_>>()
        };
        let (ua, ub) = (unit_perp(&nums(&c["a"])), unit_perp(&nums(&c["b"])));
        let mid: Vec<f64> = (0..3).map(|i| ua[i] + ub[i]).collect();
        for (sign, key) in [(1.0, "length"), (-1.0, "other_side_length")] {
            let mut p = vec![c["radius"].as_f64().unwrap()];
            for key in ["center", "axis", "a", "b"] {
                p.extend(nums(&c[key]));
            }
            p.extend(mid.iter().map(|m| sign * m));
            let y = ev.evaluate(&p, &[0.0], &[0.0]).unwrap().outputs;
            let want = c[key].as_f64().unwrap();
            assert!(
                (y[0] - want).abs() <= 1e-9,
                "case {k} side {sign}: {} vs {key} {want}",
                y[0]
            );
            assert_eq!(y[1], 1.0);
        }
        n += 1;
    }
    assert!(n > 100);
}

#[test]
fn a_sphere_side_vector_picks_the_way_round() {
    // The sphere_partial geometry at wrapping angles, with the side vector
    // towards or away from the short arc's middle: the long way round is
    // la + lb + R(2π − γ − α − β).
    let case = opensim_case("sphere_partial");
    let (r, a, pb) = (
        case["radius"].as_f64().unwrap(),
        nums(&case["origin"]),
        nums(&case["insertion_body"]),
    );
    let model = |side: [f64; 3]| {
        let src = format!(
            "fn sided() {{
                let q = coordinate(0.0, 0.0);
                let N = ReferenceFrame::inertial();
                let O = Point::fixed();
                let B = N.orient_axis(N.z, q);
                rigid_body(O, B, 1.0, inertia(B, 1.0, 1.0, 1.0));
                let A = O.locate({});
                let P = O.locate({});
                let path = WrappingSphere::new({r:?}, O).side({}).wrap(A, P);
                output(\"length\", path.length());
            }}",
            vec_src("N", &a),
            vec_src("B", &pb),
            vec_src("N", &side)
        );
        sinew_codegen::parse_model(&src, "sided.rs").unwrap()
    };
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut n = 0;
    for s in case["samples"].as_array().unwrap() {
        if s["wraps"].as_bool() != Some(true) {
            continue;
        }
        let q = s["q"].as_f64().unwrap();
        let b = [
            pb[0] * q.cos() - pb[1] * q.sin(),
            pb[0] * q.sin() + pb[1] * q.cos(),
            pb[2],
        ];
        let (na, nb) = (norm(&a), norm(&b));
        let mid: Vec<f64> = (0..3).map(|i| a[i] / na + b[i] / nb).collect();
        let dot: f64 = (0..3).map(|i| a[i] * b[i]).sum();
        let gamma = (dot / (na * nb)).acos();
        let (la, lb) = ((na * na - r * r).sqrt(), (nb * nb - r * r).sqrt());
        let long =
            la + lb + r * (2.0 * std::f64::consts::PI - gamma - (r / na).acos() - (r / nb).acos());
        for (sign, want) in [(1.0, s["length"].as_f64().unwrap()), (-1.0, long)] {
            let m = model([sign * mid[0], sign * mid[1], sign * mid[2]]);
            let y = m.evaluate(&[], &[q], &[0.0]).unwrap().outputs[0];
            assert!(
                (y - want).abs() <= 1e-12,
                "q={q} side {sign}: {y} vs {want}"
            );
        }
        n += 1;
        if n == 20 {
            break;
        }
    }
    assert_eq!(n, 20);
}
