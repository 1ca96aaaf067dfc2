#[sinew::model]
fn m() {
    let q = coordinate(0.0, 0.0);
    let x = sinn(q);
    potential_energy(x);
}

fn main() {}
