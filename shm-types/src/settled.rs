//! "The bag has stopped moving: what does it look like now?" — the question an episode asks
//! after every action.
//!
//! bilbo-control (or bilboctl) sends a [`SettledRequest`] on `<prefix>/v1/settled` once the arms
//! are at rest and the configured settle time has passed; bilbo-perception answers with one
//! [`SettledReply`] whose metrics come from the marker frames it received at or after
//! `since_t_ns`, aggregated over `frames` of them (robust mode's temporal aggregation; in
//! BILBO-compatible mode the newest of those frames, exactly as the authors' pipeline decides on
//! one frame). Decisions are therefore never made on a frame taken while the bag still swung.

use iceoryx2::prelude::ZeroCopySend;

use crate::codes::wire_code;
use crate::error::{Field, WireError};
use crate::metrics::BagMetricsMsg;
use crate::{WIRE_VERSION, validate};

/// The most frames one request may ask to aggregate (perception keeps a ring this long).
pub const MAX_SETTLED_FRAMES: u32 = 240;

/// A request for the settled metrics.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("bilbo::v1::SettledRequest")]
pub struct SettledRequest {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// How many frames to aggregate (1 ..= [`MAX_SETTLED_FRAMES`]).
    pub frames: u32,
    /// The caller's id for this request (≥ 1), echoed in the reply.
    pub request_id: u64,
    /// Only frames with a timestamp at or after this (CLOCK_MONOTONIC, ns) count.
    pub since_t_ns: u64,
}

const _: () = assert!(size_of::<SettledRequest>() == 4 + 4 + 8 + 8);

impl SettledRequest {
    /// A request for `frames` frames taken at or after `since_t_ns`.
    pub fn new(request_id: u64, frames: u32, since_t_ns: u64) -> Self {
        SettledRequest {
            version: WIRE_VERSION,
            frames,
            request_id,
            since_t_ns,
        }
    }

    /// Checks version, frame count and request id.
    pub fn validate(&self) -> Result<(), WireError> {
        const TY: &str = "SettledRequest";
        validate::version(TY, self.version)?;
        validate::int(
            Field::new(TY, "frames"),
            u64::from(self.frames),
            1,
            u64::from(MAX_SETTLED_FRAMES),
        )?;
        validate::int(Field::new(TY, "request_id"), self.request_id, 1, u64::MAX)?;
        Ok(())
    }
}

wire_code! {
    /// How a settled request went.
    pub enum SettledStatus: "settled status" {
        /// `metrics` holds the settled metrics of `frames_used` frames.
        Ready = 1, "ready";
        /// Not enough frames since `since_t_ns` yet: ask again later (nothing is measured).
        NotEnoughFrames = 2, "not_enough_frames";
        /// The frames arrived but no metrics could be computed from them.
        Failed = 3, "failed";
    }
}

/// Perception's answer to a [`SettledRequest`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("bilbo::v1::SettledReply")]
pub struct SettledReply {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// [`SettledStatus`] code.
    pub status: u8,
    /// Zero.
    pub reserved: [u8; 3],
    /// The request's id.
    pub request_id: u64,
    /// Frames that went into `metrics` (0 unless ready).
    pub frames_used: u32,
    /// Frames that arrived since `since_t_ns` (ready or not).
    pub frames_seen: u32,
    /// The settled metrics (valid only when ready; otherwise [`BagMetricsMsg::default`]).
    pub metrics: BagMetricsMsg,
}

const _: () =
    assert!(size_of::<SettledReply>() == 4 + 1 + 3 + 8 + 4 + 4 + size_of::<BagMetricsMsg>());

impl SettledReply {
    /// A ready reply.
    pub fn ready(
        request_id: u64,
        frames_used: u32,
        frames_seen: u32,
        metrics: BagMetricsMsg,
    ) -> Self {
        SettledReply {
            version: WIRE_VERSION,
            status: SettledStatus::Ready.code(),
            reserved: [0; 3],
            request_id,
            frames_used,
            frames_seen,
            metrics,
        }
    }

    /// A reply without metrics (`status` is not [`SettledStatus::Ready`]).
    pub fn without_metrics(request_id: u64, status: SettledStatus, frames_seen: u32) -> Self {
        SettledReply {
            version: WIRE_VERSION,
            status: status.code(),
            reserved: [0; 3],
            request_id,
            frames_used: 0,
            frames_seen,
            metrics: BagMetricsMsg::default(),
        }
    }

    /// The decoded status.
    pub fn status(&self) -> Result<SettledStatus, WireError> {
        SettledStatus::decode(self.status, Field::new("SettledReply", "status"))
    }

    /// Checks version, status, counts and (when ready) the metrics.
    pub fn validate(&self) -> Result<(), WireError> {
        const TY: &str = "SettledReply";
        validate::version(TY, self.version)?;
        let status = self.status()?;
        validate::reserved(Field::new(TY, "reserved"), &self.reserved)?;
        validate::int(Field::new(TY, "request_id"), self.request_id, 1, u64::MAX)?;
        validate::int(
            Field::new(TY, "frames_seen"),
            u64::from(self.frames_seen),
            u64::from(self.frames_used),
            u64::from(u32::MAX),
        )?;
        if status == SettledStatus::Ready {
            validate::int(
                Field::new(TY, "frames_used"),
                u64::from(self.frames_used),
                1,
                u64::from(MAX_SETTLED_FRAMES),
            )?;
            self.metrics
                .validate()
                .map_err(|e| e.within(TY, "metrics"))?;
        } else {
            validate::int(
                Field::new(TY, "frames_used"),
                u64::from(self.frames_used),
                0,
                0,
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn request_rejects_zero_and_too_many_frames() {
        assert!(SettledRequest::new(1, 1, 0).validate().is_ok());
        assert!(SettledRequest::new(1, 0, 0).validate().is_err());
        assert!(
            SettledRequest::new(1, MAX_SETTLED_FRAMES + 1, 0)
                .validate()
                .is_err()
        );
        assert!(SettledRequest::new(0, 5, 0).validate().is_err());
    }

    #[test]
    fn reply_without_metrics_must_not_claim_frames_used() {
        let r = SettledReply::without_metrics(3, SettledStatus::NotEnoughFrames, 2);
        assert!(r.validate().is_ok());
        let mut bad = r;
        bad.frames_used = 1;
        assert!(bad.validate().is_err());
        let mut ready_blank = r;
        ready_blank.status = SettledStatus::Ready.code();
        ready_blank.frames_used = 1;
        assert!(
            ready_blank.validate().is_err(),
            "a ready reply needs valid metrics"
        );
    }
}
