// Two rigid links under gravity, a linear-spring muscle from the ground to
// the second link (with a damper along it), and a damper in the elbow.
fn double_pendulum() {
    let q1 = coordinate(0.5, 0.0); // shoulder angle, from N.x about N.z
    let q2 = coordinate(0.3, 0.1); // elbow angle, relative

    let l1 = parameter(1.0);
    let l2 = parameter(0.8);
    let m1 = parameter(1.0);
    let m2 = parameter(0.7);
    let I1 = parameter(0.1); // central inertias about the joint axis
    let I2 = parameter(0.05);
    let g = parameter(9.81);
    let k = parameter(50.0); // muscle stiffness
    let L0 = parameter(1.2); // muscle rest length
    let cx = parameter(0.5); // muscle origin on the ground
    let cy = parameter(0.8);
    let d = parameter(0.6); // insertion along link 2
    let c = parameter(0.3); // muscle damping
    let b = parameter(0.1); // elbow damping

    let N = ReferenceFrame::inertial();
    let A = N.orient_axis(N.z, q1);
    let B = A.orient_axis(A.z, q2);

    let O = Point::fixed();
    let P1 = O.locate(l1 * A.x);
    let G1 = O.locate(l1 / 2 * A.x);
    let G2 = P1.locate(l2 / 2 * B.x);

    rigid_body(G1, A, m1, inertia(A, 0, 0, I1));
    rigid_body(G2, B, m2, inertia(B, 0, 0, I2));
    gravity(-g * N.y);

    let C = O.locate(cx * N.x + cy * N.y);
    let D = P1.locate(d * B.x);
    let L = D.pos_from(C).magnitude();
    linear_spring(k, L, L0);
    linear_damper(c, L);

    // The elbow damper: equal and opposite torques on the two links.
    torque(B, -b * q2.dt() * N.z);
    torque(A, b * q2.dt() * N.z);
    output(L);
}
