//! Model sources written by program, for scaling tests and benchmarks.

/// An N-link planar pendulum: link i hangs from link i−1 by a relative angle
/// q_i, each link a rigid body (mass m_i at its middle, inertia I_i), gravity
/// along −N.y, and a spring muscle from a ground point to the chain's tip.
pub fn n_link_chain(n: usize) -> String {
    chain(n, "n_link_chain", false)
}

/// The same chain in 3-D: joint i turns about the x, y, z axis of link i−1
/// in turn, and each link's inertia is a full diagonal (I_i/4, I_i, I_i).
pub fn spatial_chain(n: usize) -> String {
    chain(n, "spatial_chain", true)
}

fn chain(n: usize, name: &str, spatial: bool) -> String {
    let axis = |i: usize| {
        if spatial {
            ["x", "y", "z"][(i - 1) % 3]
        } else {
            "z"
        }
    };
    let mut s = format!("fn {name}() {{\n");
    for i in 1..=n {
        s.push_str(&format!(
            "    let q{i} = coordinate({:.2}, 0.0);\n",
            0.1 * i as f64
        ));
    }
    for i in 1..=n {
        s.push_str(&format!("    let l{i} = parameter(1.0);\n    let m{i} = parameter(1.0);\n    let I{i} = parameter(0.08);\n"));
    }
    s.push_str("    let g = parameter(9.81);\n    let k = parameter(100.0);\n    let L0 = parameter(1.0);\n");
    s.push_str("    let N = ReferenceFrame::inertial();\n    let O = Point::fixed();\n");
    let mut frame = "N".to_string();
    let mut joint = "O".to_string();
    for i in 1..=n {
        s.push_str(&format!(
            "    let A{i} = {frame}.orient_axis({frame}.{}, q{i});\n",
            axis(i)
        ));
        s.push_str(&format!(
            "    let G{i} = {joint}.locate(l{i} / 2 * A{i}.x);\n"
        ));
        s.push_str(&format!("    let P{i} = {joint}.locate(l{i} * A{i}.x);\n"));
        let inertia = if spatial {
            format!("I{i} / 4, I{i}, I{i}")
        } else {
            format!("0, 0, I{i}")
        };
        s.push_str(&format!(
            "    rigid_body(G{i}, A{i}, m{i}, inertia(A{i}, {inertia}));\n"
        ));
        frame = format!("A{i}");
        joint = format!("P{i}");
    }
    s.push_str("    gravity(-g * N.y);\n");
    s.push_str("    let C = O.locate(0.5 * N.x + 0.5 * N.y);\n");
    s.push_str(&format!("    let L = {joint}.pos_from(C).magnitude();\n"));
    s.push_str("    linear_spring(k, L, L0);\n    output(L);\n}\n");
    s
}
