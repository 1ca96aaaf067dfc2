// A muscle over a cylindrical bone: a geodesic over the cylinder from a fixed
// point Q to a moving point P(α, h), then a straight line to B.
fn cylinder_muscle() {
    let alpha = coordinate(1.0, 0.0); // angle of P about the axis
    let h = coordinate(0.2, 0.0); // height of P along the axis

    let r = parameter(0.5);
    let m = parameter(1.0);
    let k = parameter(30.0);
    let L0 = parameter(2.0);
    let bx = parameter(1.0);
    let by = parameter(-1.0);
    let bz = parameter(1.5);
    let c = parameter(0.2);
    constraint(r > 0);

    let N = ReferenceFrame::inertial();
    let O = Point::fixed();
    let cyl = WrappingCylinder::new(r, O, N.z);
    let Q = O.locate(r * N.x);
    let P = O.locate(r * cos(alpha) * N.x + r * sin(alpha) * N.y + h * N.z);
    let Bp = O.locate(bx * N.x + by * N.y + bz * N.z);
    particle(P, m);

    let L = cyl.geodesic_length(Q, P) + Bp.pos_from(P).magnitude();
    potential_energy(k / 2 * (L - L0).powi(2));
    linear_damper(c, alpha);
    output(L);
}
