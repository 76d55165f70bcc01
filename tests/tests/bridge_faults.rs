//! Through a transport that flips or drops 1 % of the bytes in both directions, no corrupted
//! command is ever executed, and the motion still completes through retries.

use car_protocol::Msg;
use firmware_bridge::transport::can::{CanTransport, MemCanBus, Role};
use firmware_bridge::transport::fault::FaultyTransport;
use firmware_bridge::transport::mem;
use firmware_bridge::transport::Transport;
use firmware_bridge::{CarConfig, CarLink, MockCarServer};
use integration_tests::{pose_error, wait_for};
use std::collections::HashMap;
use std::time::Duration;

fn bits(m: &Msg) -> Vec<u8> {
    // Bitwise identity of a message: its encoded frame with a fixed sequence number.
    let mut buf = [0u8; car_protocol::MAX_ENCODED_LEN];
    let n = car_protocol::encode_frame(0, m, &mut buf);
    buf[..n].to_vec()
}

fn drive_and_audit(host_end: Box<dyn Transport>, server: &MockCarServer) -> CarLink {
    let link = CarLink::connect(host_end, CarConfig::embedded_default())
        .expect("handshake through faults");
    link.record_sent();
    let trips = || server.car().events().watchdog_trips.clone();
    for _ in 0..10 {
        link.translate(0.1, 0.0)
            .unwrap_or_else(|e| panic!("translate step: {e}; watchdog trips {:?}", trips()));
    }
    link.rotate(90.0)
        .unwrap_or_else(|e| panic!("rotate: {e}; watchdog trips {:?}", trips()));
    link.camera_pitch(-10.0).unwrap();
    link.beep(440, Duration::from_millis(50)).unwrap();
    for i in 0..10 {
        link.twist(
            0.0,
            0.0,
            if i % 2 == 0 { 0.5 } else { -0.5 },
            Duration::from_millis(20),
        )
        .unwrap();
    }
    wait_for("wheels at rest", Duration::from_secs(3), || {
        server.car().wheels_zero_since_ms()
    });

    let sent: HashMap<u16, Vec<u8>> = link.sent_log().iter().map(|(s, m)| (*s, bits(m))).collect();
    let car = server.car();
    let executed = car.executed();
    let wrong: Vec<_> = executed
        .iter()
        .filter(|e| sent.get(&e.seq) != Some(&bits(&e.msg)))
        .collect();
    assert!(
        wrong.is_empty(),
        "executed but not what the host sent: {wrong:?}"
    );
    // Exactly once each: all 23 commands after the handshake, none twice.
    let mut seqs: Vec<u16> = executed.iter().map(|e| e.seq).collect();
    assert_eq!(seqs.len(), 23, "executed {seqs:?}");
    seqs.dedup();
    assert_eq!(seqs.len(), 23);
    let (dpos, dyaw) = pose_error(&car, 1.0, 0.0, 90.0);
    assert!(dpos <= 0.02 && dyaw <= 2.0, "pose {:?}", car.pose());
    drop(car);
    link
}

#[test]
fn one_percent_byte_errors_never_execute_a_corrupted_command() {
    let (host, car) = mem::pair();
    let server = MockCarServer::spawn(Box::new(car), CarConfig::embedded_default()).unwrap();
    let faulty = FaultyTransport::new(Box::new(host), 0.01, 0xC0FFEE);
    let faults = faulty.stats();
    let link = drive_and_audit(Box::new(faulty), &server);
    let rejected_by_car = server.car().events().frames_rejected;
    let stats = link.stats();
    assert!(
        faults.flipped() > 0 && faults.dropped() > 0,
        "the injector did inject"
    );
    assert!(rejected_by_car > 0, "the car rejected corrupted frames");
    assert!(
        stats.frames_rejected > 0,
        "the host rejected corrupted frames"
    );
    assert!(stats.retransmits > 0, "motion completed through retries");
    eprintln!(
        "bytes {} flipped {} dropped {}; car rejected {rejected_by_car}; host rejected {}, retransmits {}",
        faults.bytes(),
        faults.flipped(),
        faults.dropped(),
        stats.frames_rejected,
        stats.retransmits
    );
}

#[test]
fn same_audit_over_the_in_memory_can_bus_with_faults() {
    let bus = MemCanBus::new();
    let car_end = CanTransport::new(Box::new(bus.node()), 2, Role::Car);
    let host_end = CanTransport::new(Box::new(bus.node()), 2, Role::Host);
    let server = MockCarServer::spawn(Box::new(car_end), CarConfig::embedded_default()).unwrap();
    let faulty = FaultyTransport::new(Box::new(host_end), 0.01, 7);
    drive_and_audit(Box::new(faulty), &server);
    assert!(server.car().events().frames_rejected > 0);
    assert!(bus.frames_sent() > 100);
}
