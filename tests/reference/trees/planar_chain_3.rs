// A chain of 3 links hanging from a fixed pivot, each link turned from its
// parent by a relative angle about z; a ground-to-tip spring muscle with a
// damper along it, and a damper in joint 2 (equal and opposite torques).
fn planar_chain_3() {
    let q1 = coordinate(-1.2, 0.1); // joint 1, from N.x about N.z
    let q2 = coordinate(0.4, -0.2); // joint 2, relative to link 1
    let q3 = coordinate(-0.3, 0.3); // joint 3, relative to link 2

    let l1 = parameter(1.0);
    let l2 = parameter(0.8);
    let l3 = parameter(0.6);
    let m1 = parameter(1.2);
    let m2 = parameter(0.9);
    let m3 = parameter(0.6);
    let I1 = parameter(0.1); // central inertia about the joint axis
    let I2 = parameter(0.048);
    let I3 = parameter(0.018);
    let g = parameter(9.81);
    let k = parameter(40.0); // muscle stiffness
    let L0 = parameter(1.0); // muscle rest length
    let cx = parameter(0.6); // muscle origin on the ground
    let cy = parameter(0.3);
    let c = parameter(0.25); // muscle damping
    let b = parameter(0.08); // joint-2 damping

    let N = ReferenceFrame::inertial();
    let A1 = N.orient_axis(N.z, q1);
    let A2 = A1.orient_axis(A1.z, q2);
    let A3 = A2.orient_axis(A2.z, q3);

    let O = Point::fixed();
    let G1 = O.locate(l1 / 2 * A1.x);
    let P1 = O.locate(l1 * A1.x);
    let G2 = P1.locate(l2 / 2 * A2.x);
    let P2 = P1.locate(l2 * A2.x);
    let G3 = P2.locate(l3 / 2 * A3.x);
    let P3 = P2.locate(l3 * A3.x);

    rigid_body(G1, A1, m1, inertia(A1, 0, 0, I1));
    rigid_body(G2, A2, m2, inertia(A2, 0, 0, I2));
    rigid_body(G3, A3, m3, inertia(A3, 0, 0, I3));
    gravity(-g * N.y);

    let C = O.locate(cx * N.x + cy * N.y);
    let L = P3.pos_from(C).magnitude();
    linear_spring(k, L, L0);
    linear_damper(c, L);

    torque(A2, -b * q2.dt() * N.z);
    torque(A1, b * q2.dt() * N.z);

    output(L);
    output("tip_height", P3.pos_from(O).dot(N.y));
}
