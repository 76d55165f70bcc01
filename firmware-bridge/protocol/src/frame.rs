//! Framing: `COBS([id u8 | seq u16 LE | payload | crc32c u32 LE]) ++ [0x00]`.
//!
//! The CRC covers id, seq and payload. The payload length is implied by the id (fixed layouts),
//! so a frame whose length disagrees with its id is rejected even if its CRC matches.
//!
//! ```text
//!  raw:     | id | seq lo | seq hi | payload (0..=MAX_PAYLOAD_LEN) | crc0 crc1 crc2 crc3 |
//!  wire:    | COBS(raw) (no 0x00 inside)                                  | 0x00 |
//! ```

use crate::cobs;
use crate::crc::crc32c;
use crate::msg::{payload_len, Msg, PayloadError, MAX_PAYLOAD_LEN};

/// Header (id + seq) length.
pub const HEADER_LEN: usize = 3;
/// CRC trailer length.
pub const CRC_LEN: usize = 4;
/// Largest unencoded frame.
pub const MAX_RAW_LEN: usize = HEADER_LEN + MAX_PAYLOAD_LEN + CRC_LEN;
/// Smallest unencoded frame (no payload).
pub const MIN_RAW_LEN: usize = HEADER_LEN + CRC_LEN;
/// Largest frame on the wire, COBS overhead and the `0x00` delimiter included.
pub const MAX_ENCODED_LEN: usize = cobs::max_encoded_len(MAX_RAW_LEN) + 1;

/// A decoded frame: sequence number and message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub seq: u16,
    pub msg: Msg,
}

/// Why a received frame was rejected. Small and `Copy`: it sits on the hot receive path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecodeError {
    /// More bytes than [`MAX_ENCODED_LEN`] arrived without a delimiter; they were discarded up
    /// to the next `0x00`.
    Overlong,
    /// Invalid COBS code sequence.
    Cobs,
    /// Shorter than header + CRC (includes truncated frames).
    TooShort { len: usize },
    /// CRC mismatch.
    Crc { expected: u32, got: u32 },
    /// Id, length or enum field invalid.
    Payload(PayloadError),
}

/// Encode one frame into `out`; returns the number of bytes written, delimiter included.
pub fn encode_frame(seq: u16, msg: &Msg, out: &mut [u8; MAX_ENCODED_LEN]) -> usize {
    let mut raw = [0u8; MAX_RAW_LEN];
    raw[0] = msg.id();
    raw[1..3].copy_from_slice(&seq.to_le_bytes());
    let n = msg.write_payload(&mut raw[HEADER_LEN..HEADER_LEN + MAX_PAYLOAD_LEN]);
    let body = HEADER_LEN + n;
    let crc = crc32c(&raw[..body]);
    raw[body..body + CRC_LEN].copy_from_slice(&crc.to_le_bytes());
    let len = match cobs::encode(&raw[..body + CRC_LEN], &mut out[..]) {
        Ok(len) => len,
        // `out` is sized for the largest frame at compile time.
        Err(_) => unreachable!("MAX_ENCODED_LEN covers every message"),
    };
    out[len] = 0;
    len + 1
}

/// Decode one COBS block (the bytes between two delimiters, delimiter excluded) in place.
pub fn decode_frame(block: &mut [u8]) -> Result<Frame, DecodeError> {
    let n = cobs::decode_in_place(block).map_err(|_| DecodeError::Cobs)?;
    let raw = &block[..n];
    if n < MIN_RAW_LEN {
        return Err(DecodeError::TooShort { len: n });
    }
    let body = n - CRC_LEN;
    let mut crc_bytes = [0u8; 4];
    crc_bytes.copy_from_slice(&raw[body..]);
    let got = u32::from_le_bytes(crc_bytes);
    let expected = crc32c(&raw[..body]);
    if got != expected {
        return Err(DecodeError::Crc { expected, got });
    }
    let id = raw[0];
    if payload_len(id).is_none() {
        return Err(DecodeError::Payload(PayloadError::UnknownId(id)));
    }
    let seq = u16::from_le_bytes([raw[1], raw[2]]);
    let msg = Msg::read_payload(id, &raw[HEADER_LEN..body]).map_err(DecodeError::Payload)?;
    Ok(Frame { seq, msg })
}

/// Counters kept by [`FrameDecoder`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecoderStats {
    pub frames: u32,
    pub rejected: u32,
    pub bytes: u64,
}

/// Streaming accumulator: feed bytes as they arrive, get frames or errors at each delimiter.
///
/// Resynchronisation: any garbage is confined to the block it lands in, because `0x00` can
/// only be a delimiter. A truncated frame merges with the next block, fails its CRC, and the
/// frame after it decodes normally. Blocks longer than [`MAX_ENCODED_LEN`] are dropped whole.
/// Empty blocks (two delimiters in a row) are ignored, so a sender may prefix a `0x00` to flush
/// a receiver's partial state.
#[derive(Debug, Clone)]
pub struct FrameDecoder {
    buf: [u8; MAX_ENCODED_LEN],
    len: usize,
    overflowed: bool,
    stats: DecoderStats,
}

impl Default for FrameDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameDecoder {
    pub const fn new() -> Self {
        Self {
            buf: [0; MAX_ENCODED_LEN],
            len: 0,
            overflowed: false,
            stats: DecoderStats {
                frames: 0,
                rejected: 0,
                bytes: 0,
            },
        }
    }

    /// Counters since creation.
    pub fn stats(&self) -> DecoderStats {
        self.stats
    }

    /// Drop any partial frame.
    pub fn reset(&mut self) {
        self.len = 0;
        self.overflowed = false;
    }

    /// Feed one byte; returns a result when the byte closed a non-empty block.
    pub fn push(&mut self, byte: u8) -> Option<Result<Frame, DecodeError>> {
        self.stats.bytes += 1;
        if byte != 0 {
            if self.len < self.buf.len() {
                self.buf[self.len] = byte;
                self.len += 1;
            } else {
                self.overflowed = true;
            }
            return None;
        }
        let len = core::mem::replace(&mut self.len, 0);
        let result = if core::mem::replace(&mut self.overflowed, false) {
            Err(DecodeError::Overlong)
        } else if len == 0 {
            return None;
        } else {
            decode_frame(&mut self.buf[..len])
        };
        match result {
            Ok(_) => self.stats.frames += 1,
            Err(_) => self.stats.rejected += 1,
        }
        Some(result)
    }

    /// Feed a slice, calling `on_frame` for every completed block.
    pub fn feed(&mut self, bytes: &[u8], mut on_frame: impl FnMut(Result<Frame, DecodeError>)) {
        for &b in bytes {
            if let Some(r) = self.push(b) {
                on_frame(r);
            }
        }
    }
}

/// The fuzz harness body, shared by `fuzz/fuzz_targets/decode_stream.rs` and the corpus replay
/// test. Invariants checked on arbitrary input: no panic; every decoded frame re-encodes to a
/// frame that decodes to itself; the decoder's counters add up.
#[doc(hidden)]
pub fn fuzz_decode_stream(data: &[u8]) {
    let mut d = FrameDecoder::new();
    let mut seen = 0u32;
    d.feed(data, |r| {
        seen += 1;
        if let Ok(frame) = r {
            let mut out = [0u8; MAX_ENCODED_LEN];
            let n = encode_frame(frame.seq, &frame.msg, &mut out);
            assert!(n <= MAX_ENCODED_LEN && out[n - 1] == 0);
            let again = decode_frame(&mut out[..n - 1]).expect("re-encoded frame must decode");
            // Compare bit patterns: NaN payloads are legal on the wire.
            let mut a = [0u8; MAX_ENCODED_LEN];
            let mut b = [0u8; MAX_ENCODED_LEN];
            let na = encode_frame(again.seq, &again.msg, &mut a);
            let nb = encode_frame(frame.seq, &frame.msg, &mut b);
            assert_eq!(a[..na], b[..nb]);
        }
    });
    let s = d.stats();
    assert_eq!(s.frames + s.rejected, seen);
    assert_eq!(s.bytes, data.len() as u64);
}
