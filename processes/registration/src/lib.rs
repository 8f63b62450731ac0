//! The registration worker: mask-to-table registration jobs (`cloud::table`) served over
//! iceoryx2 (DESIGN §4, §9 in `docs/architecture.md`).
#![warn(missing_docs)]

pub mod serve;
