//! The one process a reply or a cloud may come from (`docs/threat-model.md`).
//!
//! iceoryx2 stamps every sample with its publisher's node, and any process of the user can
//! publish on any service. A core process names its node after its kind under the prefix
//! (`ServiceNames::node_name`), and a second one of its kind refuses to start
//! (`ipc::create_sole_node`), so the receiver of a simulator's reply or a camera's cloud accepts it
//! only from the single alive node of that name. Two alive nodes of the name (one of them faking
//! it) make it refuse everything from them rather than guess.

use std::marker::PhantomData;
use std::time::{Duration, Instant};

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::node::{Node, NodeState, NodeView};
use iceoryx2::prelude::*;

/// Least time between two node listings of one [`Peer`]: a flood of messages from strangers
/// costs one listing per interval, not one per message.
pub const RELIST: Duration = Duration::from_millis(100);

/// The node a kind of message must come from.
pub struct Peer<S: Service> {
    name: String,
    known: Option<UniqueNodeId>,
    listed_at: Option<Instant>,
    _service: PhantomData<S>,
}

impl<S: Service> Peer<S> {
    /// The peer whose node is named `node_name`.
    pub fn new(node_name: impl Into<String>) -> Self {
        Peer {
            name: node_name.into(),
            known: None,
            listed_at: None,
            _service: PhantomData,
        }
    }

    /// Whether node `from` is the peer: the node accepted last time, or else the only alive
    /// node of the peer's name on a fresh listing (a restarted peer has a new node). The error
    /// says why not, in one line.
    pub fn accepts(&mut self, from: &UniqueNodeId) -> Result<(), String> {
        if self.known == Some(*from) {
            return Ok(());
        }
        if self.listed_at.is_some_and(|t| t.elapsed() < RELIST) {
            return Err(format!("node {from} is not {}", self.name));
        }
        self.listed_at = Some(Instant::now());
        let named = nodes_named::<S>(&self.name);
        match &named[..] {
            [(only, _)] if only == from => {
                self.known = Some(*from);
                Ok(())
            }
            [_] | [] => Err(format!("node {from} is not {}", self.name)),
            _ => {
                self.known = None;
                Err(format!(
                    "{} alive nodes are named {}: refusing them all until one is left",
                    named.len(),
                    self.name
                ))
            }
        }
    }
}

/// The alive nodes of service kind `S` named exactly `name`, with their processes' ids.
pub fn nodes_named<S: Service>(name: &str) -> Vec<(UniqueNodeId, u32)> {
    let mut found = Vec::new();
    for_each_alive_node::<S>(|id, pid, node_name| {
        if node_name == name {
            found.push((*id, pid));
        }
    });
    found
}

/// Calls `visit` with the id, process id and name of every alive node of service kind `S` that
/// shows its details (the one node listing the pool and the peers read).
pub fn for_each_alive_node<S: Service>(mut visit: impl FnMut(&UniqueNodeId, u32, &str)) {
    let _ = Node::<S>::list(iceoryx2::config::Config::global_config(), |state| {
        if let NodeState::Alive(view) = &state
            && let Some(details) = view.details()
        {
            visit(
                view.id(),
                details.process_id().value() as u32,
                details.name().as_str(),
            );
        }
        CallbackProgression::Continue
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::node::NodeBuilder;
    use iceoryx2::prelude::NodeName;

    fn named(name: &str) -> Node<local::Service> {
        NodeBuilder::new()
            .name(&NodeName::new(name).unwrap())
            .create::<local::Service>()
            .unwrap()
    }

    #[test]
    fn only_the_single_node_of_the_name_is_accepted() {
        let tag = format!(
            "rpo_test_peer_{}_{}",
            std::process::id(),
            crate::clock::monotonic_ns()
        );
        let camera = named(&format!("{tag}/camera"));
        let stranger = named(&format!("{tag}/rpo-1"));
        let mut peer = Peer::<local::Service>::new(format!("{tag}/camera"));
        let e = peer.accepts(stranger.id()).unwrap_err();
        assert!(e.contains("is not") && e.contains("camera"), "{e}");
        // Within the relisting interval nothing is listed again; after it the peer is found.
        std::thread::sleep(RELIST);
        assert_eq!(peer.accepts(camera.id()), Ok(()));
        assert_eq!(peer.accepts(camera.id()), Ok(()), "remembered");
        assert!(peer.accepts(stranger.id()).is_err());

        // A second node taking the name: neither is believed.
        let fake = named(&format!("{tag}/camera"));
        std::thread::sleep(RELIST);
        let e = peer.accepts(fake.id()).unwrap_err();
        assert!(e.contains("2 alive nodes"), "{e}");
        std::thread::sleep(RELIST);
        assert!(
            peer.accepts(camera.id()).is_err(),
            "not while the name is taken twice"
        );
        drop(fake);
        std::thread::sleep(RELIST);
        assert_eq!(peer.accepts(camera.id()), Ok(()));
    }

    /// Issue 25, finding 10: a second simulator under the same prefix started, and both
    /// answered.
    #[test]
    fn a_second_core_process_of_a_kind_refuses_to_start() {
        let name = format!(
            "rpo_test_sole_{}_{}/simulator",
            std::process::id(),
            crate::clock::monotonic_ns()
        );
        let first = crate::ipc::create_sole_node::<local::Service>(&name).unwrap();
        let Err(e) = crate::ipc::create_sole_node::<local::Service>(&name) else {
            panic!("a second one is refused");
        };
        let text = e.to_string();
        assert!(
            text.contains(&std::process::id().to_string()) && text.contains("service_prefix"),
            "{text}"
        );
        assert_eq!(
            nodes_named::<local::Service>(&name).len(),
            1,
            "the refused node is gone"
        );
        drop(first);
        assert!(
            crate::ipc::create_sole_node::<local::Service>(&name).is_ok(),
            "free again"
        );
    }
}
