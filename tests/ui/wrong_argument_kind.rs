#[sinew::model]
fn m() {
    let q = coordinate(0.0, 0.0);
    let m = parameter(1.0);
    let N = ReferenceFrame::inertial();
    let O = Point::fixed();
    let P = O.locate(q * N.x);
    particle(m, P);
}

fn main() {}
