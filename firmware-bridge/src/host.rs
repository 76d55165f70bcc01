//! Host side of the link: [`CarLink`] owns a transport, a receive thread and a heartbeat /
//! link-monitor thread, and offers blocking, retried commands.
//!
//! * Commands go out one at a time. Each is retransmitted with the same sequence number until
//!   its `Ack`/`Nack` arrives (`safety.ack_timeout_ms`, at most `safety.max_retries` times); the
//!   car executes a sequence number once, so retries are safe even for discrete moves.
//! * A heartbeat goes out every `safety.heartbeat_period_ms`, so the car's watchdog stays fed
//!   while the host is alive and trips within its timeout when the host dies.
//! * The link is reported lost when no valid frame (telemetry arrives every
//!   `safety.telemetry_period_ms`) came for `safety.link_loss_timeout_ms`.
//! * Dropping the link (or [`CarLink::shutdown`]) sends `Stop`.

use crate::config::CarConfig;
use crate::kinematics::{clamp_twist, Twist as BodyTwist};
use crate::transport::{ByteTx, Transport};
use car_protocol::msg::{MoveStatus, NackReason};
use car_protocol::{
    encode_frame, seq_newer, Frame, FrameDecoder, Msg, Telemetry, Twist, MAX_ENCODED_LEN,
    PROTOCOL_VERSION,
};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Why a link operation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinkError {
    #[error("transport error: {0}")]
    Transport(String),
    #[error("no acknowledgement for {what} (seq {seq}) after {attempts} attempts")]
    NoAck {
        what: &'static str,
        seq: u16,
        attempts: u32,
    },
    #[error("the car refused {what} (seq {seq}): {reason:?}")]
    Nack {
        what: &'static str,
        seq: u16,
        reason: NackReason,
    },
    #[error("protocol version mismatch: host {host}, car {car}")]
    Version { host: u16, car: u16 },
    #[error("link lost: no valid frame from the car for {silent_ms} ms")]
    LinkLost { silent_ms: u64 },
    #[error("move (seq {seq}) ended {status:?}")]
    MoveEnded { seq: u16, status: MoveStatus },
    #[error("move (seq {seq}) did not complete within {timeout_ms} ms")]
    MoveTimeout { seq: u16, timeout_ms: u64 },
    #[error("cancelled")]
    Cancelled,
}

/// Link health as the host sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkStatus {
    Up,
    Lost,
}

/// Host-side counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkStats {
    pub commands: u32,
    pub retransmits: u32,
    pub frames_rx: u32,
    pub frames_rejected: u32,
    pub telemetry: u32,
    pub heartbeats: u32,
    pub link_losses: u32,
}

/// Car identity from the handshake.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CarInfo {
    pub protocol: u16,
    pub firmware: [u8; 3],
    pub watchdog_ms: u16,
    pub max_frame: u16,
}

#[derive(Default)]
struct Shared {
    replies: HashMap<u16, Msg>,
    move_done: HashMap<u16, MoveStatus>,
    telemetry: Option<(Telemetry, Instant)>,
    last_rx: Option<Instant>,
    status: Option<LinkStatus>,
    stats: LinkStats,
    sent_log: Option<Vec<(u16, Msg)>>,
    transport_error: Option<String>,
}

struct Inner {
    tx: Mutex<(Box<dyn ByteTx>, u16)>,
    cmd: Mutex<()>,
    shared: Mutex<Shared>,
    cv: Condvar,
    shutdown: AtomicBool,
    cancel: Arc<AtomicBool>,
    cfg: CarConfig,
    connected_at: Instant,
}

/// A connected car.
pub struct CarLink {
    inner: Arc<Inner>,
    info: CarInfo,
    threads: Vec<JoinHandle<()>>,
    stopped: bool,
}

impl Inner {
    fn send_frame(&self, seq: Option<u16>, msg: &Msg) -> Result<u16, LinkError> {
        let mut buf = [0u8; MAX_ENCODED_LEN];
        let mut tx = self.tx.lock().unwrap();
        let seq = match seq {
            Some(s) => s,
            None => {
                tx.1 = tx.1.wrapping_add(1);
                if tx.1 == 0 {
                    tx.1 = 1; // 0 is reserved for heartbeats and "no move"
                }
                tx.1
            }
        };
        let n = encode_frame(seq, msg, &mut buf);
        tx.0.send(&buf[..n])
            .map_err(|e| LinkError::Transport(e.to_string()))?;
        Ok(seq)
    }

    fn silent_for(&self, now: Instant) -> Duration {
        let sh = self.shared.lock().unwrap();
        now.duration_since(sh.last_rx.unwrap_or(self.connected_at))
    }

    fn check_link(&self) -> Result<(), LinkError> {
        let sh = self.shared.lock().unwrap();
        if let Some(e) = &sh.transport_error {
            return Err(LinkError::Transport(e.clone()));
        }
        if sh.status == Some(LinkStatus::Lost) {
            let silent = Instant::now().duration_since(sh.last_rx.unwrap_or(self.connected_at));
            return Err(LinkError::LinkLost {
                silent_ms: silent.as_millis() as u64,
            });
        }
        if self.cancel.load(Ordering::Relaxed) {
            return Err(LinkError::Cancelled);
        }
        Ok(())
    }

    /// Send a command and wait for its reply, retransmitting with the same seq.
    fn command(&self, what: &'static str, msg: Msg) -> Result<(u16, Msg), LinkError> {
        let _one_at_a_time = self.cmd.lock().unwrap();
        let ack_timeout = Duration::from_millis(self.cfg.safety.ack_timeout_ms as u64);
        let attempts = self.cfg.safety.max_retries + 1;
        let mut seq = None;
        for attempt in 0..attempts {
            if self.cancel.load(Ordering::Relaxed) && !matches!(msg, Msg::Stop) {
                return Err(LinkError::Cancelled);
            }
            let s = self.send_frame(seq, &msg)?;
            if seq.is_none() {
                let mut sh = self.shared.lock().unwrap();
                sh.stats.commands += 1;
                sh.replies.remove(&s);
                if let Some(log) = sh.sent_log.as_mut() {
                    log.push((s, msg));
                }
            } else {
                self.shared.lock().unwrap().stats.retransmits += 1;
            }
            seq = Some(s);
            let deadline = Instant::now() + ack_timeout;
            let mut sh = self.shared.lock().unwrap();
            loop {
                if let Some(reply) = sh.replies.remove(&s) {
                    return match reply {
                        Msg::Nack { reason, .. } => Err(LinkError::Nack {
                            what,
                            seq: s,
                            reason,
                        }),
                        other => Ok((s, other)),
                    };
                }
                let now = Instant::now();
                if now >= deadline || sh.transport_error.is_some() {
                    break;
                }
                sh = self.cv.wait_timeout(sh, deadline - now).unwrap().0;
            }
            if let Some(e) = &sh.transport_error {
                return Err(LinkError::Transport(e.clone()));
            }
            tracing::debug!(what, seq = s, attempt, "no ack yet, retransmitting");
        }
        Err(LinkError::NoAck {
            what,
            seq: seq.unwrap_or(0),
            attempts,
        })
    }
}

impl CarLink {
    /// Connect over `transport`: start the threads, do the version handshake.
    pub fn connect(transport: Box<dyn Transport>, cfg: CarConfig) -> Result<Self, LinkError> {
        Self::connect_with_cancel(transport, cfg, Arc::new(AtomicBool::new(false)))
    }

    /// As [`CarLink::connect`], with a flag that aborts waits (set it from a Ctrl+C handler).
    pub fn connect_with_cancel(
        transport: Box<dyn Transport>,
        cfg: CarConfig,
        cancel: Arc<AtomicBool>,
    ) -> Result<Self, LinkError> {
        let name = transport.describe();
        let (tx, mut rx) = transport
            .split()
            .map_err(|e| LinkError::Transport(format!("{name}: {e}")))?;
        let inner = Arc::new(Inner {
            tx: Mutex::new((tx, 0)),
            cmd: Mutex::new(()),
            shared: Mutex::new(Shared::default()),
            cv: Condvar::new(),
            shutdown: AtomicBool::new(false),
            cancel,
            cfg,
            connected_at: Instant::now(),
        });
        let mut threads = Vec::new();
        // Receive thread.
        {
            let inner = inner.clone();
            threads.push(
                std::thread::Builder::new()
                    .name("car-rx".into())
                    .spawn(move || {
                        let mut dec = FrameDecoder::new();
                        let mut buf = [0u8; 1024];
                        while !inner.shutdown.load(Ordering::Relaxed) {
                            let n = match rx.recv(&mut buf, Duration::from_millis(20)) {
                                Ok(n) => n,
                                Err(e) => {
                                    inner.shared.lock().unwrap().transport_error =
                                        Some(e.to_string());
                                    inner.cv.notify_all();
                                    return;
                                }
                            };
                            if n == 0 {
                                continue;
                            }
                            let mut sh = inner.shared.lock().unwrap();
                            let now = Instant::now();
                            dec.feed(&buf[..n], |r| match r {
                                Ok(Frame { seq, msg }) => {
                                    sh.stats.frames_rx += 1;
                                    sh.last_rx = Some(now);
                                    match msg {
                                        Msg::Ack { seq: acked } => {
                                            sh.replies.insert(acked, msg);
                                        }
                                        Msg::Nack { seq: nacked, .. } => {
                                            sh.replies.insert(nacked, msg);
                                        }
                                        Msg::HelloAck { .. } => {
                                            sh.replies.insert(seq, msg);
                                        }
                                        Msg::Telemetry(t) => {
                                            sh.stats.telemetry += 1;
                                            sh.telemetry = Some((t, now));
                                        }
                                        Msg::MoveDone {
                                            seq: move_seq,
                                            status,
                                        } => {
                                            sh.move_done.insert(move_seq, status);
                                        }
                                        _ => {}
                                    }
                                }
                                Err(_) => sh.stats.frames_rejected += 1,
                            });
                            // Replies nobody waits for any more must not pile up.
                            if sh.replies.len() > 64 {
                                sh.replies.clear();
                            }
                            if sh.move_done.len() > 256 {
                                sh.move_done.clear();
                            }
                            drop(sh);
                            inner.cv.notify_all();
                        }
                    })
                    .expect("spawn car-rx"),
            );
        }
        // Heartbeat + link monitor thread.
        {
            let inner = inner.clone();
            threads.push(
                std::thread::Builder::new()
                    .name("car-heartbeat".into())
                    .spawn(move || {
                        let period =
                            Duration::from_millis(inner.cfg.safety.heartbeat_period_ms as u64);
                        let loss =
                            Duration::from_millis(inner.cfg.safety.link_loss_timeout_ms as u64);
                        let mut next = Instant::now();
                        while !inner.shutdown.load(Ordering::Relaxed) {
                            let now = Instant::now();
                            if now >= next {
                                if inner.send_frame(Some(0), &Msg::Heartbeat).is_ok() {
                                    inner.shared.lock().unwrap().stats.heartbeats += 1;
                                }
                                next = now + period;
                            }
                            let silent = inner.silent_for(now);
                            let mut sh = inner.shared.lock().unwrap();
                            let status = if silent >= loss {
                                LinkStatus::Lost
                            } else {
                                LinkStatus::Up
                            };
                            if sh.status != Some(status) {
                                match status {
                                    LinkStatus::Lost => {
                                        sh.stats.link_losses += 1;
                                        tracing::warn!(
                                            silent_ms = silent.as_millis() as u64,
                                            "link to the car lost"
                                        );
                                    }
                                    LinkStatus::Up if sh.status.is_some() => {
                                        tracing::info!("link to the car restored")
                                    }
                                    LinkStatus::Up => {}
                                }
                                sh.status = Some(status);
                                drop(sh);
                                inner.cv.notify_all();
                            } else {
                                drop(sh);
                            }
                            std::thread::sleep(Duration::from_millis(10).min(period));
                        }
                    })
                    .expect("spawn car-heartbeat"),
            );
        }
        let mut link = CarLink {
            inner,
            info: CarInfo {
                protocol: 0,
                firmware: [0; 3],
                watchdog_ms: 0,
                max_frame: 0,
            },
            threads,
            stopped: false,
        };
        link.info = link.hello()?;
        Ok(link)
    }

    fn hello(&self) -> Result<CarInfo, LinkError> {
        match self.inner.command(
            "hello",
            Msg::Hello {
                version: PROTOCOL_VERSION,
            },
        ) {
            Ok((
                _,
                Msg::HelloAck {
                    version,
                    firmware,
                    watchdog_ms,
                    max_frame,
                },
            )) => {
                if version != PROTOCOL_VERSION {
                    return Err(LinkError::Version {
                        host: PROTOCOL_VERSION,
                        car: version,
                    });
                }
                Ok(CarInfo {
                    protocol: version,
                    firmware,
                    watchdog_ms,
                    max_frame,
                })
            }
            Ok((seq, other)) => Err(LinkError::Transport(format!(
                "unexpected reply {other:?} to hello (seq {seq})"
            ))),
            Err(LinkError::Nack {
                reason: NackReason::VersionMismatch,
                ..
            }) => Err(LinkError::Version {
                host: PROTOCOL_VERSION,
                car: 0,
            }),
            Err(e) => Err(e),
        }
    }

    /// What the car said in the handshake.
    pub fn info(&self) -> CarInfo {
        self.info
    }

    pub fn config(&self) -> &CarConfig {
        &self.inner.cfg
    }

    /// Record every command sent (seq, message) from now on; for tests and audits.
    pub fn record_sent(&self) {
        self.inner.shared.lock().unwrap().sent_log = Some(Vec::new());
    }

    /// The recorded commands.
    pub fn sent_log(&self) -> Vec<(u16, Msg)> {
        self.inner
            .shared
            .lock()
            .unwrap()
            .sent_log
            .clone()
            .unwrap_or_default()
    }

    pub fn stats(&self) -> LinkStats {
        self.inner.shared.lock().unwrap().stats
    }

    /// Current link health (`Up` until the first monitor pass).
    pub fn status(&self) -> LinkStatus {
        self.inner
            .shared
            .lock()
            .unwrap()
            .status
            .unwrap_or(LinkStatus::Up)
    }

    /// Latest telemetry and its age.
    pub fn telemetry(&self) -> Option<(Telemetry, Duration)> {
        let sh = self.inner.shared.lock().unwrap();
        sh.telemetry.map(|(t, at)| (t, at.elapsed()))
    }

    /// Wait for telemetry newer than `after` (or any, if `None`).
    pub fn wait_telemetry(&self, timeout: Duration) -> Result<Telemetry, LinkError> {
        let start = Instant::now();
        let mut sh = self.inner.shared.lock().unwrap();
        loop {
            if let Some((t, at)) = sh.telemetry {
                if at >= start {
                    return Ok(t);
                }
            }
            drop(sh);
            self.inner.check_link()?;
            sh = self.inner.shared.lock().unwrap();
            let left = timeout.saturating_sub(start.elapsed());
            if left.is_zero() {
                return Err(LinkError::LinkLost {
                    silent_ms: timeout.as_millis() as u64,
                });
            }
            sh = self.inner.cv.wait_timeout(sh, left).unwrap().0;
        }
    }

    /// Body twist for `duration`, clamped to the configured limits (direction kept).
    pub fn twist(&self, vx: f64, vy: f64, wz: f64, duration: Duration) -> Result<(), LinkError> {
        self.inner.check_link()?;
        let (t, clamped) = clamp_twist(&BodyTwist::new(vx, vy, wz), &self.inner.cfg);
        if clamped {
            tracing::debug!(vx, vy, wz, "twist clamped to limits");
        }
        let duration_ms = duration.as_millis().min(u16::MAX as u128) as u16;
        let msg = Msg::Twist(Twist {
            vx: t[0] as f32,
            vy: t[1] as f32,
            wz: t[2] as f32,
            duration_ms,
        });
        self.inner.command("twist", msg).map(|_| ())
    }

    /// Translate by (dx, dy) metres in the current body frame; blocks until the car reports
    /// completion.
    pub fn translate(&self, dx: f64, dy: f64) -> Result<(), LinkError> {
        self.inner.check_link()?;
        let m = &self.inner.cfg.motion;
        let eta =
            dx.hypot(dy) / m.translate_speed_m_s + m.translate_speed_m_s / m.translate_accel_m_s2;
        let (seq, _) = self.inner.command(
            "translate",
            Msg::Translate {
                dx_m: dx as f32,
                dy_m: dy as f32,
            },
        )?;
        self.wait_move(seq, Duration::from_secs_f64(eta * 3.0 + 2.0))
    }

    /// Yaw in place by `deg` degrees (counter-clockwise positive); blocks until done.
    pub fn rotate(&self, deg: f64) -> Result<(), LinkError> {
        self.inner.check_link()?;
        let m = &self.inner.cfg.motion;
        let eta = deg.abs() / m.rotate_speed_deg_s + m.rotate_speed_deg_s / m.rotate_accel_deg_s2;
        let (seq, _) = self.inner.command(
            "rotate",
            Msg::Rotate {
                yaw_deg: deg as f32,
            },
        )?;
        self.wait_move(seq, Duration::from_secs_f64(eta * 3.0 + 2.0))
    }

    /// Wait until move `seq` ends: its `MoveDone`, or telemetry showing it completed (the
    /// `MoveDone` frame itself may be lost on a noisy link).
    fn wait_move(&self, seq: u16, timeout: Duration) -> Result<(), LinkError> {
        let start = Instant::now();
        let mut sh = self.inner.shared.lock().unwrap();
        loop {
            if let Some(status) = sh.move_done.remove(&seq) {
                return match status {
                    MoveStatus::Completed => Ok(()),
                    status => Err(LinkError::MoveEnded { seq, status }),
                };
            }
            if let Some((t, _)) = sh.telemetry {
                let done = t.last_done_move_seq == seq
                    || (t.last_done_move_seq != 0 && seq_newer(t.last_done_move_seq, seq));
                if done && t.active_move_seq != seq {
                    return Ok(());
                }
            }
            drop(sh);
            self.inner.check_link()?;
            if start.elapsed() >= timeout {
                return Err(LinkError::MoveTimeout {
                    seq,
                    timeout_ms: timeout.as_millis() as u64,
                });
            }
            sh = self.inner.shared.lock().unwrap();
            sh = self
                .inner
                .cv
                .wait_timeout(sh, Duration::from_millis(50))
                .unwrap()
                .0;
        }
    }

    /// Absolute camera pitch, degrees (clamped to the configured range).
    pub fn camera_pitch(&self, deg: f64) -> Result<(), LinkError> {
        self.inner.check_link()?;
        let l = &self.inner.cfg.limits;
        let deg = if deg.is_finite() {
            deg.clamp(l.camera_pitch_min_deg, l.camera_pitch_max_deg)
        } else {
            0.0
        };
        self.inner
            .command(
                "camera pitch",
                Msg::CameraPitch {
                    pitch_deg: deg as f32,
                },
            )
            .map(|_| ())
    }

    pub fn beep(&self, freq_hz: u16, duration: Duration) -> Result<(), LinkError> {
        self.inner.check_link()?;
        let duration_ms = duration.as_millis().min(u16::MAX as u128) as u16;
        self.inner
            .command(
                "beep",
                Msg::Beep {
                    freq_hz,
                    duration_ms,
                },
            )
            .map(|_| ())
    }

    /// Brake now and abort any move. Tried even when the link looks lost.
    pub fn stop(&self) -> Result<(), LinkError> {
        self.inner.command("stop", Msg::Stop).map(|_| ())
    }

    /// Send `Stop` and end the threads. Also done on drop.
    pub fn shutdown(mut self) -> Result<(), LinkError> {
        self.finish()
    }

    fn finish(&mut self) -> Result<(), LinkError> {
        if self.stopped {
            return Ok(());
        }
        self.stopped = true;
        let r = self.stop();
        self.inner.shutdown.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
        r
    }
}

impl Drop for CarLink {
    fn drop(&mut self) {
        if let Err(e) = self.finish() {
            tracing::warn!("stop on shutdown failed: {e}");
        }
    }
}
