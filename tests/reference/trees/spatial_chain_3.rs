// A 3-D chain of 3 links; joint i turns link i from link i-1 about the
// parent's x, y, z axis in turn. Each link carries a full central inertia
// tensor, its mass centre is off the link line (d along z), the next joint
// sits at the link's end (l along x, e along y). Gravity along -N.z and a
// force fixed in direction at the tip.
fn spatial_chain_3() {
    let q1 = coordinate(0.4, 0.1); // about N.x
    let q2 = coordinate(-0.3, 0.2); // about A1.y
    let q3 = coordinate(0.6, -0.15); // about A2.z

    let l1 = parameter(0.5); let m1 = parameter(1.4);
    let Ixx1 = parameter(0.012); let Iyy1 = parameter(0.032); let Izz1 = parameter(0.03);
    let Ixy1 = parameter(0.002); let Iyz1 = parameter(-0.001); let Izx1 = parameter(0.0015);
    let d1 = parameter(0.05); let e1 = parameter(0.03);
    let l2 = parameter(0.45); let m2 = parameter(1.1);
    let Ixx2 = parameter(0.01); let Iyy2 = parameter(0.025); let Izz2 = parameter(0.027);
    let Ixy2 = parameter(-0.0015); let Iyz2 = parameter(0.0008); let Izx2 = parameter(0.0012);
    let d2 = parameter(-0.04); let e2 = parameter(0.025);
    let l3 = parameter(0.4); let m3 = parameter(0.9);
    let Ixx3 = parameter(0.008); let Iyy3 = parameter(0.02); let Izz3 = parameter(0.019);
    let Ixy3 = parameter(0.001); let Iyz3 = parameter(0.0012); let Izx3 = parameter(-0.0009);
    let d3 = parameter(0.035); let e3 = parameter(-0.02);
    let g = parameter(9.81);
    let F = parameter(2.0); // tip force along N.y

    let N = ReferenceFrame::inertial();
    let A1 = N.orient_axis(N.x, q1);
    let A2 = A1.orient_axis(A1.y, q2);
    let A3 = A2.orient_axis(A2.z, q3);

    let O = Point::fixed();
    let G1 = O.locate(l1 / 2 * A1.x + d1 * A1.z);
    let P1 = O.locate(l1 * A1.x + e1 * A1.y);
    let G2 = P1.locate(l2 / 2 * A2.x + d2 * A2.z);
    let P2 = P1.locate(l2 * A2.x + e2 * A2.y);
    let G3 = P2.locate(l3 / 2 * A3.x + d3 * A3.z);
    let P3 = P2.locate(l3 * A3.x + e3 * A3.y);

    rigid_body(G1, A1, m1, inertia(A1, Ixx1, Iyy1, Izz1, Ixy1, Iyz1, Izx1));
    rigid_body(G2, A2, m2, inertia(A2, Ixx2, Iyy2, Izz2, Ixy2, Iyz2, Izx2));
    rigid_body(G3, A3, m3, inertia(A3, Ixx3, Iyy3, Izz3, Ixy3, Iyz3, Izx3));
    gravity(-g * N.z);
    force(P3, F * N.y);

    output("tip_height", P3.pos_from(O).dot(N.z));
    output("tip_y", P3.pos_from(O).dot(N.y));
}
