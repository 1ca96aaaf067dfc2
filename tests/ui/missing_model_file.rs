#[sinew::model(file = "models/no_such_model.rs")]
pub struct Missing;

fn main() {}
