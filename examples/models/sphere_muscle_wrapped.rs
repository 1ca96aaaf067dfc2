// The seed's muscle with true tangent points. The muscle's mass m sits at
// P(θ, φ), a little off the bone (radius ρ > R); each strand, A to P and P
// to B, is the shortest path that does not enter the bone: straight while
// it misses, else tangent segments joined by the great-circle arc. In the
// seed the "tangent points" are radial projections of A and B, so its arc
// term is a constant and the muscle never really wraps.
fn sphere_muscle_wrapped() {
    let theta = coordinate(1.2, 0.5); // polar angle of P from N.z
    let phi = coordinate(0.4, -0.8); // azimuth of P from N.x

    let R = parameter(1.0); // radius of the bone
    let rho = parameter(1.1); // radius at which the muscle's mass rides
    let m = parameter(1.0);
    let k = parameter(20.0);
    let L0 = parameter(3.0);
    let Ax = parameter(2.0);
    let Ay = parameter(0.5);
    let Az = parameter(1.0);
    let Bx = parameter(-1.5);
    let By = parameter(1.5);
    let Bz = parameter(-1.0);
    constraint(R > 0);
    constraint(rho > R);
    constraint(Ax * Ax + Ay * Ay + Az * Az > R * R);
    constraint(Bx * Bx + By * By + Bz * Bz > R * R);

    let N = ReferenceFrame::inertial();
    let O = Point::fixed();
    let bone = WrappingSphere::new(R, O);

    let P = O.locate(rho * sin(theta) * cos(phi) * N.x + rho * sin(theta) * sin(phi) * N.y + rho * cos(theta) * N.z);
    particle(P, m);
    let A = O.locate(Ax * N.x + Ay * N.y + Az * N.z);
    let B = O.locate(Bx * N.x + By * N.y + Bz * N.z);

    let muscle = Pathway::new(A).around(bone).via(P).around(bone).to(B);
    let L_tot = muscle.length();
    linear_spring(k, L_tot, L0);
    output(L_tot);
    output("arc", muscle.arc_length());
    output("touching", muscle.wraps());
}
