#[sinew::model]
fn m() {
    let q = coordinate(0.0, 0.0);
    for i in 0..3 {
        potential_energy(q);
    }
}

fn main() {}
