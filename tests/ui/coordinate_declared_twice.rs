#[sinew::model]
fn m() {
    let q = coordinate(0.0, 0.0);
    let q = coordinate(1.0, 0.0);
    potential_energy(q * q);
}

fn main() {}
