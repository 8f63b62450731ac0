//! The `registration` worker process.
fn main() {}
