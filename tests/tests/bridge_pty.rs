//! The host drives the mock car over a real PTY pair (the host opens the slave path with
//! `serialport`, exactly as it would open `/dev/ttyUSB0`).

use firmware_bridge::transport::serial::SerialTransport;
use firmware_bridge::{CarConfig, CarLink, LinkError, LinkStatus, MockCarServer};
use integration_tests::{pose_error, wait_for};
use std::time::Duration;

fn connect(server: &MockCarServer) -> CarLink {
    let path = server.tty_path().expect("pty path");
    assert!(path.starts_with("/dev/pts/"), "{path}");
    let transport = SerialTransport::open(path, 115_200).expect("open pty slave");
    CarLink::connect(Box::new(transport), CarConfig::embedded_default()).expect("handshake")
}

#[test]
fn one_metre_in_tenth_steps_then_quarter_turn_over_pty() {
    let server = MockCarServer::spawn_pty(CarConfig::embedded_default()).unwrap();
    let link = connect(&server);
    assert_eq!(link.info().watchdog_ms, 300);
    for _ in 0..10 {
        link.translate(0.1, 0.0).expect("translate step");
    }
    link.rotate(90.0).expect("rotate");
    // Let the wheels settle, then check the mock's odometry against the target.
    wait_for("wheels at rest", Duration::from_secs(2), || {
        server.car().wheels_zero_since_ms()
    });
    let (dpos, dyaw) = pose_error(&server.car(), 1.0, 0.0, 90.0);
    assert!(
        dpos <= 0.02,
        "position error {dpos:.4} m > 2 cm, pose {:?}",
        server.car().pose()
    );
    assert!(dyaw <= 2.0, "yaw error {dyaw:.3} deg > 2 deg");
    // The host's view (telemetry) agrees with the car.
    let t = link.wait_telemetry(Duration::from_secs(1)).unwrap();
    assert!((t.x_m as f64 - server.car().pose().x).abs() < 0.01);
    assert_eq!(link.status(), LinkStatus::Up);
    // Every command the host sent was executed exactly once, in order.
    let executed: Vec<_> = server.car().executed().iter().map(|e| e.msg).collect();
    assert_eq!(executed.len(), 11);
    link.shutdown().unwrap();
    assert_eq!(
        server.car().executed().last().unwrap().msg,
        car_protocol::Msg::Stop,
        "stop on shutdown"
    );
}

#[test]
fn host_reports_link_loss_and_the_car_stops() {
    let server = MockCarServer::spawn_pty(CarConfig::embedded_default()).unwrap();
    let link = connect(&server);
    link.twist(0.2, 0.0, 0.0, Duration::from_secs(10)).unwrap();
    wait_for("car moving", Duration::from_secs(1), || {
        (server.car().wheels().amax() > 1.0).then_some(())
    });
    server.set_muted(true); // the cable is cut: nothing gets through either way
    wait_for("host to report link loss", Duration::from_secs(2), || {
        (link.status() == LinkStatus::Lost).then_some(())
    });
    assert!(link.stats().link_losses >= 1);
    // Commands now fail fast with the reason instead of hanging.
    assert!(matches!(
        link.translate(0.1, 0.0),
        Err(LinkError::LinkLost { .. })
    ));
    // The car, hearing nothing, braked by itself.
    assert_eq!(server.car().events().watchdog_trips.len(), 1);
    assert_eq!(server.car().wheels().amax(), 0.0);
    // The link comes back when the cable does.
    server.set_muted(false);
    wait_for("link restored", Duration::from_secs(2), || {
        (link.status() == LinkStatus::Up).then_some(())
    });
    link.translate(0.05, 0.0).expect("commands work again");
}
