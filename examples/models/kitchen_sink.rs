// Every function of the language in one model, so that the generated Rust
// and C for each of them is compiled, linted and run.
fn kitchen_sink() {
    let q = coordinate(0.3, 0.1);
    let s = coordinate(0.5, 0.0);
    let m = parameter(1.5);
    let k = parameter(4.0);
    let w = parameter([0.2, 0.1, 1.0]);
    let N = ReferenceFrame::inertial();
    let B = N.orient_body_fixed((q, 0.1 * s, 0), "ZXZ");
    let O = Point::fixed();
    let P = O.locate(s * B.x + 0.2 * B.y);
    particle(P, m);
    let axis = N.vector(w);
    let C = P.locate(0.1 * axis.normalize());
    particle(C, m / 3);
    let d = P.pos_from(O).magnitude();
    potential_energy(k / 2 * (d - 0.4).powi(2) + 0.1 * exp(-s.powi(2)) + 0.05 * atan(q) + 0.01 * abs(s - 0.2));
    potential_energy(0.02 * tan(0.3 * q) + 0.01 * ln(2 + sin(q)) + 0.01 * atan2(s, 1 + q.powi(2)));
    potential_energy(0.01 * piecewise(s - 0.2 > 0, (s - 0.2).powi(2), 0) + 0.001 * (1 + s.powi(2)).powf(1.5));
    potential_energy(0.001 * asin(0.5 * sin(q)) + 0.001 * acos(0.5 * cos(s)) + 0.001 * (2 + s).sqrt());
    linear_damper(0.05, d);
    force(P, 0.1 * N.z);
    let height = P.pos_from(O).dot(N.z);
    output(height);
    output("speed", P.vel(N).magnitude());
}
