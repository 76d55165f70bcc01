//! The mock car: the firmware-side handler built on the same `car-protocol` crate the real
//! firmware uses, a first-order motor model with speed and acceleration limits, odometry from
//! the wheel speeds, discrete-move controllers, a camera pitch servo and the watchdog.
//!
//! [`MockCar`] is a pure state machine: bytes in with a timestamp, [`MockCar::tick`] once per
//! control period, bytes out. [`MockCarServer`] runs it on a thread against any
//! [`Transport`], or on a PTY pair whose slave path a host opens like a real serial device.
//!
//! Safety behaviour (what the tests pin down):
//! * watchdog: no valid frame for `safety.watchdog_timeout_ms` → at the next control tick the
//!   wheels are braked to zero (modelled as an instantaneous short-brake) and any move aborts;
//! * commands are clamped to `limits.*` on the car as well as on the host;
//! * a command is executed at most once: retransmits are re-acknowledged, not re-executed.

use crate::config::CarConfig;
use crate::kinematics::{clamp_twist, wrap_angle, Mecanum, Pose2, Twist, WheelSpeeds};
use crate::transport::serial::SerialTransport;
use crate::transport::Transport;
use car_protocol::gate::{Admit, SeqGate, Watchdog, WatchdogState};
use car_protocol::msg::{MoveStatus, NackReason};
use car_protocol::{
    encode_frame, FaultFlags, Frame, FrameDecoder, Msg, Telemetry, MAX_ENCODED_LEN,
    PROTOCOL_VERSION,
};
use serialport::SerialPort;
use std::io;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Instant;

/// Firmware version the mock reports.
pub const MOCK_FIRMWARE_VERSION: [u8; 3] = [0, 1, 0];

#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    Idle,
    Twist {
        body: Twist,
        until_ms: u32,
    },
    Translate {
        seq: u16,
        target_x: f64,
        target_y: f64,
        heading: f64,
    },
    Rotate {
        seq: u16,
        total: f64,
        rotated: f64,
        heading_start: f64,
    },
}

/// A command the car executed (not a heartbeat, not a duplicate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Executed {
    pub seq: u16,
    pub msg: Msg,
    pub at_ms: u32,
}

/// One watchdog stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WatchdogTrip {
    /// Car time of the last valid frame before the trip.
    pub last_feed_ms: u32,
    /// Car time of the control tick that braked the wheels.
    pub trip_ms: u32,
}

/// Counters for tests and the CLI.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MockEvents {
    pub frames_ok: u32,
    pub frames_rejected: u32,
    pub duplicates: u32,
    pub nacks: u32,
    pub beeps: u32,
    pub heartbeats: u32,
    pub watchdog_trips: Vec<WatchdogTrip>,
}

/// The simulated car.
pub struct MockCar {
    cfg: CarConfig,
    kin: Mecanum,
    gate: SeqGate,
    last_reply: Option<(u16, Msg)>,
    watchdog: Watchdog,
    handshake_done: bool,
    decoder: FrameDecoder,
    outbox: Vec<u8>,
    tx_seq: u16,
    now_ms: u32,
    wheels: WheelSpeeds,
    wheel_target: WheelSpeeds,
    pose: Pose2,
    pitch_deg: f64,
    pitch_target_deg: f64,
    mode: Mode,
    last_done_move: u16,
    beep_until_ms: Option<u32>,
    saturated: bool,
    pitch_limited: bool,
    last_rx_error_ms: Option<u32>,
    battery_mv: f64,
    next_telemetry_ms: u32,
    wheels_zero_since_ms: Option<u32>,
    log: Vec<Executed>,
    events: MockEvents,
}

impl MockCar {
    pub fn new(cfg: CarConfig) -> Self {
        let kin = Mecanum::from_config(&cfg);
        Self {
            watchdog: Watchdog::new(cfg.safety.watchdog_timeout_ms),
            battery_mv: cfg.battery.full_mv as f64,
            kin,
            cfg,
            gate: SeqGate::new(),
            last_reply: None,
            handshake_done: false,
            decoder: FrameDecoder::new(),
            outbox: Vec::with_capacity(4096),
            tx_seq: 0,
            now_ms: 0,
            wheels: WheelSpeeds::zeros(),
            wheel_target: WheelSpeeds::zeros(),
            pose: Pose2::default(),
            pitch_deg: 0.0,
            pitch_target_deg: 0.0,
            mode: Mode::Idle,
            last_done_move: 0,
            beep_until_ms: None,
            saturated: false,
            pitch_limited: false,
            last_rx_error_ms: None,
            next_telemetry_ms: 0,
            wheels_zero_since_ms: Some(0),
            log: Vec::new(),
            events: MockEvents::default(),
        }
    }

    pub fn config(&self) -> &CarConfig {
        &self.cfg
    }
    pub fn pose(&self) -> Pose2 {
        self.pose
    }
    pub fn wheels(&self) -> WheelSpeeds {
        self.wheels
    }
    pub fn camera_pitch_deg(&self) -> f64 {
        self.pitch_deg
    }
    pub fn now_ms(&self) -> u32 {
        self.now_ms
    }
    /// Executed commands, in order.
    pub fn executed(&self) -> &[Executed] {
        &self.log
    }
    pub fn events(&self) -> &MockEvents {
        &self.events
    }
    /// Car time since which every wheel has been at rest (`None` while moving).
    pub fn wheels_zero_since_ms(&self) -> Option<u32> {
        self.wheels_zero_since_ms
    }
    pub fn is_beeping(&self) -> bool {
        self.beep_until_ms.is_some()
    }
    pub fn watchdog_tripped(&self) -> bool {
        self.watchdog.is_tripped()
    }

    /// Bytes waiting to be sent to the host; the caller sends and clears them.
    pub fn outbox(&mut self) -> &mut Vec<u8> {
        &mut self.outbox
    }

    fn send(&mut self, seq: u16, msg: Msg) {
        let mut buf = [0u8; MAX_ENCODED_LEN];
        let n = encode_frame(seq, &msg, &mut buf);
        self.outbox.extend_from_slice(&buf[..n]);
    }

    fn send_own(&mut self, msg: Msg) {
        self.tx_seq = self.tx_seq.wrapping_add(1);
        self.send(self.tx_seq, msg);
    }

    fn reply(&mut self, seq: u16, msg: Msg) {
        self.last_reply = Some((seq, msg));
        if matches!(msg, Msg::Nack { .. }) {
            self.events.nacks += 1;
        }
        // Acks and HelloAcks echo the command's sequence number in the frame header.
        self.send(seq, msg);
    }

    /// Feed bytes received at car time `now_ms`.
    pub fn on_bytes(&mut self, bytes: &[u8], now_ms: u32) {
        self.now_ms = self.now_ms.max(now_ms);
        for &b in bytes {
            match self.decoder.push(b) {
                None => {}
                Some(Ok(frame)) => {
                    self.events.frames_ok += 1;
                    self.handle(frame);
                }
                Some(Err(_)) => {
                    self.events.frames_rejected += 1;
                    self.last_rx_error_ms = Some(self.now_ms);
                }
            }
        }
    }

    fn handle(&mut self, Frame { seq, msg }: Frame) {
        if !msg.is_host_to_car() {
            // Not a valid command: does not feed the watchdog.
            self.reply(
                seq,
                Msg::Nack {
                    seq,
                    reason: NackReason::WrongDirection,
                },
            );
            return;
        }
        self.watchdog.feed(self.now_ms);
        match msg {
            Msg::Heartbeat => self.events.heartbeats += 1,
            Msg::Hello { version } => {
                // A new host session numbers from scratch: forget the old numbering.
                self.gate.reset();
                self.last_reply = None;
                self.last_done_move = 0;
                if version == PROTOCOL_VERSION {
                    self.handshake_done = true;
                    let ack = Msg::HelloAck {
                        version: PROTOCOL_VERSION,
                        firmware: MOCK_FIRMWARE_VERSION,
                        watchdog_ms: self.cfg.safety.watchdog_timeout_ms as u16,
                        max_frame: MAX_ENCODED_LEN as u16,
                    };
                    self.reply(seq, ack);
                } else {
                    self.handshake_done = false;
                    self.reply(
                        seq,
                        Msg::Nack {
                            seq,
                            reason: NackReason::VersionMismatch,
                        },
                    );
                }
            }
            _ if !self.handshake_done => self.reply(
                seq,
                Msg::Nack {
                    seq,
                    reason: NackReason::VersionMismatch,
                },
            ),
            cmd => match self.gate.admit(seq) {
                Admit::Duplicate => {
                    self.events.duplicates += 1;
                    let again = match self.last_reply {
                        Some((s, m)) if s == seq => m,
                        _ => Msg::Ack { seq },
                    };
                    self.send(seq, again);
                }
                Admit::Execute => {
                    let reply = match self.execute(seq, cmd) {
                        Ok(()) => {
                            self.log.push(Executed {
                                seq,
                                msg: cmd,
                                at_ms: self.now_ms,
                            });
                            Msg::Ack { seq }
                        }
                        Err(reason) => Msg::Nack { seq, reason },
                    };
                    self.reply(seq, reply);
                }
            },
        }
    }

    fn end_move(&mut self, status: MoveStatus) {
        let seq = match self.mode {
            Mode::Translate { seq, .. } | Mode::Rotate { seq, .. } => seq,
            _ => return,
        };
        self.mode = Mode::Idle;
        self.wheel_target = WheelSpeeds::zeros();
        if status == MoveStatus::Completed {
            self.last_done_move = seq;
        }
        self.send_own(Msg::MoveDone { seq, status });
    }

    fn brake(&mut self) {
        self.wheels = WheelSpeeds::zeros();
        self.wheel_target = WheelSpeeds::zeros();
        if self.wheels_zero_since_ms.is_none() {
            self.wheels_zero_since_ms = Some(self.now_ms);
        }
    }

    fn execute(&mut self, seq: u16, cmd: Msg) -> Result<(), NackReason> {
        let finite = |v: f32| {
            if v.is_finite() {
                Ok(v as f64)
            } else {
                Err(NackReason::InvalidArgument)
            }
        };
        match cmd {
            Msg::Stop => {
                self.end_move(MoveStatus::Aborted);
                self.mode = Mode::Idle;
                self.brake();
            }
            Msg::Twist(t) => {
                let body = Twist::new(finite(t.vx)?, finite(t.vy)?, finite(t.wz)?);
                self.end_move(MoveStatus::Preempted);
                let (body, clamped) = clamp_twist(&body, &self.cfg);
                self.saturated = clamped;
                self.mode = Mode::Twist {
                    body,
                    until_ms: self.now_ms.wrapping_add(t.duration_ms as u32),
                };
            }
            Msg::Translate { dx_m, dy_m } => {
                let (dx, dy) = (finite(dx_m)?, finite(dy_m)?);
                if dx.hypot(dy) > self.cfg.limits.max_move_m {
                    return Err(NackReason::InvalidArgument);
                }
                self.end_move(MoveStatus::Preempted);
                let (s, c) = self.pose.yaw.sin_cos();
                self.mode = Mode::Translate {
                    seq,
                    target_x: self.pose.x + c * dx - s * dy,
                    target_y: self.pose.y + s * dx + c * dy,
                    heading: self.pose.yaw,
                };
            }
            Msg::Rotate { yaw_deg } => {
                let deg = finite(yaw_deg)?;
                if deg.abs() > self.cfg.limits.max_rotate_deg {
                    return Err(NackReason::InvalidArgument);
                }
                self.end_move(MoveStatus::Preempted);
                self.mode = Mode::Rotate {
                    seq,
                    total: deg.to_radians(),
                    rotated: 0.0,
                    heading_start: self.pose.yaw,
                };
            }
            Msg::CameraPitch { pitch_deg } => {
                let p = finite(pitch_deg)?;
                let l = &self.cfg.limits;
                let clamped = p.clamp(l.camera_pitch_min_deg, l.camera_pitch_max_deg);
                self.pitch_limited = clamped != p;
                self.pitch_target_deg = clamped;
            }
            Msg::Beep { duration_ms, .. } => {
                self.events.beeps += 1;
                self.beep_until_ms = Some(self.now_ms.wrapping_add(duration_ms as u32));
            }
            // Handled before the gate.
            Msg::Hello { .. } | Msg::Heartbeat => {}
            _ => return Err(NackReason::WrongDirection),
        }
        Ok(())
    }

    /// Body twist the active mode asks for now.
    fn mode_twist(&mut self) -> Twist {
        let m = &self.cfg.motion;
        match self.mode {
            Mode::Idle => Twist::zeros(),
            Mode::Twist { body, until_ms } => {
                if (self.now_ms.wrapping_sub(until_ms) as i32) >= 0 {
                    self.mode = Mode::Idle;
                    Twist::zeros()
                } else {
                    body
                }
            }
            Mode::Translate {
                target_x,
                target_y,
                heading,
                ..
            } => {
                let (ex, ey) = (target_x - self.pose.x, target_y - self.pose.y);
                let d = ex.hypot(ey);
                if d < m.translate_tolerance_m {
                    self.end_move(MoveStatus::Completed);
                    return Twist::zeros();
                }
                // Trapezoid-like profile: cruise, then v = sqrt(2 a d), then a P-term at the end.
                let v = m
                    .translate_speed_m_s
                    .min((2.0 * m.translate_accel_m_s2 * d).sqrt())
                    .min(TRANSLATE_KP * d);
                let (s, c) = self.pose.yaw.sin_cos();
                let (bx, by) = (c * ex + s * ey, -s * ex + c * ey); // world error in the body frame
                let wz = HEADING_KP * wrap_angle(heading - self.pose.yaw);
                Twist::new(v * bx / d, v * by / d, wz)
            }
            Mode::Rotate { total, rotated, .. } => {
                let rem = total - rotated;
                if rem.abs() < m.rotate_tolerance_deg.to_radians() {
                    self.end_move(MoveStatus::Completed);
                    return Twist::zeros();
                }
                let wmax = m.rotate_speed_deg_s.to_radians();
                let a = m.rotate_accel_deg_s2.to_radians();
                let w = wmax
                    .min((2.0 * a * rem.abs()).sqrt())
                    .min(ROTATE_KP * rem.abs());
                Twist::new(0.0, 0.0, w * rem.signum())
            }
        }
    }

    /// One control period ending at car time `now_ms`.
    pub fn tick(&mut self, now_ms: u32) {
        self.now_ms = now_ms;
        // (Frames may carry a receive stamp a little after this tick; the watchdog compares
        // with a signed difference, so that is harmless.)
        let dt = self.cfg.safety.control_period_ms as f64 / 1000.0;
        match self.watchdog.check(now_ms) {
            WatchdogState::JustTripped => {
                self.end_move(MoveStatus::Aborted);
                self.mode = Mode::Idle;
                self.brake();
                self.events.watchdog_trips.push(WatchdogTrip {
                    last_feed_ms: self.watchdog.last_feed_ms().unwrap_or(0),
                    trip_ms: now_ms,
                });
            }
            WatchdogState::Tripped => {
                self.mode = Mode::Idle;
                self.brake();
            }
            WatchdogState::Ok => {
                let body = self.mode_twist();
                let (body, clamped) = clamp_twist(&body, &self.cfg);
                let (w, sat) = self.kin.saturate(&self.kin.inverse(&body));
                if matches!(self.mode, Mode::Twist { .. }) {
                    self.saturated |= clamped || sat;
                }
                self.wheel_target = w;
            }
        }
        // First-order motor lag, acceleration-limited.
        let alpha = 1.0 - (-dt / self.cfg.motor.time_constant_s).exp();
        let max_dw = self.cfg.limits.max_wheel_accel_rad_s2 * dt;
        let dw = ((self.wheel_target - self.wheels) * alpha).map(|d| d.clamp(-max_dw, max_dw));
        self.wheels += dw;
        if self.wheels.amax() < 1e-4 && self.wheel_target.amax() == 0.0 {
            self.wheels = WheelSpeeds::zeros();
        }
        match (self.wheels.amax() == 0.0, self.wheels_zero_since_ms) {
            (true, None) => self.wheels_zero_since_ms = Some(now_ms),
            (false, Some(_)) => self.wheels_zero_since_ms = None,
            _ => {}
        }
        let twist = self.kin.forward(&self.wheels);
        self.pose.integrate(&twist, dt);
        if let Mode::Rotate {
            ref mut rotated, ..
        } = self.mode
        {
            *rotated += twist[2] * dt;
        }
        // Camera pitch servo, rate-limited.
        let step = self.cfg.limits.camera_pitch_rate_deg_s * dt;
        self.pitch_deg += (self.pitch_target_deg - self.pitch_deg).clamp(-step, step);
        if let Some(until) = self.beep_until_ms {
            if (now_ms.wrapping_sub(until) as i32) >= 0 {
                self.beep_until_ms = None;
            }
        }
        // Battery: idle draw plus a term per wheel speed; cosmetic but lets BATTERY_LOW fire.
        self.battery_mv -= (0.5 + 0.05 * self.wheels.abs().sum()) * dt;
        if (now_ms.wrapping_sub(self.next_telemetry_ms) as i32) >= 0 {
            self.next_telemetry_ms = now_ms.wrapping_add(self.cfg.safety.telemetry_period_ms);
            let t = self.telemetry();
            self.send_own(Msg::Telemetry(t));
        }
    }

    /// The telemetry record for the current state.
    pub fn telemetry(&self) -> Telemetry {
        let mut faults = 0;
        if self.watchdog.is_tripped() {
            faults |= FaultFlags::WATCHDOG;
        }
        if self.saturated {
            faults |= FaultFlags::SATURATED;
        }
        if self.battery_mv < self.cfg.battery.low_mv as f64 {
            faults |= FaultFlags::BATTERY_LOW;
        }
        if self.pitch_limited {
            faults |= FaultFlags::PITCH_LIMIT;
        }
        if let Some(t) = self.last_rx_error_ms {
            if self.now_ms.wrapping_sub(t) <= self.cfg.safety.telemetry_period_ms {
                faults |= FaultFlags::LINK_ERRORS;
            }
        }
        let active_move_seq = match self.mode {
            Mode::Translate { seq, .. } | Mode::Rotate { seq, .. } => seq,
            _ => 0,
        };
        Telemetry {
            time_ms: self.now_ms,
            wheel_rad_s: [
                self.wheels[0] as f32,
                self.wheels[1] as f32,
                self.wheels[2] as f32,
                self.wheels[3] as f32,
            ],
            x_m: self.pose.x as f32,
            y_m: self.pose.y as f32,
            yaw_rad: self.pose.yaw as f32,
            camera_pitch_deg: self.pitch_deg as f32,
            battery_mv: self.battery_mv.max(0.0) as u16,
            faults,
            active_move_seq,
            last_done_move_seq: self.last_done_move,
            rx_errors: (self.decoder.stats().rejected & 0xFFFF) as u16,
        }
    }
}

const TRANSLATE_KP: f64 = 5.0; // 1/s
const ROTATE_KP: f64 = 5.0; // 1/s
const HEADING_KP: f64 = 4.0; // 1/s

// ---------------------------------------------------------------------------------------------

/// A [`MockCar`] served on its own thread.
pub struct MockCarServer {
    car: Arc<Mutex<MockCar>>,
    stop: Arc<AtomicBool>,
    mute: Arc<AtomicBool>,
    boot: Instant,
    trip_wall: Arc<Mutex<Vec<Instant>>>,
    thread: Option<JoinHandle<()>>,
    // Kept open so the PTY master never sees EIO while no host is connected.
    _pty_slave: Option<serialport::TTYPort>,
    tty_path: Option<String>,
}

impl MockCarServer {
    /// Serve over any transport.
    pub fn spawn(transport: Box<dyn Transport>, cfg: CarConfig) -> io::Result<Self> {
        let (mut tx, mut rx) = transport.split()?;
        let car = Arc::new(Mutex::new(MockCar::new(cfg)));
        let stop = Arc::new(AtomicBool::new(false));
        let mute = Arc::new(AtomicBool::new(false));
        let boot = Instant::now();
        let trip_wall = Arc::new(Mutex::new(Vec::new()));
        let thread = {
            let (car, stop, mute, trip_wall) =
                (car.clone(), stop.clone(), mute.clone(), trip_wall.clone());
            std::thread::Builder::new()
                .name("mock-car".into())
                .spawn(move || {
                    let period = car.lock().unwrap().config().control_period();
                    let ms = |t: Instant| t.duration_since(boot).as_millis() as u32;
                    let mut next_tick = boot + period;
                    let mut buf = [0u8; 512];
                    let mut out = Vec::with_capacity(4096);
                    while !stop.load(Ordering::Relaxed) {
                        let now = Instant::now();
                        {
                            let mut c = car.lock().unwrap();
                            // Catch up if the thread was descheduled: simulated time follows wall time.
                            while next_tick <= now {
                                let trips = c.events().watchdog_trips.len();
                                c.tick(ms(next_tick));
                                if c.events().watchdog_trips.len() > trips {
                                    trip_wall.lock().unwrap().push(Instant::now());
                                }
                                next_tick += period;
                            }
                            std::mem::swap(c.outbox(), &mut out);
                        }
                        if !out.is_empty() && !mute.load(Ordering::Relaxed) {
                            // A host that went away is not the car's problem: keep simulating.
                            let _ = tx.send(&out);
                        }
                        out.clear();
                        let wait = next_tick.saturating_duration_since(Instant::now());
                        match rx.recv(&mut buf, wait) {
                            Ok(0) => {}
                            Ok(_) if mute.load(Ordering::Relaxed) => {}
                            Ok(n) => car.lock().unwrap().on_bytes(&buf[..n], ms(Instant::now())),
                            Err(_) => std::thread::sleep(wait),
                        }
                    }
                })?
        };
        Ok(Self {
            car,
            stop,
            mute,
            boot,
            trip_wall,
            thread: Some(thread),
            _pty_slave: None,
            tty_path: None,
        })
    }

    /// Serve on a fresh PTY pair; a host opens [`MockCarServer::tty_path`] with `serialport`.
    pub fn spawn_pty(cfg: CarConfig) -> io::Result<Self> {
        let (master, slave) = serialport::TTYPort::pair().map_err(io::Error::other)?;
        let path = slave
            .name()
            .ok_or_else(|| io::Error::other("PTY slave has no path"))?;
        let transport = SerialTransport::from_port(Box::new(master), "pty-master");
        let mut server = Self::spawn(Box::new(transport), cfg)?;
        server._pty_slave = Some(slave);
        server.tty_path = Some(path);
        Ok(server)
    }

    /// Path of the PTY slave, when serving on a PTY.
    pub fn tty_path(&self) -> Option<&str> {
        self.tty_path.as_deref()
    }

    /// Lock the car to inspect it.
    pub fn car(&self) -> MutexGuard<'_, MockCar> {
        self.car.lock().unwrap()
    }

    /// Wall-clock instant of car time 0.
    pub fn boot(&self) -> Instant {
        self.boot
    }

    /// Wall-clock instants at which the watchdog actually braked the wheels (the control tick
    /// ran), one per trip.
    pub fn watchdog_trip_instants(&self) -> Vec<Instant> {
        self.trip_wall.lock().unwrap().clone()
    }

    /// Car time (ms) of a wall-clock instant.
    pub fn car_ms(&self, t: Instant) -> u32 {
        t.duration_since(self.boot).as_millis() as u32
    }

    /// Simulate a dead link: drop everything in both directions while `true`.
    pub fn set_muted(&self, muted: bool) {
        self.mute.store(muted, Ordering::Relaxed);
    }
}

impl Drop for MockCarServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Sim {
        car: MockCar,
        t: u32,
        seq: u16,
    }

    impl Sim {
        fn new() -> Self {
            let mut s = Sim {
                car: MockCar::new(CarConfig::embedded_default()),
                t: 0,
                seq: 0,
            };
            s.send(Msg::Hello {
                version: PROTOCOL_VERSION,
            });
            s
        }
        fn send_seq(&mut self, seq: u16, msg: Msg) -> Vec<Frame> {
            let mut buf = [0u8; MAX_ENCODED_LEN];
            let n = encode_frame(seq, &msg, &mut buf);
            self.car.on_bytes(&buf[..n], self.t);
            self.drain()
        }
        fn send(&mut self, msg: Msg) -> Vec<Frame> {
            self.seq += 1;
            self.send_seq(self.seq, msg)
        }
        fn drain(&mut self) -> Vec<Frame> {
            let mut d = FrameDecoder::new();
            let mut out = Vec::new();
            d.feed(self.car.outbox(), |r| out.push(r.unwrap()));
            self.car.outbox().clear();
            out
        }
        /// Run `ms` of car time, feeding heartbeats every 100 ms like a live host.
        fn run(&mut self, ms: u32, heartbeats: bool) -> Vec<Frame> {
            let mut out = Vec::new();
            for _ in 0..ms / 10 {
                self.t += 10;
                if heartbeats && self.t.is_multiple_of(100) {
                    out.extend(self.send_seq(0, Msg::Heartbeat));
                }
                self.car.tick(self.t);
                out.extend(self.drain());
            }
            out
        }
    }

    #[test]
    fn translate_reaches_target_and_reports_done() {
        let mut s = Sim::new();
        let r = s.send(Msg::Translate {
            dx_m: 0.1,
            dy_m: 0.0,
        });
        assert_eq!(r[0].msg, Msg::Ack { seq: 2 });
        let out = s.run(3000, true);
        assert!(out.iter().any(|f| f.msg
            == Msg::MoveDone {
                seq: 2,
                status: MoveStatus::Completed
            }));
        let p = s.car.pose();
        assert!(
            (p.x - 0.1).abs() < 0.002 && p.y.abs() < 0.001 && p.yaw.abs() < 0.005,
            "{p:?}"
        );
    }

    #[test]
    fn rotate_reaches_target() {
        let mut s = Sim::new();
        s.send(Msg::Rotate { yaw_deg: -90.0 });
        let out = s.run(4000, true);
        assert!(out.iter().any(|f| matches!(
            f.msg,
            Msg::MoveDone {
                status: MoveStatus::Completed,
                ..
            }
        )));
        assert!(
            (s.car.pose().yaw.to_degrees() + 90.0).abs() < 0.5,
            "{:?}",
            s.car.pose()
        );
    }

    #[test]
    fn duplicate_is_acked_not_executed() {
        let mut s = Sim::new();
        s.send_seq(
            10,
            Msg::Beep {
                freq_hz: 440,
                duration_ms: 100,
            },
        );
        let r = s.send_seq(
            10,
            Msg::Beep {
                freq_hz: 440,
                duration_ms: 100,
            },
        );
        assert_eq!(r[0].msg, Msg::Ack { seq: 10 });
        assert_eq!(s.car.events().beeps, 1);
        assert_eq!(s.car.events().duplicates, 1);
    }

    #[test]
    fn retransmitted_invalid_command_is_nacked_again() {
        let mut s = Sim::new();
        let bad = Msg::Translate {
            dx_m: f32::NAN,
            dy_m: 0.0,
        };
        assert_eq!(
            s.send_seq(5, bad)[0].msg,
            Msg::Nack {
                seq: 5,
                reason: NackReason::InvalidArgument
            }
        );
        assert_eq!(
            s.send_seq(5, bad)[0].msg,
            Msg::Nack {
                seq: 5,
                reason: NackReason::InvalidArgument
            }
        );
        assert!(s.car.executed().is_empty());
    }

    #[test]
    fn commands_before_handshake_are_refused() {
        let mut car = MockCar::new(CarConfig::embedded_default());
        let mut buf = [0u8; MAX_ENCODED_LEN];
        let n = encode_frame(1, &Msg::Stop, &mut buf);
        car.on_bytes(&buf[..n], 0);
        let mut d = FrameDecoder::new();
        let mut got = Vec::new();
        d.feed(car.outbox(), |r| got.push(r.unwrap().msg));
        assert_eq!(
            got,
            vec![Msg::Nack {
                seq: 1,
                reason: NackReason::VersionMismatch
            }]
        );
    }

    #[test]
    fn watchdog_brakes_within_timeout_plus_one_period() {
        let mut s = Sim::new();
        s.send(Msg::Twist(car_protocol::Twist {
            vx: 0.3,
            vy: 0.0,
            wz: 0.0,
            duration_ms: 10_000,
        }));
        let last_feed = s.t;
        s.run(200, false);
        assert!(s.car.wheels().amax() > 1.0, "moving");
        s.run(200, false);
        let trips = &s.car.events().watchdog_trips;
        assert_eq!(trips.len(), 1);
        assert_eq!(trips[0].last_feed_ms, last_feed);
        assert!(trips[0].trip_ms - last_feed <= 300 + 10, "{trips:?}");
        assert_eq!(s.car.wheels().amax(), 0.0);
        assert!(s.car.telemetry().faults & FaultFlags::WATCHDOG != 0);
    }

    #[test]
    fn twist_is_clamped_on_the_car() {
        let mut s = Sim::new();
        s.send(Msg::Twist(car_protocol::Twist {
            vx: 5.0,
            vy: 0.0,
            wz: 0.0,
            duration_ms: 2000,
        }));
        s.run(1000, true);
        let v = s.car.kin.forward(&s.car.wheels());
        assert!(v[0] <= 0.5 + 1e-6 && v[0] > 0.45, "{v}");
        assert!(s.car.telemetry().faults & FaultFlags::SATURATED != 0);
    }

    #[test]
    fn heartbeats_keep_a_long_twist_alive_then_it_ends() {
        let mut s = Sim::new();
        s.send(Msg::Twist(car_protocol::Twist {
            vx: 0.2,
            vy: 0.0,
            wz: 0.0,
            duration_ms: 1000,
        }));
        s.run(900, true);
        assert!(s.car.events().watchdog_trips.is_empty());
        assert!(s.car.wheels().amax() > 1.0);
        s.run(600, true);
        assert_eq!(
            s.car.wheels().amax(),
            0.0,
            "twist expired and the motors settled"
        );
        assert!((s.car.pose().x - 0.2).abs() < 0.02, "{:?}", s.car.pose());
    }

    #[test]
    fn camera_pitch_is_rate_limited_and_clamped() {
        let mut s = Sim::new();
        s.send(Msg::CameraPitch { pitch_deg: 80.0 });
        s.run(100, true);
        assert!(
            (s.car.camera_pitch_deg() - 9.0).abs() < 1e-9,
            "{}",
            s.car.camera_pitch_deg()
        );
        s.run(1000, true);
        assert!((s.car.camera_pitch_deg() - 30.0).abs() < 1e-9);
        assert!(s.car.telemetry().faults & FaultFlags::PITCH_LIMIT != 0);
    }
}
