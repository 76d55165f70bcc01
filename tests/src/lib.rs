//! Shared helpers for the cross-crate, mock-hardware integration tests.

use firmware_bridge::mock_car::MockCar;
use std::time::{Duration, Instant};

/// Poll `f` until it returns `Some`, or panic after `timeout` naming `what`.
pub fn wait_for<T>(what: &str, timeout: Duration, mut f: impl FnMut() -> Option<T>) -> T {
    let start = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(
            start.elapsed() < timeout,
            "timed out after {timeout:?} waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Pose error against a target (x, y in m; yaw in degrees), as (position error m, yaw error deg).
pub fn pose_error(car: &MockCar, x: f64, y: f64, yaw_deg: f64) -> (f64, f64) {
    let p = car.pose();
    let dyaw = firmware_bridge::kinematics::wrap_angle(p.yaw - yaw_deg.to_radians()).to_degrees();
    ((p.x - x).hypot(p.y - y), dyaw.abs())
}
