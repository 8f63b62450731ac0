//! The planner's client: sends a planning task and waits for its result.

use std::time::Duration;

use iceoryx2::node::Node;
use iceoryx2::prelude::Service;
use shared_types::config::Config;
use shared_types::ipc::{Inbox, IpcError, Outbox};
use shared_types::messages::{ContactSample, PlanRequest, PlanResultHeader};
use shared_types::services::ServiceNames;

use crate::supervisor::Liveness;

/// Client side of the planner: sends a task, waits for its result (matched by trace and seq).
pub struct PlanClient<S: Service> {
    tx: Outbox<S, PlanRequest, ()>,
    rx: Inbox<S, [ContactSample], PlanResultHeader>,
    seq: u64,
    liveness: Option<Liveness>,
}

impl<S: Service> PlanClient<S> {
    /// Opens the ports (subscribing before anything is sent).
    pub fn open(node: &Node<S>, names: &ServiceNames, config: &Config) -> Result<Self, IpcError> {
        let limits = config.port_limits();
        Ok(PlanClient {
            rx: Inbox::slice(node, &names.plan_result(), &limits)?,
            tx: Outbox::fixed(node, &names.plan_request(), &limits)?,
            seq: 0,
            liveness: None,
        })
    }

    /// Ends the wait for an answer at once when `liveness` reports a dead process.
    pub fn watch_with(&mut self, liveness: Liveness) {
        self.liveness = Some(liveness);
    }

    /// Sends `request` (its seq is set here) and waits up to `timeout` for the answer.
    pub fn plan(
        &mut self,
        mut request: PlanRequest,
        timeout: Duration,
    ) -> Result<(PlanResultHeader, Vec<ContactSample>), IpcError> {
        self.seq += 1;
        request.header.seq = self.seq;
        request.header.stamp();
        let (trace, seq) = (request.header.trace_id, self.seq);
        self.tx.send(request)?;
        let liveness = self.liveness.clone();
        let mut watch = || liveness.as_ref().and_then(|l| l());
        self.rx.wait_for_watched(timeout, &mut watch, |s| {
            let h = s.user_header();
            (h.header.trace_id == trace && h.header.seq == seq).then(|| (*h, s.payload().to_vec()))
        })
    }
}
