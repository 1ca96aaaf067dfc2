// A two-link pendulum with a lagging motor between the links and a
// tendon-like state at the shoulder, for exact-Jacobian references.
//
// Link 1 hangs from a fixed pivot, turned from N about N.z by q1 (q1 = 0:
// hanging straight down along -N.y); link 2 is turned from link 1 by the
// relative angle q2. The motor torque tau acts between the links (+tau on
// link 2, -tau on link 1) and lags the command: tau' = (command - tau)/T_m.
// The shoulder carries a tendon-ish state s, s' = (k_s*sin(q2) - s)/T_s -
// beta*s*q1', which pulls on link 1 with the torque -s*cos(q1)*N.z. The
// input push is a horizontal force at the tip. Both joints are damped.
fn driven_pendulum_2() {
    let q1 = coordinate(0.3, 0.0); // link 1, from hanging straight down
    let q2 = coordinate(0.2, 0.0); // link 2, relative to link 1
    let command = input("command", 0.0); // commanded motor torque, N·m
    let push = input("push", 0.0); // horizontal force at the tip, N
    let tau = state(0.0); // the motor's torque, N·m
    let s = state(0.0); // the shoulder tendon's torque, N·m

    let T_m = parameter(0.05); // the motor's time constant, s
    let T_s = parameter(0.2); // the tendon's time constant, s
    let k_s = parameter(4.0); // the tendon's gain on sin(q2), N·m
    let beta = parameter(0.5); // the tendon's speed coupling, 1/rad
    let m1 = parameter(1.2);
    let m2 = parameter(0.8);
    let l1 = parameter(0.5);
    let l2 = parameter(0.4);
    let I1 = parameter(0.03); // central inertias about the joint axis
    let I2 = parameter(0.015);
    let g = parameter(9.81);
    let c1 = parameter(0.05); // shoulder damping, N·m·s
    let c2 = parameter(0.03); // elbow damping, N·m·s
    constraint(T_m > 0);
    constraint(T_s > 0);
    rate(tau, (command - tau) / T_m);
    rate(s, (k_s * sin(q2) - s) / T_s - beta * s * q1.dt());

    let N = ReferenceFrame::inertial();
    let A = N.orient_axis(N.z, q1);
    let B = A.orient_axis(A.z, q2);
    let O = Point::fixed();
    let G1 = O.locate(-l1 / 2 * A.y);
    let P1 = O.locate(-l1 * A.y);
    let G2 = P1.locate(-l2 / 2 * B.y);
    let P2 = P1.locate(-l2 * B.y);
    rigid_body(G1, A, m1, inertia(A, 0, 0, I1));
    rigid_body(G2, B, m2, inertia(B, 0, 0, I2));
    gravity(-g * N.y);

    // The motor between the links, the elbow damper likewise as a pair.
    torque(B, (tau - c2 * q2.dt()) * N.z);
    torque(A, (c2 * q2.dt() - tau) * N.z);
    // The shoulder damper and the tendon, on link 1 only.
    torque(A, (-c1 * q1.dt() - s * cos(q1)) * N.z);
    force(P2, push * N.x);

    output("tip_height", P2.pos_from(O).dot(N.y));
    output("motor_power", tau * q2.dt());
}
