#[sinew::model]
struct NotAModel;

fn main() {}
