use iceoryx2::prelude::ZeroCopySend;

use crate::clock::monotonic_ns;

/// Carried by every message: which task it belongs to and when its data was born / sent.
/// Times are `CLOCK_MONOTONIC` nanoseconds.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("rpo::MsgHeader.v1")]
pub struct MsgHeader {
    /// One id per task, carried through every stage.
    pub trace_id: u64,
    /// Sequence number within the sender (or the request being answered).
    pub seq: u64,
    /// When the task's data was born.
    pub t_origin_ns: u64,
    /// When this message was sent.
    pub t_send_ns: u64,
}

impl MsgHeader {
    /// A header for new data born now.
    pub fn new(trace_id: u64, seq: u64) -> Self {
        let now = monotonic_ns();
        MsgHeader {
            trace_id,
            seq,
            t_origin_ns: now,
            t_send_ns: now,
        }
    }

    /// A header continuing the task of `parent` (same trace id, origin and seq).
    pub fn reply_to(parent: &MsgHeader) -> Self {
        MsgHeader {
            t_send_ns: monotonic_ns(),
            ..*parent
        }
    }

    /// Stamps the send time; call right before `send()`.
    pub fn stamp(&mut self) {
        self.t_send_ns = monotonic_ns();
    }
}
