#[sinew::model]
fn m() {
    let q = coordinate(0.0, 0.0);
    potential_energy(q * stiffness);
}

fn main() {}
