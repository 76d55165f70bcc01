//! Golden bytes. The expected frames were computed by an independent Python implementation of
//! CRC-32C (bitwise, poly 0x82F63B78 reflected) and COBS, not by this crate.

use car_protocol::cobs;
use car_protocol::crc::crc32c;
use car_protocol::{encode_frame, FrameDecoder, Msg, Telemetry, Twist, MAX_ENCODED_LEN};

fn enc(seq: u16, msg: Msg) -> Vec<u8> {
    let mut out = [0u8; MAX_ENCODED_LEN];
    let n = encode_frame(seq, &msg, &mut out);
    out[..n].to_vec()
}

#[test]
fn crc32c_check_value() {
    // The catalogue's check value for CRC-32/ISCSI.
    assert_eq!(crc32c(b"123456789"), 0xE306_9283);
}

#[test]
fn cobs_reference_vectors() {
    let cases: &[(&[u8], &[u8])] = &[
        (&[0x00], &[0x01, 0x01]),
        (&[0x00, 0x00], &[0x01, 0x01, 0x01]),
        (&[0x11, 0x22, 0x00, 0x33], &[0x03, 0x11, 0x22, 0x02, 0x33]),
        (&[0x11, 0x22, 0x33, 0x44], &[0x05, 0x11, 0x22, 0x33, 0x44]),
        (&[0x11, 0x00, 0x00, 0x00], &[0x02, 0x11, 0x01, 0x01, 0x01]),
    ];
    for (raw, wire) in cases {
        let mut out = [0u8; 16];
        let n = cobs::encode(raw, &mut out).unwrap();
        assert_eq!(&out[..n], *wire, "encode {raw:02X?}");
        let mut back = wire.to_vec();
        let m = cobs::decode_in_place(&mut back).unwrap();
        assert_eq!(&back[..m], *raw, "decode {wire:02X?}");
    }
    // 254 non-zero bytes fill one block exactly; 255 bytes starting with 0 need two codes.
    let long: Vec<u8> = (1..=254u8).collect();
    let mut out = vec![0u8; cobs::max_encoded_len(long.len())];
    let n = cobs::encode(&long, &mut out).unwrap();
    assert_eq!(out[0], 0xFF);
    assert_eq!(&out[1..n], &long[..]);
    let mut with_zero = vec![0u8];
    with_zero.extend(1..=254u8);
    let mut out = vec![0u8; cobs::max_encoded_len(with_zero.len())];
    let n = cobs::encode(&with_zero, &mut out).unwrap();
    assert_eq!(&out[..2], &[0x01, 0xFF]);
    let m = cobs::decode_in_place(&mut out[..n]).unwrap();
    assert_eq!(&out[..m], &with_zero[..]);
}

#[test]
fn golden_heartbeat() {
    assert_eq!(
        enc(1, Msg::Heartbeat),
        [0x03, 0x02, 0x01, 0x01, 0x04, 0x69, 0xA9, 0x3C, 0x00]
    );
}

#[test]
fn golden_stop() {
    assert_eq!(
        enc(0x1234, Msg::Stop),
        [0x08, 0x03, 0x34, 0x12, 0xCE, 0xA7, 0xEB, 0x75, 0x00]
    );
}

#[test]
fn golden_twist() {
    let msg = Msg::Twist(Twist {
        vx: 0.5,
        vy: -0.25,
        wz: 1.0,
        duration_ms: 1500,
    });
    assert_eq!(
        enc(7, msg),
        [
            0x03, 0x10, 0x07, 0x01, 0x01, 0x01, 0x02, 0x3F, 0x01, 0x03, 0x80, 0xBE, 0x01, 0x09,
            0x80, 0x3F, 0xDC, 0x05, 0x87, 0x17, 0xD2, 0x4A, 0x00
        ]
    );
}

#[test]
fn golden_translate_and_rotate() {
    assert_eq!(
        enc(
            300,
            Msg::Translate {
                dx_m: 0.1,
                dy_m: 0.0
            }
        ),
        [
            0x08, 0x11, 0x2C, 0x01, 0xCD, 0xCC, 0xCC, 0x3D, 0x01, 0x01, 0x01, 0x05, 0xCE, 0x34,
            0x77, 0xC6, 0x00
        ]
    );
    assert_eq!(
        enc(9, Msg::Rotate { yaw_deg: 90.0 }),
        [0x03, 0x12, 0x09, 0x01, 0x01, 0x07, 0xB4, 0x42, 0xB0, 0x5E, 0x12, 0x2D, 0x00]
    );
}

#[test]
fn golden_ack() {
    assert_eq!(
        enc(2, Msg::Ack { seq: 7 }),
        [0x03, 0x82, 0x02, 0x02, 0x07, 0x05, 0xF5, 0x96, 0xF8, 0x9E, 0x00]
    );
}

#[test]
fn golden_telemetry() {
    let t = Telemetry {
        time_ms: 123_456,
        wheel_rad_s: [1.0, -1.0, 2.0, -2.0],
        x_m: 0.5,
        y_m: 0.25,
        yaw_rad: 1.570_796_4,
        camera_pitch_deg: -10.0,
        battery_mv: 12_000,
        faults: 0x11,
        active_move_seq: 5,
        last_done_move_seq: 4,
        rx_errors: 2,
    };
    let expected: [u8; 55] = [
        0x03, 0x84, 0x03, 0x04, 0x40, 0xE2, 0x01, 0x01, 0x01, 0x03, 0x80, 0x3F, 0x01, 0x03, 0x80,
        0xBF, 0x01, 0x01, 0x02, 0x40, 0x01, 0x01, 0x02, 0xC0, 0x01, 0x01, 0x02, 0x3F, 0x01, 0x07,
        0x80, 0x3E, 0xDB, 0x0F, 0xC9, 0x3F, 0x01, 0x06, 0x20, 0xC1, 0xE0, 0x2E, 0x11, 0x02, 0x05,
        0x02, 0x04, 0x02, 0x02, 0x05, 0x05, 0x1A, 0x7E, 0xC0, 0x00,
    ];
    let bytes = enc(3, Msg::Telemetry(t));
    assert_eq!(bytes, expected);
    // Telemetry is the largest message: its frame is exactly the compile-time maximum.
    assert_eq!(bytes.len(), MAX_ENCODED_LEN);
    let mut d = FrameDecoder::new();
    let mut got = None;
    d.feed(&bytes, |r| got = Some(r.unwrap()));
    assert_eq!(got.unwrap().msg, Msg::Telemetry(t));
}
