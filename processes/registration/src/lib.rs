//! The registration worker: mask-to-table registration jobs (`cloud::table`) served over
//! iceoryx2 (`docs/architecture.md` §4, §9).
#![warn(missing_docs)]

pub mod serve;
