//! Bad input as `anyhow` errors (exit code 2): [`shared_types::InputError`], found anywhere in
//! an error's chain.

pub use shared_types::InputError;

/// An [`InputError`] saying `what` (a message or another error) as an `anyhow` error.
pub fn input(what: impl std::fmt::Display) -> anyhow::Error {
    InputError::new(what.to_string()).into()
}

/// Whether `e` (or anything in its chain) is bad input.
pub fn is_input(e: &anyhow::Error) -> bool {
    e.chain().any(shared_types::input::is_input)
}
