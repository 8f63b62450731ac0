//! The `sampler` worker process.
fn main() {}
