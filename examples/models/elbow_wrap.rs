// An arm in the sagittal plane (x forward, y up): the upper arm swings at the
// shoulder, the forearm at the elbow. A flexor runs from the shoulder blade
// over the humeral head (a sphere) to a via point on the upper arm, then
// round the front of the elbow (a cylinder on the upper arm) to the forearm;
// an extensor runs from the back of the upper arm round the back of the
// elbow to the olecranon. Both wrap with true tangent points, and only while
// the bone is in their way.
fn elbow_wrap() {
    let shoulder = coordinate(0.3, 0.0); // upper arm from hanging down, forward +
    let elbow = coordinate(0.6, 0.0); // elbow flexion

    let g = parameter(9.81);
    let l_upper = parameter(0.30);
    let l_fore = parameter(0.25);
    let m_upper = parameter(2.0);
    let m_fore = parameter(1.2);
    let r_head = parameter(0.025); // humeral head
    let r_elbow = parameter(0.02); // elbow wrapping cylinder
    let F_flexor = parameter(40.0); // constant flexor tension
    let k_ext = parameter(2000.0); // extensor stiffness
    let L0_ext = parameter(0.26); // extensor rest length
    let c_joint = parameter(0.5); // joint damping
    constraint(r_head > 0);
    constraint(r_elbow > 0);

    let N = ReferenceFrame::inertial();
    let S = Point::fixed(); // the shoulder's centre
    let U = N.orient_axis(N.z, shoulder);
    let F = U.orient_axis(U.z, elbow);
    let E = S.locate(-l_upper * U.y); // the elbow's centre

    let Gu = S.locate(-l_upper / 2 * U.y);
    let Gf = E.locate(-l_fore / 2 * F.y);
    rigid_body(Gu, U, m_upper, inertia(U, m_upper * l_upper * l_upper / 12, 0.0001, m_upper * l_upper * l_upper / 12));
    rigid_body(Gf, F, m_fore, inertia(F, m_fore * l_fore * l_fore / 12, 0.0001, m_fore * l_fore * l_fore / 12));
    gravity(-g * N.y);

    let head = WrappingSphere::new(r_head, S);
    let trochlea = WrappingCylinder::new(r_elbow, E, U.z);

    // Flexor: shoulder blade, over the head, down the front of the arm.
    let origin_f = S.locate(0.01 * N.x + 0.035 * N.y);
    let via_f = S.locate(0.025 * U.x - 0.12 * U.y);
    let insertion_f = E.locate(0.015 * F.x - 0.05 * F.y);
    let flexor = Pathway::new(origin_f)
        .around(head)
        .via(via_f)
        .around(trochlea.side(U.x))
        .to(insertion_f);
    path_force(flexor, F_flexor);

    // Extensor: back of the upper arm, round the back of the elbow.
    let origin_e = S.locate(-0.02 * U.x - 0.08 * U.y);
    let olecranon = E.locate(-0.02 * F.x + 0.01 * F.y);
    let extensor = trochlea.side(-U.x).wrap(origin_e, olecranon);
    linear_spring(k_ext, extensor.length(), L0_ext);

    generalized_force(shoulder, -c_joint * shoulder.dt());
    generalized_force(elbow, -c_joint * elbow.dt());

    output("flexor_length", flexor.length());
    output("flexor_arm_elbow", flexor.moment_arm(elbow));
    output("flexor_arm_shoulder", flexor.moment_arm(shoulder));
    output("flexor_wraps", flexor.wraps());
    output("extensor_length", extensor.length());
    output("extensor_arm_elbow", extensor.moment_arm(elbow));
    output("extensor_wraps", extensor.wraps());
}
