//! The `praxis` command line.
fn main() {}
