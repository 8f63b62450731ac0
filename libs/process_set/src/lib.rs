//! The process set as the driver sees it (`docs/architecture.md` §2, §4): launching the
//! processes that are missing under a prefix ([`launch`]), supervising what was launched
//! ([`supervisor`]), and the clients of the world ([`world_client`]: reset, capture, execute)
//! and of the planner ([`plan_client`]). Nothing here knows about problems or experiments.
#![warn(missing_docs)]

pub mod launch;
pub mod plan_client;
pub mod supervisor;
pub mod world_client;
