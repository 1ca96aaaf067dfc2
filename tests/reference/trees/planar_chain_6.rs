// A chain of 6 links hanging from a fixed pivot, each link turned from its
// parent by a relative angle about z; a ground-to-tip spring muscle with a
// damper along it, and a damper in joint 2 (equal and opposite torques).
fn planar_chain_6() {
    let q1 = coordinate(-1.4, 0.2); // joint 1, from N.x about N.z
    let q2 = coordinate(0.3, -0.1); // joint 2, relative to link 1
    let q3 = coordinate(-0.25, 0.15); // joint 3, relative to link 2
    let q4 = coordinate(0.2, -0.3); // joint 4, relative to link 3
    let q5 = coordinate(0.35, 0.05); // joint 5, relative to link 4
    let q6 = coordinate(-0.15, 0.25); // joint 6, relative to link 5

    let l1 = parameter(0.5);
    let l2 = parameter(0.45);
    let l3 = parameter(0.4);
    let l4 = parameter(0.35);
    let l5 = parameter(0.3);
    let l6 = parameter(0.25);
    let m1 = parameter(1.5);
    let m2 = parameter(1.3);
    let m3 = parameter(1.1);
    let m4 = parameter(0.9);
    let m5 = parameter(0.7);
    let m6 = parameter(0.5);
    let I1 = parameter(0.031); // central inertia about the joint axis
    let I2 = parameter(0.022);
    let I3 = parameter(0.015);
    let I4 = parameter(0.0092);
    let I5 = parameter(0.0053);
    let I6 = parameter(0.0026);
    let g = parameter(9.81);
    let k = parameter(30.0); // muscle stiffness
    let L0 = parameter(1.5); // muscle rest length
    let cx = parameter(0.8); // muscle origin on the ground
    let cy = parameter(-0.4);
    let c = parameter(0.2); // muscle damping
    let b = parameter(0.05); // joint-2 damping

    let N = ReferenceFrame::inertial();
    let A1 = N.orient_axis(N.z, q1);
    let A2 = A1.orient_axis(A1.z, q2);
    let A3 = A2.orient_axis(A2.z, q3);
    let A4 = A3.orient_axis(A3.z, q4);
    let A5 = A4.orient_axis(A4.z, q5);
    let A6 = A5.orient_axis(A5.z, q6);

    let O = Point::fixed();
    let G1 = O.locate(l1 / 2 * A1.x);
    let P1 = O.locate(l1 * A1.x);
    let G2 = P1.locate(l2 / 2 * A2.x);
    let P2 = P1.locate(l2 * A2.x);
    let G3 = P2.locate(l3 / 2 * A3.x);
    let P3 = P2.locate(l3 * A3.x);
    let G4 = P3.locate(l4 / 2 * A4.x);
    let P4 = P3.locate(l4 * A4.x);
    let G5 = P4.locate(l5 / 2 * A5.x);
    let P5 = P4.locate(l5 * A5.x);
    let G6 = P5.locate(l6 / 2 * A6.x);
    let P6 = P5.locate(l6 * A6.x);

    rigid_body(G1, A1, m1, inertia(A1, 0, 0, I1));
    rigid_body(G2, A2, m2, inertia(A2, 0, 0, I2));
    rigid_body(G3, A3, m3, inertia(A3, 0, 0, I3));
    rigid_body(G4, A4, m4, inertia(A4, 0, 0, I4));
    rigid_body(G5, A5, m5, inertia(A5, 0, 0, I5));
    rigid_body(G6, A6, m6, inertia(A6, 0, 0, I6));
    gravity(-g * N.y);

    let C = O.locate(cx * N.x + cy * N.y);
    let L = P6.pos_from(C).magnitude();
    linear_spring(k, L, L0);
    linear_damper(c, L);

    torque(A2, -b * q2.dt() * N.z);
    torque(A1, b * q2.dt() * N.z);

    output(L);
    output("tip_height", P6.pos_from(O).dot(N.y));
}
