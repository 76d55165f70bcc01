//! Wire protocol between the host (edge runtime, CLI) and the Mecanum car's motor controller.
//!
//! `#![no_std]`, no allocation: the same crate is compiled into the firmware, the mock car and
//! the host. Layers, bottom up:
//!
//! * [`cobs`]: Consistent Overhead Byte Stuffing, so `0x00` only ever appears as the frame
//!   delimiter and a receiver can resynchronise after garbage by waiting for the next `0x00`.
//! * [`frame`]: `[msg id u8 | seq u16 LE | payload | CRC-32C u32 LE]`, COBS-encoded, then `0x00`.
//!   [`frame::FrameDecoder`] is the streaming accumulator that resyncs after garbage, overlong
//!   or truncated frames.
//! * [`msg`]: every message type with its fixed little-endian payload layout.
//! * [`gate`]: firmware-side sequence gate (duplicate suppression for retransmits) and the
//!   watchdog, both driven by an injected millisecond clock.
//!
//! The byte-exact layout is documented in `docs/ARCHITECTURE.md` ("Wire protocol").
#![no_std]
#![forbid(unsafe_code)]

pub mod cobs;
pub mod crc;
pub mod frame;
pub mod gate;
pub mod msg;

pub use frame::{
    decode_frame, encode_frame, DecodeError, Frame, FrameDecoder, MAX_ENCODED_LEN, MAX_RAW_LEN,
};
pub use msg::{FaultFlags, MoveStatus, Msg, NackReason, Telemetry, Twist};

/// Protocol version sent in the handshake. Bump on any incompatible layout change.
pub const PROTOCOL_VERSION: u16 = 1;

/// Wrapping sequence-number comparison (RFC 1982 serial-number arithmetic on u16):
/// `true` when `a` was issued after `b`.
pub const fn seq_newer(a: u16, b: u16) -> bool {
    (a.wrapping_sub(b) as i16) > 0
}
