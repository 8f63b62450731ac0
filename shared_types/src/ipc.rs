//! Thin helpers over iceoryx2: a pub/sub service paired with an event service of the same name,
//! so receivers block in a listener or WaitSet (with a deadline) instead of polling.
//!
//! Everything is generic over the iceoryx2 service kind, so tests can use `local::Service` and the
//! processes `ipc::Service`.

use std::fmt::Debug;
use std::time::{Duration, Instant};

use iceoryx2::node::{Node, NodeView};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::waitset::WaitSetRunResult;
use thiserror::Error;

/// Failures of the transport layer, each naming the service involved.
#[derive(Debug, Error)]
pub enum IpcError {
    /// The name is not a valid iceoryx2 service name.
    #[error("invalid service name {name:?}: {detail}")]
    Name {
        /// The name.
        name: String,
        /// iceoryx2's reason.
        detail: String,
    },
    /// A service or port could not be created or opened.
    #[error("cannot open {what} on service {name:?}: {detail}")]
    Open {
        /// Which port.
        what: &'static str,
        /// The service.
        name: String,
        /// iceoryx2's reason.
        detail: String,
    },
    /// Sending failed.
    #[error("cannot send on service {name:?}: {detail}")]
    Send {
        /// The service.
        name: String,
        /// iceoryx2's reason.
        detail: String,
    },
    /// Receiving failed.
    #[error("cannot receive on service {name:?}: {detail}")]
    Receive {
        /// The service.
        name: String,
        /// iceoryx2's reason.
        detail: String,
    },
    /// No answer arrived before the deadline.
    #[error("no message on {name:?} within {timeout:?}")]
    Timeout {
        /// The service.
        name: String,
        /// The deadline.
        timeout: Duration,
    },
    /// The process was asked to stop (Ctrl-C, SIGTERM) while waiting.
    #[error("interrupted while waiting on {name:?}")]
    Interrupted {
        /// The service.
        name: String,
    },
    /// A core process found another of its kind alive under the same prefix.
    #[error(
        "another process runs node {name:?} (pid {others}): stop it first (scripts/launch.sh \
         stop) or choose another ipc.service_prefix"
    )]
    Duplicate {
        /// The node name.
        name: String,
        /// The other processes' ids, comma-separated.
        others: String,
    },
    /// The wait was given up because the process that should answer is gone.
    #[error("gave up waiting on {name:?}: {reason}")]
    PeerGone {
        /// The service.
        name: String,
        /// Who is gone and how.
        reason: String,
    },
}

/// A check run on every wake-up of a watched wait (at least every [`WAIT_SLICE`]): `Some(why)`
/// ends the wait with [`IpcError::PeerGone`], e.g. when the process that should answer died.
pub type Watch<'a> = &'a mut dyn FnMut() -> Option<String>;

/// Longest single sleep of a wait, so a lost wake-up, a watch or the deadline is seen to soon.
pub const WAIT_SLICE: Duration = Duration::from_millis(50);

/// Port limits raised above iceoryx2's defaults (`docs/architecture.md` §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PortLimits {
    /// Publishers per service.
    pub max_publishers: usize,
    /// Subscribers per service.
    pub max_subscribers: usize,
    /// Samples a subscriber buffers.
    pub subscriber_buffer: usize,
    /// Nodes per service.
    pub max_nodes: usize,
}

impl Default for PortLimits {
    fn default() -> Self {
        PortLimits {
            max_publishers: 8,
            max_subscribers: 8,
            subscriber_buffer: 8,
            max_nodes: 16,
        }
    }
}

fn open_err(what: &'static str, name: &str, e: impl Debug) -> IpcError {
    let mut detail = format!("{e:?}");
    if detail.contains("IncompatibleTypes") {
        detail.push_str(
            " (a process of another build uses this service: stop it, or pick another \
             ipc.service_prefix)",
        );
    }
    IpcError::Open {
        what,
        name: name.to_string(),
        detail,
    }
}

/// The sending side of a channel: a publisher and a notifier on the service's event.
pub struct Outbox<
    S: Service,
    P: Debug + IceoryxSend + ?Sized + 'static,
    H: Debug + ZeroCopySend + 'static,
> {
    name: String,
    /// The publisher (for zero-copy loans).
    pub publisher: Publisher<S, P, H>,
    notifier: Notifier<S>,
}

/// The receiving side of a channel: a subscriber and a listener on the service's event.
pub struct Inbox<
    S: Service,
    P: Debug + IceoryxSend + ?Sized + 'static,
    H: Debug + ZeroCopySend + 'static,
> {
    name: String,
    /// The subscriber.
    pub subscriber: Subscriber<S, P, H>,
    /// The listener (attach it to a WaitSet to multiplex several inboxes).
    pub listener: Listener<S>,
}

fn event_ports<S: Service>(
    node: &Node<S>,
    name: &str,
    limits: &PortLimits,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<S>, IpcError> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_notifiers(limits.max_publishers)
        .max_listeners(limits.max_subscribers)
        .max_nodes(limits.max_nodes)
        .open_or_create()
        .map_err(|e| open_err("event service", name, e))
}

impl<S: Service, T: Debug + Copy + ZeroCopySend + 'static> Outbox<S, T, ()> {
    /// Opens (or creates) a fixed-size channel for sending.
    pub fn fixed(node: &Node<S>, name: &str, limits: &PortLimits) -> Result<Self, IpcError> {
        let service = node
            .service_builder(&service_name(name)?)
            .publish_subscribe::<T>()
            .max_publishers(limits.max_publishers)
            .max_subscribers(limits.max_subscribers)
            .subscriber_max_buffer_size(limits.subscriber_buffer)
            .max_nodes(limits.max_nodes)
            .history_size(0)
            .open_or_create()
            .map_err(|e| open_err("pub/sub service", name, e))?;
        let publisher = service
            .publisher_builder()
            .create()
            .map_err(|e| open_err("publisher", name, e))?;
        let notifier = event_ports(node, name, limits)?
            .notifier_builder()
            .create()
            .map_err(|e| open_err("notifier", name, e))?;
        Ok(Outbox {
            name: name.to_string(),
            publisher,
            notifier,
        })
    }

    /// Sends a copy of `value` and wakes the receivers.
    pub fn send(&self, value: T) -> Result<(), IpcError> {
        self.publisher
            .send_copy(value)
            .map_err(|e| IpcError::Send {
                name: self.name.clone(),
                detail: format!("{e:?}"),
            })?;
        self.notify()
    }
}

impl<
    S: Service,
    T: Debug + Copy + ZeroCopySend + 'static,
    H: Debug + Copy + Default + ZeroCopySend + 'static,
> Outbox<S, [T], H>
{
    /// Opens (or creates) a slice channel with user header `H`; the publisher starts with room for
    /// `initial_len` elements and grows (power of two) when a longer slice is loaned.
    pub fn slice(
        node: &Node<S>,
        name: &str,
        limits: &PortLimits,
        initial_len: usize,
    ) -> Result<Self, IpcError> {
        let service = node
            .service_builder(&service_name(name)?)
            .publish_subscribe::<[T]>()
            .user_header::<H>()
            .max_publishers(limits.max_publishers)
            .max_subscribers(limits.max_subscribers)
            .subscriber_max_buffer_size(limits.subscriber_buffer)
            .max_nodes(limits.max_nodes)
            .history_size(0)
            .open_or_create()
            .map_err(|e| open_err("pub/sub service", name, e))?;
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(initial_len.max(1))
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| open_err("publisher", name, e))?;
        let notifier = event_ports(node, name, limits)?
            .notifier_builder()
            .create()
            .map_err(|e| open_err("notifier", name, e))?;
        Ok(Outbox {
            name: name.to_string(),
            publisher,
            notifier,
        })
    }

    /// Loans `len` elements in shared memory, fills them with `fill(i)`, sets the header (its
    /// send time stamped by `stamp` right before sending) and wakes the receivers.
    pub fn send_with(
        &self,
        len: usize,
        header: H,
        stamp: impl FnOnce(&mut H),
        fill: impl FnMut(usize) -> T,
    ) -> Result<(), IpcError> {
        let err = |e: &dyn Debug| IpcError::Send {
            name: self.name.clone(),
            detail: format!("{e:?}"),
        };
        let mut sample = self.publisher.loan_slice_uninit(len).map_err(|e| err(&e))?;
        *sample.user_header_mut() = header;
        let mut sample = sample.write_from_fn(fill);
        stamp(sample.user_header_mut());
        sample.send().map_err(|e| err(&e))?;
        self.notify()
    }

    /// Copies `items` into shared memory and sends them, see [`Outbox::send_with`].
    pub fn send_slice(
        &self,
        header: H,
        stamp: impl FnOnce(&mut H),
        items: &[T],
    ) -> Result<(), IpcError> {
        self.send_with(items.len(), header, stamp, |i| items[i])
    }
}

impl<S: Service, P: Debug + IceoryxSend + ?Sized + 'static, H: Debug + ZeroCopySend + 'static>
    Outbox<S, P, H>
{
    /// Wakes every listener of the channel.
    pub fn notify(&self) -> Result<(), IpcError> {
        self.notifier
            .notify()
            .map(|_| ())
            .map_err(|e| IpcError::Send {
                name: self.name.clone(),
                detail: format!("notify: {e:?}"),
            })
    }

    /// The service name.
    pub fn name(&self) -> &str {
        &self.name
    }
}

impl<S: Service, T: Debug + Copy + ZeroCopySend + 'static> Inbox<S, T, ()> {
    /// Opens (or creates) a fixed-size channel for receiving.
    pub fn fixed(node: &Node<S>, name: &str, limits: &PortLimits) -> Result<Self, IpcError> {
        let service = node
            .service_builder(&service_name(name)?)
            .publish_subscribe::<T>()
            .max_publishers(limits.max_publishers)
            .max_subscribers(limits.max_subscribers)
            .subscriber_max_buffer_size(limits.subscriber_buffer)
            .max_nodes(limits.max_nodes)
            .history_size(0)
            .open_or_create()
            .map_err(|e| open_err("pub/sub service", name, e))?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(limits.subscriber_buffer)
            .create()
            .map_err(|e| open_err("subscriber", name, e))?;
        let listener = event_ports(node, name, limits)?
            .listener_builder()
            .create()
            .map_err(|e| open_err("listener", name, e))?;
        Ok(Inbox {
            name: name.to_string(),
            subscriber,
            listener,
        })
    }

    /// Takes the next sample if one is there.
    pub fn try_receive(&self) -> Result<Option<Sample<S, T, ()>>, IpcError> {
        self.subscriber.receive().map_err(|e| IpcError::Receive {
            name: self.name.clone(),
            detail: format!("{e:?}"),
        })
    }

    /// Waits until a sample for which `accept` returns `Some` arrives, or the deadline passes;
    /// samples `accept` rejects are dropped.
    pub fn wait_for<R>(
        &self,
        timeout: Duration,
        accept: impl FnMut(&Sample<S, T, ()>) -> Option<R>,
    ) -> Result<R, IpcError> {
        self.wait_with(timeout, &mut || None, || self.try_receive(), accept)
    }

    /// [`Inbox::wait_for`], also ending when `watch` says the answering side is gone.
    pub fn wait_for_watched<R>(
        &self,
        timeout: Duration,
        watch: Watch<'_>,
        accept: impl FnMut(&Sample<S, T, ()>) -> Option<R>,
    ) -> Result<R, IpcError> {
        self.wait_with(timeout, watch, || self.try_receive(), accept)
    }
}

impl<S: Service, T: Debug + Copy + ZeroCopySend + 'static, H: Debug + Copy + ZeroCopySend + 'static>
    Inbox<S, [T], H>
{
    /// Opens (or creates) a slice channel with user header `H` for receiving.
    pub fn slice(node: &Node<S>, name: &str, limits: &PortLimits) -> Result<Self, IpcError> {
        let service = node
            .service_builder(&service_name(name)?)
            .publish_subscribe::<[T]>()
            .user_header::<H>()
            .max_publishers(limits.max_publishers)
            .max_subscribers(limits.max_subscribers)
            .subscriber_max_buffer_size(limits.subscriber_buffer)
            .max_nodes(limits.max_nodes)
            .history_size(0)
            .open_or_create()
            .map_err(|e| open_err("pub/sub service", name, e))?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(limits.subscriber_buffer)
            .create()
            .map_err(|e| open_err("subscriber", name, e))?;
        let listener = event_ports(node, name, limits)?
            .listener_builder()
            .create()
            .map_err(|e| open_err("listener", name, e))?;
        Ok(Inbox {
            name: name.to_string(),
            subscriber,
            listener,
        })
    }

    /// Takes the next sample if one is there.
    pub fn try_receive(&self) -> Result<Option<Sample<S, [T], H>>, IpcError> {
        self.subscriber.receive().map_err(|e| IpcError::Receive {
            name: self.name.clone(),
            detail: format!("{e:?}"),
        })
    }

    /// Waits until a sample for which `accept` returns `Some` arrives, or the deadline passes;
    /// samples `accept` rejects are dropped.
    pub fn wait_for<R>(
        &self,
        timeout: Duration,
        accept: impl FnMut(&Sample<S, [T], H>) -> Option<R>,
    ) -> Result<R, IpcError> {
        self.wait_with(timeout, &mut || None, || self.try_receive(), accept)
    }

    /// [`Inbox::wait_for`], also ending when `watch` says the answering side is gone.
    pub fn wait_for_watched<R>(
        &self,
        timeout: Duration,
        watch: Watch<'_>,
        accept: impl FnMut(&Sample<S, [T], H>) -> Option<R>,
    ) -> Result<R, IpcError> {
        self.wait_with(timeout, watch, || self.try_receive(), accept)
    }
}

impl<S: Service, P: Debug + IceoryxSend + ?Sized + 'static, H: Debug + ZeroCopySend + 'static>
    Inbox<S, P, H>
{
    /// The service name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Waits (blocking on the event, not spinning) until `recv` yields a sample for which
    /// `accept` returns `Some`, the deadline passes, or `watch` gives up. Samples `accept`
    /// rejects are dropped; the deadline is checked between them too, so a stream of foreign
    /// samples cannot hold the wait past it.
    fn wait_with<Smp, R>(
        &self,
        timeout: Duration,
        watch: Watch<'_>,
        recv: impl Fn() -> Result<Option<Smp>, IpcError>,
        mut accept: impl FnMut(&Smp) -> Option<R>,
    ) -> Result<R, IpcError> {
        let start = Instant::now();
        let timed_out = || IpcError::Timeout {
            name: self.name.clone(),
            timeout,
        };
        loop {
            if crate::stop::requested() {
                return Err(IpcError::Interrupted {
                    name: self.name.clone(),
                });
            }
            while let Some(sample) = recv()? {
                if let Some(r) = accept(&sample) {
                    return Ok(r);
                }
                if start.elapsed() >= timeout {
                    return Err(timed_out());
                }
            }
            if let Some(reason) = watch() {
                return Err(IpcError::PeerGone {
                    name: self.name.clone(),
                    reason,
                });
            }
            let elapsed = start.elapsed();
            if elapsed >= timeout {
                return Err(timed_out());
            }
            // Wake at least every slice so a lost wake-up can't stall us past the deadline.
            let slice = (timeout - elapsed).min(WAIT_SLICE);
            self.listener
                .timed_wait(|_| {}, slice)
                .map_err(|_| IpcError::Interrupted {
                    name: self.name.clone(),
                })?;
        }
    }

    /// Drains pending wake-ups of the listener (call after handling an event in a WaitSet).
    pub fn drain_events(&self) {
        let _ = self.listener.try_wait(|_| {});
    }
}

/// A periodic wake-up of every event loop, so a lost notification delays work by at most this.
pub const LOOP_TICK: Duration = Duration::from_millis(200);

/// Blocks in a WaitSet on `listeners` (and a periodic [`LOOP_TICK`]), calling `on_wake` after
/// every wake-up, until a termination signal (SIGINT / SIGTERM) arrives — then `Ok` — or
/// `on_wake` fails — then its error.
pub fn event_loop<S: Service, E: From<IpcError>>(
    listeners: &[&Listener<S>],
    mut on_wake: impl FnMut() -> Result<(), E>,
) -> Result<(), E>
where
    Listener<S>: SynchronousMultiplexing,
{
    let waitset_err = |e: &dyn Debug| IpcError::Open {
        what: "waitset",
        name: String::new(),
        detail: format!("{e:?}"),
    };
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<S>()
        .map_err(|e| waitset_err(&e))?;
    let mut guards = Vec::with_capacity(listeners.len());
    for l in listeners {
        guards.push(
            waitset
                .attach_notification(*l)
                .map_err(|e| waitset_err(&e))?,
        );
    }
    let _tick = waitset
        .attach_interval(LOOP_TICK)
        .map_err(|e| waitset_err(&e))?;
    let mut failure = None;
    let ended = waitset
        .wait_and_process(|_| {
            for l in listeners {
                let _ = l.try_wait(|_| {});
            }
            if crate::stop::requested() {
                return CallbackProgression::Stop;
            }
            match on_wake() {
                Ok(()) => CallbackProgression::Continue,
                Err(e) => {
                    failure = Some(e);
                    CallbackProgression::Stop
                }
            }
        })
        .map_err(|e| waitset_err(&e))?;
    if matches!(
        ended,
        WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt
    ) {
        crate::stop::note();
    }
    failure.map_or(Ok(()), Err)
}

/// Turns a name into an iceoryx2 service name.
pub fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(|e| IpcError::Name {
        name: name.to_string(),
        detail: format!("{e:?}"),
    })
}

/// Creates a node named `name` (for finding processes of a pipeline by name).
pub fn create_node<S: Service>(name: &str) -> Result<Node<S>, IpcError> {
    let node_name = NodeName::new(name).map_err(|e| open_err("node", name, e))?;
    NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<S>()
        .map_err(|e| open_err("node", name, e))
}

/// Creates the node of a core process, of which one may run under a prefix (the simulator, the
/// camera, the planner): fails with [`IpcError::Duplicate`] if another alive node has the name.
/// Two started at once may both fail, never both run; their receivers trust only a single node
/// of the name (`crate::peer::Peer`).
pub fn create_sole_node<S: Service>(name: &str) -> Result<Node<S>, IpcError> {
    let node = create_node::<S>(name)?;
    let others: Vec<String> = crate::peer::nodes_named::<S>(name)
        .into_iter()
        .filter(|(id, _)| id != node.id())
        .map(|(_, pid)| pid.to_string())
        .collect();
    if others.is_empty() {
        Ok(node)
    } else {
        Err(IpcError::Duplicate {
            name: name.to_string(),
            others: others.join(", "),
        })
    }
}

/// Names of the alive nodes whose name starts with `prefix`, and removes the stale resources of
/// dead nodes (of any pipeline). Returns (alive names, dead nodes cleaned).
pub fn scan_nodes<S: Service>(prefix: &str) -> (Vec<String>, usize) {
    let mut alive = Vec::new();
    let mut dead = Vec::new();
    let config = Config::global_config();
    let _ = Node::<S>::list(config, |state| {
        match state {
            NodeState::Alive(view) => {
                if let Some(details) = view.details() {
                    let name = details.name().to_string();
                    if name.starts_with(prefix) {
                        alive.push(name);
                    }
                }
            }
            NodeState::Dead(view) => dead.push(view),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
        }
        CallbackProgression::Continue
    });
    let mut cleaned = 0;
    for view in dead {
        if view.try_remove_stale_resources().is_ok() {
            cleaned += 1;
        }
    }
    (alive, cleaned)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::{CloudHeader, MsgHeader, Point3f};

    #[test]
    fn a_type_mismatch_names_its_likely_cause() {
        #[derive(Debug)]
        enum E {
            IncompatibleTypes,
        }
        let e = open_err("pub/sub service", "p/planner/result", E::IncompatibleTypes);
        assert!(e.to_string().contains("another build"), "{e}");
        let e = open_err("pub/sub service", "p/x", "DoesNotExist");
        assert!(!e.to_string().contains("another build"), "{e}");
    }

    fn unique(tag: &str) -> String {
        format!(
            "rpo_test_{}_{}_{}",
            tag,
            std::process::id(),
            crate::clock::monotonic_ns()
        )
    }

    #[test]
    fn fixed_channel_delivers_and_times_out() {
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let name = unique("fixed");
        let limits = PortLimits::default();
        let rx = Inbox::<local::Service, MsgHeader, ()>::fixed(&node, &name, &limits).unwrap();
        let tx = Outbox::<local::Service, MsgHeader, ()>::fixed(&node, &name, &limits).unwrap();
        tx.send(MsgHeader::new(42, 1)).unwrap();
        let got = rx.wait_for(Duration::from_secs(1), |s| Some(**s)).unwrap();
        assert_eq!(got.trace_id, 42);
        let err = rx
            .wait_for(Duration::from_millis(30), |s| Some(**s))
            .unwrap_err();
        assert!(matches!(err, IpcError::Timeout { .. }));
    }

    /// Issue 14, defect 8: a wait drained foreign samples without looking at its deadline, so a
    /// sender that kept them coming held it forever.
    #[test]
    fn a_stream_of_foreign_samples_cannot_hold_a_wait_past_its_deadline() {
        let (done_tx, done_rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let node = NodeBuilder::new().create::<local::Service>().unwrap();
            let name = unique("flood");
            let limits = PortLimits::default();
            let rx = Inbox::<local::Service, MsgHeader, ()>::fixed(&node, &name, &limits).unwrap();
            let tx = Outbox::<local::Service, MsgHeader, ()>::fixed(&node, &name, &limits).unwrap();
            tx.send(MsgHeader::new(1, 0)).unwrap();
            // Every foreign sample read brings the next one.
            let r = rx.wait_for(Duration::from_millis(50), |s| {
                tx.send(MsgHeader::new(1, s.seq + 1)).unwrap();
                std::thread::sleep(Duration::from_millis(1));
                None::<()>
            });
            let _ = done_tx.send(matches!(r, Err(IpcError::Timeout { .. })));
        });
        let timed_out = done_rx
            .recv_timeout(Duration::from_secs(10))
            .expect("the wait ignored its deadline");
        assert!(timed_out);
    }

    #[test]
    fn a_watched_wait_ends_when_its_watch_gives_up() {
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let name = unique("watched");
        let limits = PortLimits::default();
        let rx = Inbox::<local::Service, MsgHeader, ()>::fixed(&node, &name, &limits).unwrap();
        let mut calls = 0;
        let err = rx
            .wait_for_watched(
                Duration::from_secs(30),
                &mut || {
                    calls += 1;
                    (calls == 3).then(|| "the planner died".to_string())
                },
                |s| Some(**s),
            )
            .unwrap_err();
        assert!(
            matches!(&err, IpcError::PeerGone { reason, .. } if reason == "the planner died"),
            "{err}"
        );
    }

    #[test]
    fn slice_channel_grows_past_its_initial_length() {
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let name = unique("slice");
        let limits = PortLimits::default();
        let rx =
            Inbox::<local::Service, [Point3f], CloudHeader>::slice(&node, &name, &limits).unwrap();
        let tx = Outbox::<local::Service, [Point3f], CloudHeader>::slice(&node, &name, &limits, 4)
            .unwrap();
        for n in [3usize, 100, 5000] {
            let header = CloudHeader {
                header: MsgHeader::new(7, n as u64),
                n_sampled: n as u32,
                ..Default::default()
            };
            tx.send_with(
                n,
                header,
                |h| h.header.stamp(),
                |i| Point3f::new(i as f32, 0.0, 0.0),
            )
            .unwrap();
            let (len, last, hdr) = rx
                .wait_for(Duration::from_secs(1), |s| {
                    Some((s.payload().len(), s.payload()[n - 1].x, *s.user_header()))
                })
                .unwrap();
            assert_eq!(len, n);
            assert_eq!(last, (n - 1) as f32);
            assert_eq!(hdr.header.seq, n as u64);
        }
    }
}
