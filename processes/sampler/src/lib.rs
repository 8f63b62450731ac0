//! Baseline samplers (uniform, heuristic): skill candidates from the object pointcloud alone.
#![warn(missing_docs)]
