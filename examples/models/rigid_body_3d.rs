// A rigid body on a fixed pivot, oriented by body-fixed X-Y-Z angles, with a
// full inertia tensor (products of inertia too), gravity, torsional springs
// on the angles, a force fixed in direction, and a rotational damper.
fn rigid_body_3d() {
    let q1 = coordinate(0.3, 0.0);
    let q2 = coordinate(-0.2, 0.1);
    let q3 = coordinate(0.5, 0.0);

    let m = parameter(2.0);
    let Ixx = parameter(0.3);
    let Iyy = parameter(0.4);
    let Izz = parameter(0.5);
    let Ixy = parameter(0.05);
    let Iyz = parameter(-0.03);
    let Izx = parameter(0.02);
    let a = parameter(0.4); // mass centre along B.x
    let b = parameter(0.1); // and along B.z
    let g = parameter(9.81);
    let kt = parameter(3.0); // torsional stiffness on each angle
    let F = parameter(1.5); // force along N.y at E
    let c = parameter(0.2); // rotational damping

    let N = ReferenceFrame::inertial();
    let B = N.orient_body_fixed((q1, q2, q3), "XYZ");
    let O = Point::fixed();
    let G = O.locate(a * B.x + b * B.z);
    rigid_body(G, B, m, inertia(B, Ixx, Iyy, Izz, Ixy, Iyz, Izx));
    gravity(-g * N.z);
    potential_energy(kt / 2 * (q1.powi(2) + q2.powi(2) + q3.powi(2)));

    let E = O.locate(a * B.x);
    force(E, F * N.y);
    torque(B, -c * B.ang_vel_in(N));

    let h = G.pos_from(O).dot(N.z);
    output(h);
}
