//! The real binaries as separate processes: killing the host mid-motion, Ctrl+C on the host,
//! and `mock-car` serving a PTY that a host opens by path.

use car_protocol::Msg;
use firmware_bridge::transport::serial::SerialTransport;
use firmware_bridge::{CarConfig, CarLink, MockCarServer};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn wait_for<T>(what: &str, timeout: Duration, mut f: impl FnMut() -> Option<T>) -> T {
    let start = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(start.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(1));
    }
}

fn spawn_host(tty: &str, args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_car"))
        .arg("--link")
        .arg(format!("serial:{tty}"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn car")
}

#[test]
fn killing_the_host_mid_motion_stops_the_wheels_within_timeout_plus_one_period() {
    let cfg = CarConfig::embedded_default();
    let bound_ms = cfg.safety.watchdog_timeout_ms + cfg.safety.control_period_ms;
    let server = MockCarServer::spawn_pty(cfg).unwrap();
    let mut host = spawn_host(
        server.tty_path().unwrap(),
        &["twist", "--vx", "0.3", "--duration-ms", "20000"],
    );
    // Moving, with the host's heartbeats keeping the watchdog fed for a while.
    wait_for("car moving", Duration::from_secs(5), || {
        (server.car().wheels().amax() > 5.0).then_some(())
    });
    std::thread::sleep(Duration::from_millis(350));
    assert!(
        server.car().events().watchdog_trips.is_empty(),
        "heartbeats keep the watchdog fed"
    );
    assert!(server.car().events().heartbeats >= 3);

    let killed_at = Instant::now();
    host.kill().expect("SIGKILL the host"); // no chance to send Stop
    host.wait().unwrap();

    let trip_wall = wait_for("watchdog trip", Duration::from_secs(2), || {
        server.watchdog_trip_instants().first().copied()
    });
    let car = server.car();
    let trip = car.events().watchdog_trips[0];
    let wall_ms = trip_wall.duration_since(killed_at).as_secs_f64() * 1e3;
    let car_ms = trip.trip_ms as f64 - server.car_ms(killed_at) as f64;
    eprintln!("kill -> wheels stopped: {wall_ms:.1} ms wall clock, {car_ms} ms car clock (bound {bound_ms} ms)");
    assert!(
        wall_ms <= bound_ms as f64,
        "wheels stopped {wall_ms:.1} ms after the kill (> {bound_ms} ms)"
    );
    assert!(trip.trip_ms - trip.last_feed_ms <= bound_ms, "{trip:?}");
    assert_eq!(
        car.wheels_zero_since_ms(),
        Some(trip.trip_ms),
        "braked at the tripping tick"
    );
    assert_eq!(car.wheels().amax(), 0.0);
    assert!(
        !car.executed().iter().any(|e| e.msg == Msg::Stop),
        "the host never got to send Stop"
    );
}

#[test]
fn ctrl_c_on_the_host_sends_stop_before_the_watchdog_would() {
    let server = MockCarServer::spawn_pty(CarConfig::embedded_default()).unwrap();
    let mut host = spawn_host(
        server.tty_path().unwrap(),
        &["twist", "--vx", "0.3", "--duration-ms", "20000"],
    );
    wait_for("car moving", Duration::from_secs(5), || {
        (server.car().wheels().amax() > 5.0).then_some(())
    });
    let status = Command::new("kill")
        .args(["-INT", &host.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let exit = wait_for("host exit", Duration::from_secs(5), || {
        host.try_wait().unwrap()
    });
    assert!(!exit.success(), "interrupted run exits non-zero");
    let car = server.car();
    assert_eq!(
        car.executed().last().map(|e| e.msg),
        Some(Msg::Stop),
        "Stop sent on Ctrl+C"
    );
    assert!(
        car.events().watchdog_trips.is_empty(),
        "stopped by the host, not by the watchdog"
    );
    assert_eq!(car.wheels().amax(), 0.0);
}

#[test]
fn mock_car_binary_serves_a_tty_that_a_host_opens_by_path() {
    let mut mock = Command::new(env!("CARGO_BIN_EXE_mock-car"))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(mock.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let path = line.trim();
    assert!(path.starts_with("/dev/pts/"), "mock-car printed {line:?}");
    let link = CarLink::connect(
        Box::new(SerialTransport::open(path, 115_200).unwrap()),
        CarConfig::embedded_default(),
    )
    .expect("handshake with the mock-car process");
    link.translate(0.05, 0.0).unwrap();
    let t = link.wait_telemetry(Duration::from_secs(1)).unwrap();
    assert!((t.x_m - 0.05).abs() < 0.005, "{t:?}");
    link.shutdown().unwrap();
    mock.kill().unwrap();
    mock.wait().unwrap();
}

#[test]
fn bad_cli_input_gets_a_clear_error() {
    // (binary, arguments, what the error must say), each exiting non-zero without a panic.
    let cases: &[(&str, &[&str], &[&str])] = &[
        (
            env!("CARGO_BIN_EXE_car"),
            &["--link", "tcp:1.2.3.4", "info"],
            &["expected serial:PATH"],
        ),
        (
            env!("CARGO_BIN_EXE_car"),
            &["--config", "/nonexistent/car.toml", "info"],
            &["/nonexistent/car.toml"],
        ),
        (
            env!("CARGO_BIN_EXE_car"),
            &["--link", "serial:/dev/does-not-exist", "info"],
            &["/dev/does-not-exist"],
        ),
        (
            env!("CARGO_BIN_EXE_mock-car"),
            &["--link", "tcp:x"],
            &["--link", "expected pty or can:"],
        ),
        (
            env!("CARGO_BIN_EXE_mock-car"),
            &["--config", "/nonexistent/mock.toml"],
            &["/nonexistent/mock.toml"],
        ),
        (
            env!("CARGO_BIN_EXE_mock-car"),
            &["--report-s", "-1"],
            &["--report-s", "≥ 0"],
        ),
        (
            env!("CARGO_BIN_EXE_mock-car"),
            &["--report-s", "NaN"],
            &["--report-s", "finite"],
        ),
    ];
    for (bin, args, needles) in cases {
        let out = Command::new(bin).args(*args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{bin} {args:?} succeeded");
        assert!(!err.contains("panicked"), "{bin} {args:?}: {err}");
        for n in *needles {
            assert!(err.contains(n), "{bin} {args:?}: {err}");
        }
        // A cause is printed once (an io error's text is not repeated by its wrapper).
        if let Some(i) = err.find("(os error") {
            assert!(!err[i + 1..].contains("(os error"), "{bin} {args:?}: {err}");
        }
    }
}
