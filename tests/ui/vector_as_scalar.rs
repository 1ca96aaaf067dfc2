#[sinew::model]
fn m() {
    let q = coordinate(0.0, 0.0);
    let N = ReferenceFrame::inertial();
    potential_energy(q * N.x);
}

fn main() {}
