//! Every message on the wire, with its fixed little-endian payload layout.
//!
//! Host → car ids are `0x01..=0x7F`, car → host ids `0x80..=0xFF`. All multi-byte fields are
//! little-endian; `f32` is IEEE-754 binary32. Units are SI except where the name says otherwise
//! (degrees for operator-facing angles, milliseconds for durations). Axes follow REP-103:
//! x forward, y left, yaw counter-clockwise positive.

/// Body twist held for a duration, then the car decelerates to rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Twist {
    /// Forward velocity, m/s.
    pub vx: f32,
    /// Leftward velocity, m/s.
    pub vy: f32,
    /// Yaw rate, rad/s, counter-clockwise positive.
    pub wz: f32,
    /// How long to hold the twist, ms (the watchdog still applies).
    pub duration_ms: u16,
}

/// Periodic state report from the car.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Telemetry {
    /// Car clock, ms since boot (wraps after ~49 days).
    pub time_ms: u32,
    /// Measured wheel speeds, rad/s, order front-left, front-right, rear-left, rear-right.
    pub wheel_rad_s: [f32; 4],
    /// Odometry pose in the odom frame: x, y in m, yaw in rad.
    pub x_m: f32,
    pub y_m: f32,
    pub yaw_rad: f32,
    /// Camera pitch, degrees, positive = up.
    pub camera_pitch_deg: f32,
    /// Battery voltage, mV.
    pub battery_mv: u16,
    /// [`FaultFlags`] bits.
    pub faults: u16,
    /// Sequence number of the discrete move in progress (0 when none).
    pub active_move_seq: u16,
    /// Sequence number of the last discrete move that completed (0 when none yet).
    pub last_done_move_seq: u16,
    /// Frames the car rejected (CRC, COBS, length, unknown id) since boot, wrapping.
    pub rx_errors: u16,
}

/// Fault bits in [`Telemetry::faults`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FaultFlags;
impl FaultFlags {
    /// The watchdog stopped the motors; cleared by the next valid command.
    pub const WATCHDOG: u16 = 1 << 0;
    /// A commanded twist was scaled down to respect the wheel-speed limit.
    pub const SATURATED: u16 = 1 << 1;
    /// Battery below the low-voltage threshold.
    pub const BATTERY_LOW: u16 = 1 << 2;
    /// The camera pitch hit its mechanical limit.
    pub const PITCH_LIMIT: u16 = 1 << 3;
    /// A frame was rejected within the last telemetry period.
    pub const LINK_ERRORS: u16 = 1 << 4;
}

/// Why a command was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum NackReason {
    /// A field is NaN or infinite, or outside what the car can ever do.
    InvalidArgument = 1,
    /// The handshake was not done or the versions differ.
    VersionMismatch = 2,
    /// A car → host message was sent to the car.
    WrongDirection = 3,
    /// The car is in a fault state that refuses motion (reserved for firmware use).
    Busy = 4,
}

impl NackReason {
    const fn from_u8(v: u8) -> Option<Self> {
        Some(match v {
            1 => Self::InvalidArgument,
            2 => Self::VersionMismatch,
            3 => Self::WrongDirection,
            4 => Self::Busy,
            _ => return None,
        })
    }
}

/// How a discrete move ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum MoveStatus {
    /// Reached the target within tolerance.
    Completed = 0,
    /// Replaced by a newer motion command.
    Preempted = 1,
    /// Stopped by a stop command or the watchdog.
    Aborted = 2,
}

impl MoveStatus {
    const fn from_u8(v: u8) -> Option<Self> {
        Some(match v {
            0 => Self::Completed,
            1 => Self::Preempted,
            2 => Self::Aborted,
            _ => return None,
        })
    }
}

/// One message. The variant fixes the id and the payload layout (see [`Msg::id`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Msg {
    // ---- host → car ----
    /// Version handshake; the car answers [`Msg::HelloAck`].
    Hello { version: u16 },
    /// Keeps the watchdog fed while no other command is due.
    Heartbeat,
    /// Stop all motion now (brake), abort any move.
    Stop,
    /// Body twist for a duration.
    Twist(Twist),
    /// Discrete move: translate by (dx, dy) metres in the body frame at the start of the move.
    Translate { dx_m: f32, dy_m: f32 },
    /// Discrete move: yaw in place by this many degrees (counter-clockwise positive).
    Rotate { yaw_deg: f32 },
    /// Set the camera pitch motor to an absolute angle, degrees (positive = up).
    CameraPitch { pitch_deg: f32 },
    /// Sound the beeper.
    Beep { freq_hz: u16, duration_ms: u16 },
    // ---- car → host ----
    /// Handshake answer: protocol version, firmware version, watchdog timeout, max frame size.
    HelloAck {
        version: u16,
        firmware: [u8; 3],
        watchdog_ms: u16,
        max_frame: u16,
    },
    /// The command with this sequence number was accepted (or was a duplicate of one that was).
    Ack { seq: u16 },
    /// The command with this sequence number was refused.
    Nack { seq: u16, reason: NackReason },
    /// Periodic state.
    Telemetry(Telemetry),
    /// The discrete move started by the command `seq` ended.
    MoveDone { seq: u16, status: MoveStatus },
}

/// Message ids.
pub mod id {
    pub const HELLO: u8 = 0x01;
    pub const HEARTBEAT: u8 = 0x02;
    pub const STOP: u8 = 0x03;
    pub const TWIST: u8 = 0x10;
    pub const TRANSLATE: u8 = 0x11;
    pub const ROTATE: u8 = 0x12;
    pub const CAMERA_PITCH: u8 = 0x13;
    pub const BEEP: u8 = 0x14;
    pub const HELLO_ACK: u8 = 0x81;
    pub const ACK: u8 = 0x82;
    pub const NACK: u8 = 0x83;
    pub const TELEMETRY: u8 = 0x84;
    pub const MOVE_DONE: u8 = 0x85;
}

/// Payload length in bytes for a message id, `None` for an unknown id.
pub const fn payload_len(msg_id: u8) -> Option<usize> {
    Some(match msg_id {
        id::HELLO => 2,
        id::HEARTBEAT | id::STOP => 0,
        id::TWIST => 14,
        id::TRANSLATE => 8,
        id::ROTATE | id::CAMERA_PITCH | id::BEEP => 4,
        id::HELLO_ACK => 9,
        id::ACK => 2,
        id::NACK | id::MOVE_DONE => 3,
        id::TELEMETRY => 46,
        _ => return None,
    })
}

/// Every id, for tables and tests.
pub const ALL_IDS: [u8; 13] = [
    id::HELLO,
    id::HEARTBEAT,
    id::STOP,
    id::TWIST,
    id::TRANSLATE,
    id::ROTATE,
    id::CAMERA_PITCH,
    id::BEEP,
    id::HELLO_ACK,
    id::ACK,
    id::NACK,
    id::TELEMETRY,
    id::MOVE_DONE,
];

/// Largest payload of any message, known at compile time.
pub const MAX_PAYLOAD_LEN: usize = {
    let mut max = 0;
    let mut i = 0;
    while i < ALL_IDS.len() {
        let n = match payload_len(ALL_IDS[i]) {
            Some(n) => n,
            None => panic!("id without payload length"),
        };
        if n > max {
            max = n;
        }
        i += 1;
    }
    max
};

struct Writer<'a> {
    buf: &'a mut [u8],
    pos: usize,
}

impl Writer<'_> {
    fn bytes(&mut self, b: &[u8]) {
        self.buf[self.pos..self.pos + b.len()].copy_from_slice(b);
        self.pos += b.len();
    }
    fn u8(&mut self, v: u8) {
        self.bytes(&[v]);
    }
    fn u16(&mut self, v: u16) {
        self.bytes(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.bytes(&v.to_le_bytes());
    }
}

struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        out.copy_from_slice(&self.buf[self.pos..self.pos + N]);
        self.pos += N;
        out
    }
    fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.take())
    }
}

/// Why a payload could not be parsed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PayloadError {
    UnknownId(u8),
    /// Payload length differs from the id's fixed length.
    Length {
        id: u8,
        expected: usize,
        got: usize,
    },
    /// An enum field holds a value with no meaning.
    BadEnum {
        id: u8,
        value: u8,
    },
}

impl Msg {
    /// Message id on the wire.
    pub const fn id(&self) -> u8 {
        match self {
            Msg::Hello { .. } => id::HELLO,
            Msg::Heartbeat => id::HEARTBEAT,
            Msg::Stop => id::STOP,
            Msg::Twist(_) => id::TWIST,
            Msg::Translate { .. } => id::TRANSLATE,
            Msg::Rotate { .. } => id::ROTATE,
            Msg::CameraPitch { .. } => id::CAMERA_PITCH,
            Msg::Beep { .. } => id::BEEP,
            Msg::HelloAck { .. } => id::HELLO_ACK,
            Msg::Ack { .. } => id::ACK,
            Msg::Nack { .. } => id::NACK,
            Msg::Telemetry(_) => id::TELEMETRY,
            Msg::MoveDone { .. } => id::MOVE_DONE,
        }
    }

    /// `true` for messages the host sends to the car.
    pub const fn is_host_to_car(&self) -> bool {
        self.id() < 0x80
    }

    /// `true` for commands that start or change motion (these feed the motion state machine;
    /// heartbeats and handshakes only feed the watchdog).
    pub const fn is_motion(&self) -> bool {
        matches!(
            self,
            Msg::Stop
                | Msg::Twist(_)
                | Msg::Translate { .. }
                | Msg::Rotate { .. }
                | Msg::CameraPitch { .. }
        )
    }

    /// Write the payload into `out` (at least [`MAX_PAYLOAD_LEN`] bytes); returns its length.
    pub fn write_payload(&self, out: &mut [u8]) -> usize {
        let mut w = Writer { buf: out, pos: 0 };
        match *self {
            Msg::Hello { version } => w.u16(version),
            Msg::Heartbeat | Msg::Stop => {}
            Msg::Twist(t) => {
                w.f32(t.vx);
                w.f32(t.vy);
                w.f32(t.wz);
                w.u16(t.duration_ms);
            }
            Msg::Translate { dx_m, dy_m } => {
                w.f32(dx_m);
                w.f32(dy_m);
            }
            Msg::Rotate { yaw_deg } => w.f32(yaw_deg),
            Msg::CameraPitch { pitch_deg } => w.f32(pitch_deg),
            Msg::Beep {
                freq_hz,
                duration_ms,
            } => {
                w.u16(freq_hz);
                w.u16(duration_ms);
            }
            Msg::HelloAck {
                version,
                firmware,
                watchdog_ms,
                max_frame,
            } => {
                w.u16(version);
                w.bytes(&firmware);
                w.u16(watchdog_ms);
                w.u16(max_frame);
            }
            Msg::Ack { seq } => w.u16(seq),
            Msg::Nack { seq, reason } => {
                w.u16(seq);
                w.u8(reason as u8);
            }
            Msg::Telemetry(t) => {
                w.u32(t.time_ms);
                for s in t.wheel_rad_s {
                    w.f32(s);
                }
                w.f32(t.x_m);
                w.f32(t.y_m);
                w.f32(t.yaw_rad);
                w.f32(t.camera_pitch_deg);
                w.u16(t.battery_mv);
                w.u16(t.faults);
                w.u16(t.active_move_seq);
                w.u16(t.last_done_move_seq);
                w.u16(t.rx_errors);
            }
            Msg::MoveDone { seq, status } => {
                w.u16(seq);
                w.u8(status as u8);
            }
        }
        debug_assert_eq!(Some(w.pos), payload_len(self.id()));
        w.pos
    }

    /// Parse a payload for `msg_id`; the length must match the id's fixed length exactly.
    pub fn read_payload(msg_id: u8, payload: &[u8]) -> Result<Msg, PayloadError> {
        let expected = payload_len(msg_id).ok_or(PayloadError::UnknownId(msg_id))?;
        if payload.len() != expected {
            return Err(PayloadError::Length {
                id: msg_id,
                expected,
                got: payload.len(),
            });
        }
        let mut r = Reader {
            buf: payload,
            pos: 0,
        };
        let msg = match msg_id {
            id::HELLO => Msg::Hello { version: r.u16() },
            id::HEARTBEAT => Msg::Heartbeat,
            id::STOP => Msg::Stop,
            id::TWIST => Msg::Twist(Twist {
                vx: r.f32(),
                vy: r.f32(),
                wz: r.f32(),
                duration_ms: r.u16(),
            }),
            id::TRANSLATE => Msg::Translate {
                dx_m: r.f32(),
                dy_m: r.f32(),
            },
            id::ROTATE => Msg::Rotate { yaw_deg: r.f32() },
            id::CAMERA_PITCH => Msg::CameraPitch { pitch_deg: r.f32() },
            id::BEEP => Msg::Beep {
                freq_hz: r.u16(),
                duration_ms: r.u16(),
            },
            id::HELLO_ACK => Msg::HelloAck {
                version: r.u16(),
                firmware: r.take(),
                watchdog_ms: r.u16(),
                max_frame: r.u16(),
            },
            id::ACK => Msg::Ack { seq: r.u16() },
            id::NACK => {
                let seq = r.u16();
                let v = r.u8();
                let reason = NackReason::from_u8(v).ok_or(PayloadError::BadEnum {
                    id: msg_id,
                    value: v,
                })?;
                Msg::Nack { seq, reason }
            }
            id::TELEMETRY => Msg::Telemetry(Telemetry {
                time_ms: r.u32(),
                wheel_rad_s: [r.f32(), r.f32(), r.f32(), r.f32()],
                x_m: r.f32(),
                y_m: r.f32(),
                yaw_rad: r.f32(),
                camera_pitch_deg: r.f32(),
                battery_mv: r.u16(),
                faults: r.u16(),
                active_move_seq: r.u16(),
                last_done_move_seq: r.u16(),
                rx_errors: r.u16(),
            }),
            id::MOVE_DONE => {
                let seq = r.u16();
                let v = r.u8();
                let status = MoveStatus::from_u8(v).ok_or(PayloadError::BadEnum {
                    id: msg_id,
                    value: v,
                })?;
                Msg::MoveDone { seq, status }
            }
            _ => return Err(PayloadError::UnknownId(msg_id)),
        };
        Ok(msg)
    }
}
