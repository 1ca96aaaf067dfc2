#[sinew::model]
fn m() {
    let q = coordinate(0.0, 0.0);
    let k = parameter(2.0);
    let x = sinn(q);
    let y = q * stifness;
    potential_energy(k * x * y);
}

fn main() {}
