//! Property tests: every message round-trips; the streaming decoder resyncs after garbage,
//! truncation and bit flips, and never yields a frame that was not sent.

use car_protocol::frame::{decode_frame, DecodeError};
use car_protocol::msg::{MoveStatus, NackReason};
use car_protocol::{encode_frame, Frame, FrameDecoder, Msg, Telemetry, Twist, MAX_ENCODED_LEN};
use proptest::prelude::*;

fn any_f32() -> impl Strategy<Value = f32> {
    // Finite values keep `PartialEq` meaningful; NaN payloads are covered bitwise below.
    prop_oneof![
        -1.0e6f32..1.0e6f32,
        Just(0.0f32),
        Just(-0.0f32),
        Just(f32::MAX),
        Just(f32::MIN_POSITIVE)
    ]
}

fn any_msg() -> impl Strategy<Value = Msg> {
    prop_oneof![
        any::<u16>().prop_map(|version| Msg::Hello { version }),
        Just(Msg::Heartbeat),
        Just(Msg::Stop),
        (any_f32(), any_f32(), any_f32(), any::<u16>()).prop_map(|(vx, vy, wz, duration_ms)| {
            Msg::Twist(Twist {
                vx,
                vy,
                wz,
                duration_ms,
            })
        }),
        (any_f32(), any_f32()).prop_map(|(dx_m, dy_m)| Msg::Translate { dx_m, dy_m }),
        any_f32().prop_map(|yaw_deg| Msg::Rotate { yaw_deg }),
        any_f32().prop_map(|pitch_deg| Msg::CameraPitch { pitch_deg }),
        (any::<u16>(), any::<u16>()).prop_map(|(freq_hz, duration_ms)| Msg::Beep {
            freq_hz,
            duration_ms
        }),
        (any::<u16>(), any::<[u8; 3]>(), any::<u16>(), any::<u16>()).prop_map(
            |(version, firmware, watchdog_ms, max_frame)| Msg::HelloAck {
                version,
                firmware,
                watchdog_ms,
                max_frame
            }
        ),
        any::<u16>().prop_map(|seq| Msg::Ack { seq }),
        (
            any::<u16>(),
            prop_oneof![
                Just(NackReason::InvalidArgument),
                Just(NackReason::VersionMismatch),
                Just(NackReason::WrongDirection),
                Just(NackReason::Busy)
            ]
        )
            .prop_map(|(seq, reason)| Msg::Nack { seq, reason }),
        (
            any::<u32>(),
            [any_f32(), any_f32(), any_f32(), any_f32()],
            any_f32(),
            any_f32(),
            any_f32(),
            any_f32(),
            any::<[u16; 5]>()
        )
            .prop_map(
                |(time_ms, wheel_rad_s, x_m, y_m, yaw_rad, camera_pitch_deg, w)| Msg::Telemetry(
                    Telemetry {
                        time_ms,
                        wheel_rad_s,
                        x_m,
                        y_m,
                        yaw_rad,
                        camera_pitch_deg,
                        battery_mv: w[0],
                        faults: w[1],
                        active_move_seq: w[2],
                        last_done_move_seq: w[3],
                        rx_errors: w[4],
                    }
                )
            ),
        (
            any::<u16>(),
            prop_oneof![
                Just(MoveStatus::Completed),
                Just(MoveStatus::Preempted),
                Just(MoveStatus::Aborted)
            ]
        )
            .prop_map(|(seq, status)| Msg::MoveDone { seq, status }),
    ]
}

fn encode(seq: u16, msg: &Msg) -> Vec<u8> {
    let mut out = [0u8; MAX_ENCODED_LEN];
    let n = encode_frame(seq, msg, &mut out);
    out[..n].to_vec()
}

fn decode_all(bytes: &[u8]) -> (Vec<Frame>, usize) {
    let mut d = FrameDecoder::new();
    let mut frames = Vec::new();
    let mut errors = 0;
    d.feed(bytes, |r| match r {
        Ok(f) => frames.push(f),
        Err(_) => errors += 1,
    });
    (frames, errors)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn every_message_round_trips(seq in any::<u16>(), msg in any_msg()) {
        let bytes = encode(seq, &msg);
        prop_assert!(bytes.len() <= MAX_ENCODED_LEN);
        prop_assert_eq!(bytes.iter().filter(|&&b| b == 0).count(), 1, "only the delimiter is zero");
        prop_assert_eq!(*bytes.last().unwrap(), 0);
        let mut block = bytes[..bytes.len() - 1].to_vec();
        prop_assert_eq!(decode_frame(&mut block), Ok(Frame { seq, msg }));
    }

    #[test]
    fn stream_resyncs_after_garbage(
        msgs in prop::collection::vec((any::<u16>(), any_msg()), 1..8),
        garbage in prop::collection::vec(prop::collection::vec(any::<u8>(), 0..80), 8),
    ) {
        // garbage, frame, garbage, frame, ...: a delimiter after each garbage run isolates it.
        let mut stream = Vec::new();
        for (i, (seq, msg)) in msgs.iter().enumerate() {
            stream.extend_from_slice(&garbage[i]);
            stream.push(0);
            stream.extend(encode(*seq, msg));
        }
        let (frames, _) = decode_all(&stream);
        // Garbage may by chance form a valid frame only with probability ~2^-32 per block.
        let sent: Vec<Frame> = msgs.iter().map(|&(seq, msg)| Frame { seq, msg }).collect();
        prop_assert_eq!(frames, sent);
    }

    #[test]
    fn truncated_frame_costs_only_itself_and_the_next(
        a in any_msg(), b in any_msg(), c in any_msg(), cut in 1usize..60,
    ) {
        let fa = encode(1, &a);
        let cut = cut.min(fa.len() - 1);
        let mut stream = fa[..cut].to_vec(); // frame `a` loses its tail (and its delimiter)
        stream.extend(encode(2, &b));
        stream.extend(encode(3, &c));
        let (frames, errors) = decode_all(&stream);
        // `a`'s head merges with `b` into one block that fails; `c` always survives.
        prop_assert_eq!(errors, 1);
        prop_assert_eq!(frames, vec![Frame { seq: 3, msg: c }]);
    }

    #[test]
    fn corrupted_frames_are_rejected_never_altered(
        msg in any_msg(), seq in any::<u16>(), pos in any::<prop::sample::Index>(), flip in 1u8..=255,
    ) {
        let mut bytes = encode(seq, &msg);
        let i = pos.index(bytes.len() - 1); // any byte but the final delimiter
        bytes[i] ^= flip;
        let (frames, _) = decode_all(&bytes);
        for f in frames {
            // A flip may split the block at a new 0x00; whatever decodes must be the original.
            prop_assert_eq!(f, Frame { seq, msg });
        }
    }
}

#[test]
fn nan_payload_round_trips_bitwise() {
    let weird = f32::from_bits(0x7FC0_1234);
    let bytes = encode(5, &Msg::Rotate { yaw_deg: weird });
    let mut block = bytes[..bytes.len() - 1].to_vec();
    match decode_frame(&mut block).unwrap().msg {
        Msg::Rotate { yaw_deg } => assert_eq!(yaw_deg.to_bits(), 0x7FC0_1234),
        other => panic!("decoded {other:?}"),
    }
}

#[test]
fn overlong_block_is_dropped_and_the_next_frame_decodes() {
    let mut stream = vec![0x55u8; 3 * MAX_ENCODED_LEN];
    stream.push(0);
    stream.extend(encode(9, &Msg::Stop));
    let mut d = FrameDecoder::new();
    let mut results = Vec::new();
    d.feed(&stream, |r| results.push(r));
    assert_eq!(
        results,
        vec![
            Err(DecodeError::Overlong),
            Ok(Frame {
                seq: 9,
                msg: Msg::Stop
            })
        ]
    );
    assert_eq!(d.stats().rejected, 1);
    assert_eq!(d.stats().frames, 1);
}

#[test]
fn wrong_length_for_id_is_rejected_even_with_valid_crc() {
    // A Stop id with a 4-byte payload and a correct CRC: the fixed layout catches it.
    let mut raw = vec![car_protocol::msg::id::STOP, 1, 0, 9, 9, 9, 9];
    let crc = car_protocol::crc::crc32c(&raw);
    raw.extend(crc.to_le_bytes());
    let mut block = vec![0u8; car_protocol::cobs::max_encoded_len(raw.len())];
    let n = car_protocol::cobs::encode(&raw, &mut block).unwrap();
    let err = decode_frame(&mut block[..n]).unwrap_err();
    assert!(
        matches!(
            err,
            DecodeError::Payload(car_protocol::msg::PayloadError::Length {
                expected: 0,
                got: 4,
                ..
            })
        ),
        "{err:?}"
    );
}
