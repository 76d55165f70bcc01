//! `mcap:FILE`: replaying the camera frames of a recording.

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::{CameraError, Frame, FrameSource};
use crate::clock::{self, Clock};
use crate::record::{Replay, ReplayError};

/// The `/camera` frames of a recording made by [`crate::record::Recorder`], in file order, with
/// their recorded stamps and sequence numbers. `capture_time` is when the frame is delivered
/// (or, with `realtime`, the instant its recorded offset falls due), so stale-frame checks see
/// replayed frames as fresh.
pub struct McapSource {
    replay: Replay,
    realtime: bool,
    /// (delivery instant, stamp) of the first frame, for pacing.
    start: Option<(Instant, u64)>,
    clock: Arc<dyn Clock>,
}

impl McapSource {
    pub fn open(path: &Path, realtime: bool) -> Result<Self, CameraError> {
        Ok(Self {
            replay: Replay::open(path)?,
            realtime,
            start: None,
            clock: clock::system(),
        })
    }

    /// Deliver and pace frames on `clock` instead of the system clock.
    pub fn with_clock(mut self, clock: Arc<dyn Clock>) -> Self {
        self.clock = clock;
        self
    }
}

impl FrameSource for McapSource {
    fn next_frame_into(&mut self, frame: &mut Frame) -> Result<bool, CameraError> {
        let Some(img) = self.replay.next_camera()? else {
            return Ok(false);
        };
        let (w, h) = img
            .decode_rgb_into(&mut frame.rgb)
            .map_err(|source| ReplayError::Decode {
                path: self.replay.path().to_owned(),
                topic: crate::record::TOPIC_CAMERA.into(),
                sequence: img.sequence,
                source,
            })?;
        let stamp = img.stamp_ns();
        let now = self.clock.now();
        frame.capture_time = match (self.realtime, self.start) {
            (true, Some((t0, s0))) => {
                let due = t0 + Duration::from_nanos(stamp.saturating_sub(s0));
                self.clock.sleep_until(due);
                due
            }
            _ => {
                self.start.get_or_insert((now, stamp));
                now
            }
        };
        frame.width = w;
        frame.height = h;
        frame.stamp_ns = stamp;
        frame.seq = u64::from(img.sequence);
        Ok(true)
    }
}
