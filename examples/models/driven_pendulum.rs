// A pendulum driven at its pivot by a motor whose torque lags the command:
// the torque τ is a first-order state, τ̇ = (u − τ)/T_m, and the command u is
// an input. A viscous bearing damps the swing.
fn driven_pendulum() {
    let theta = coordinate(0.2, 0.0); // from hanging straight down
    let command = input("command", 0.0); // commanded torque, N·m
    let tau = state(0.0); // the motor's torque, N·m
    let T_m = parameter(0.05); // the motor's time constant, s
    let m = parameter(1.5);
    let l = parameter(0.4);
    let g = parameter(9.81);
    let c = parameter(0.02); // bearing damping, N·m·s
    constraint(T_m > 0);
    rate(tau, (command - tau) / T_m);

    let N = ReferenceFrame::inertial();
    let A = N.orient_axis(N.z, theta);
    let O = Point::fixed();
    let P = O.locate(-l * A.y);
    particle(P, m);
    gravity(-g * N.y);
    torque(A, (tau - c * theta.dt()) * N.z);
    output("height", P.pos_from(O).dot(N.y));
    output("power", tau * theta.dt());
}
