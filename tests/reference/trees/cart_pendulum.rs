// A cart on a horizontal slider carrying a double pendulum: link 1 turned from
// N.x about N.z by q1, link 2 turned from link 1 by the relative angle q2.
fn cart_pendulum() {
    let x = coordinate(0.25, -0.1); // cart position along N.x
    let q1 = coordinate(-1.3, 0.2); // link 1 angle, from N.x about N.z
    let q2 = coordinate(0.45, -0.3); // link 2 angle, relative to link 1

    let mc = parameter(2.5); // cart mass
    let l1 = parameter(0.7);
    let l2 = parameter(0.55);
    let m1 = parameter(0.8);
    let m2 = parameter(0.45);
    let I1 = parameter(0.035); // central inertias about the joint axis
    let I2 = parameter(0.012);
    let g = parameter(9.81);

    let N = ReferenceFrame::inertial();
    let A = N.orient_axis(N.z, q1);
    let B = A.orient_axis(A.z, q2);

    let O = Point::fixed();
    let C = O.locate(x * N.x); // the slider: a translational joint
    particle(C, mc);

    let G1 = C.locate(l1 / 2 * A.x);
    let P1 = C.locate(l1 * A.x);
    let G2 = P1.locate(l2 / 2 * B.x);
    let P2 = P1.locate(l2 * B.x);
    rigid_body(G1, A, m1, inertia(A, 0, 0, I1));
    rigid_body(G2, B, m2, inertia(B, 0, 0, I2));
    gravity(-g * N.y);

    output("tip_height", P2.pos_from(O).dot(N.y));
    output("tip_x", P2.pos_from(O).dot(N.x));
}
