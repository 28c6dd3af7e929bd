//! cassie-control robot binary.
fn main() {}
