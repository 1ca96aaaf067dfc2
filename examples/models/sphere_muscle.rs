// A muscle from A to B wrapping over a fixed spherical bone of radius R,
// touching it at P(θ, φ), which carries the muscle's mass m. This is the SymPy
// tutorial "Muscle Wrapping over a Spherical Bone in 3D Space", reproduced.
fn sphere_muscle() {
    let theta = coordinate(1.2, 0.5); // polar angle from N.z: initial value, speed
    let phi = coordinate(0.4, -0.8); // azimuth from N.x

    let R = parameter(1.0); // radius of the bone
    let m = parameter(1.0); // effective muscle mass at P
    let k = parameter(20.0); // stiffness
    let L0 = parameter(3.0); // rest length
    let Ax = parameter(2.0);
    let Ay = parameter(0.5);
    let Az = parameter(1.0);
    let Bx = parameter(-1.5);
    let By = parameter(1.5);
    let Bz = parameter(-1.0);
    constraint(R > 0);
    constraint(Ax * Ax + Ay * Ay + Az * Az > R * R); // origin outside the bone
    constraint(Bx * Bx + By * By + Bz * Bz > R * R); // insertion outside the bone

    let N = ReferenceFrame::inertial();
    let O = Point::fixed();
    let sphere = WrappingSphere::new(R, O);

    let P = O.locate(R * sin(theta) * cos(phi) * N.x + R * sin(theta) * sin(phi) * N.y + R * cos(theta) * N.z);
    particle(P, m);

    let A = O.locate(Ax * N.x + Ay * N.y + Az * N.z);
    let B = O.locate(Bx * N.x + By * N.y + Bz * N.z);
    // Tangent points: A and B projected radially onto the sphere.
    let TA = O.locate(R * A.pos_from(O).normalize());
    let TB = O.locate(R * B.pos_from(O).normalize());

    let L_wrap = sphere.geodesic_length(TA, TB);
    let L_tot = P.pos_from(A).magnitude() + L_wrap + P.pos_from(B).magnitude();
    potential_energy(k / 2 * (L_tot - L0).powi(2));
    output(L_tot);
}
