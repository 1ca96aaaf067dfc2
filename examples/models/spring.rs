// The smallest model: a unit mass on a unit-free spring, written with
// explicit energies. It has no parameters and no outputs, which keeps the
// generated code's corner cases (empty arrays) compiled and linted.
fn spring() {
    let x = coordinate(1.0, 0.0);
    kinetic_energy(x.dt().powi(2) / 2);
    potential_energy(2 * x.powi(2));
}
