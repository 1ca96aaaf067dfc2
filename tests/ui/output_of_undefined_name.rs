#[sinew::model]
fn m() {
    let q = coordinate(0.0, 0.0);
    kinetic_energy(q.dt() * q.dt());
    output(L_tot);
}

fn main() {}
