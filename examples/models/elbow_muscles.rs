// A forearm on an elbow pin under gravity, moved by two De Groote 2016
// musculotendons driven by their excitations: a flexor in front of the
// joint (elastic tendon, fiber length as its state) and an extensor behind
// it, wrapping the back of the elbow (rigid tendon). SymPy's biomechanics
// names throughout; `sinew simulate examples/models/elbow_muscles.rs
// --input e_flexor=1` lifts the forearm.
fn elbow_muscles() {
    let elbow = coordinate(0.3, 0.0); // flexion from hanging straight down

    let g = parameter(9.81);
    let m_fore = parameter(1.5);
    let l_fore = parameter(0.30);
    let c_joint = parameter(0.05); // joint damping, N·m·s
    let r_elbow = parameter(0.015); // the elbow's wrapping cylinder

    let N = ReferenceFrame::inertial();
    let E = Point::fixed(); // the elbow's centre; the upper arm is fixed
    let F = N.orient_axis(N.z, elbow);
    let G = E.locate(-l_fore / 2 * F.y);
    rigid_body(G, F, m_fore, inertia(F, m_fore * l_fore * l_fore / 12, 0.0005, m_fore * l_fore * l_fore / 12));
    gravity(-g * N.y);
    generalized_force(elbow, -c_joint * elbow.dt());

    // Flexor: from the front of the upper arm to the forearm, straight.
    let flexor_origin = E.locate(0.02 * N.x + 0.25 * N.y);
    let flexor_insertion = E.locate(0.015 * F.x - 0.04 * F.y);
    let flexor_path = LinearPathway::new(flexor_origin, flexor_insertion);
    // A little tone in both: the elastic formulation divides by the activation.
    let flexor_act = FirstOrderActivationDeGroote2016::with_defaults("flexor")
        .initial_activation(0.05)
        .default_excitation(0.05);
    let flexor = MusculotendonDeGroote2016::with_defaults("flexor", flexor_path, flexor_act)
        .musculotendon_dynamics(FIBER_LENGTH_EXPLICIT)
        .tendon_slack_length(0.17)
        .peak_isometric_force(200.0)
        .optimal_fiber_length(0.12);
    actuator(flexor);

    // Extensor: from the back of the upper arm round the elbow to the olecranon.
    let extensor_origin = E.locate(-0.02 * N.x + 0.25 * N.y);
    let olecranon = E.locate(-0.02 * F.x + 0.01 * F.y);
    let extensor_path = WrappingCylinder::new(r_elbow, E, N.z).side(-N.x).wrap(extensor_origin, olecranon);
    let extensor_act = FirstOrderActivationDeGroote2016::with_defaults("extensor")
        .initial_activation(0.05)
        .default_excitation(0.05);
    let extensor = MusculotendonDeGroote2016::with_defaults("extensor", extensor_path, extensor_act)
        .tendon_slack_length(0.17)
        .peak_isometric_force(400.0)
        .optimal_fiber_length(0.09);
    actuator(extensor);

    output("flexor_force", flexor.tendon_force());
    output("extensor_force", extensor.tendon_force());
    output("flexor_activation", flexor.activation());
    output("extensor_activation", extensor.activation());
    output("flexor_arm", flexor_path.moment_arm(elbow));
    output("flexor_fiber", flexor.fiber_length());
}
