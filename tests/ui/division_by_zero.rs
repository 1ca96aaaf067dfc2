#[sinew::model]
fn m() {
    let q = coordinate(0.0, 0.0);
    kinetic_energy(q.dt() * q.dt() / 0);
}

fn main() {}
