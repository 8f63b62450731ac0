//! Results a reader can look at: rates with Wilson 95 % intervals, medians and table cells
//! ([`stats`]), and PNG charts drawn with a font embedded in the binary ([`chart`]). Used by
//! the experiments, the evaluation summary and training's learning curve.
#![warn(missing_docs)]

pub mod chart;
pub mod stats;

pub use stats::{Rate, cell, median};
