#[sinew::model]
fn m() {
    let q = coordinate(0.0, 0.0);
    let square = |x| x * x;
    potential_energy(square(q));
}

fn main() {}
