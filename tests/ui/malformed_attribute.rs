#[sinew::model(path = "models/sphere_muscle.rs")]
pub struct SphereMuscle;

fn main() {}
