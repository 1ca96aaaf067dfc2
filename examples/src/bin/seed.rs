//! Evaluates the seed model through its generated Rust at the model's
//! initial state and default parameters; examples/c/seed.c prints the same
//! numbers through the generated C.

use sinew_examples::sphere_muscle::SphereMuscle;

fn main() -> Result<(), sinew::Error> {
    let c = SphereMuscle::prepare(&SphereMuscle::DEFAULTS);
    let x = SphereMuscle::INITIAL_STATE;
    let xdot = SphereMuscle::rhs(0.0, &x, &[], &c)?;
    let y = SphereMuscle::outputs(&x, &[], &c)?;
    print!("xdot");
    for v in xdot {
        print!(" {v:e}");
    }
    println!();
    println!("energy {:e}", SphereMuscle::energy(&x, &c)?);
    println!("L_tot {:e}", y[0]);
    Ok(())
}
