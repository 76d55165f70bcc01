//! The whole edge tick allocates nothing once warm: capture (the mock camera in the
//! simulator's room), preprocess, vision, step, decode, map, and the bridge send to the
//! in-memory mock car, with and without classifier-free guidance. A counting global allocator
//! counts what the ticking thread allocates over 100 ticks. The mock car's own threads are not
//! counted: on a robot they are the firmware.

use firmware_bridge::Endpoint;
use runtime::clock::MockClock;
use runtime::edge::{EdgeOptions, EdgeRun, Interaction};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

mod common;
use common::alloc::{allocations_in, Counting};
use common::{exported_small_model, write_inputs};

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Small moves so 100 ticks of real mock-car motion stay short; every mapping kind is kept.
fn quick_action_map(dir: &std::path::Path) -> std::path::PathBuf {
    let toml = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../configs/action_maps/robot_car.toml"),
    )
    .unwrap()
    .replace("distance_m = 0.1", "distance_m = 0.002")
    .replace("duration_ms = 200", "duration_ms = 1")
    .replace(
        "yaw = { to = \"rotate\", scale = 1.0 }",
        "yaw = { to = \"rotate\", scale = 0.05 }",
    );
    let path = dir.join("quick.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

/// A nimble car: telemetry every control tick (a camera-pitch command sees its target soon),
/// high accelerations and a quick motor, so moves finish in a few control periods.
fn quick_car_config(dir: &std::path::Path) -> std::path::PathBuf {
    let toml = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/car/default.toml"),
    )
    .unwrap()
    .replace("telemetry_period_ms = 50", "telemetry_period_ms = 10")
    .replace(
        "max_wheel_accel_rad_s2 = 60.0",
        "max_wheel_accel_rad_s2 = 5000.0",
    )
    .replace(
        "camera_pitch_rate_deg_s = 90.0",
        "camera_pitch_rate_deg_s = 2000.0",
    )
    .replace("translate_accel_m_s2 = 0.6", "translate_accel_m_s2 = 20.0")
    .replace(
        "rotate_accel_deg_s2 = 240.0",
        "rotate_accel_deg_s2 = 20000.0",
    )
    .replace("time_constant_s = 0.04", "time_constant_s = 0.005");
    let path = dir.join("quick_car.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

fn ticks_allocate_nothing(cfg_scale: Option<f32>) {
    let tmp = exported_small_model();
    let dir = tmp.path();
    write_inputs(dir, 0);
    let opts = EdgeOptions {
        camera: "mock".into(),
        goal: dir.join("goal.png"),
        goal_mask: Some(dir.join("mask.png")),
        goal_box: None,
        interaction: Interaction::Approach,
        model: dir.join("model"),
        bridge: Endpoint::Mock,
        car_config: Some(quick_car_config(dir)),
        hz: 0.0,
        cfg_scale,
        max_steps: None,
        record: None,
        seed: None,
        temperature: 1.0,
        buttons_temperature: None,
        action_map: Some(quick_action_map(dir)),
        threads: 1,
        provider: Default::default(),
        max_frame_age: Duration::from_secs(1),
        argv: vec![],
        clock: Arc::new(MockClock::new()),
    };
    let mut run = EdgeRun::start(opts, Arc::new(AtomicBool::new(false))).unwrap();
    for _ in 0..5 {
        assert_eq!(run.tick().unwrap(), None);
    }
    // The counter works: one deliberate allocation is seen.
    assert_eq!(
        allocations_in(|| drop(std::hint::black_box(Vec::<u8>::with_capacity(8)))),
        1
    );
    let sent_before = run.link().stats().commands;
    let n = allocations_in(|| {
        for _ in 0..100 {
            assert_eq!(run.tick().unwrap(), None);
        }
    });
    let sent = run.link().stats().commands - sent_before;
    let summary = run.finish(runtime::edge::EndReason::MaxSteps).unwrap();
    assert_eq!(summary.steps, 105);
    eprintln!("cfg {cfg_scale:?}: {sent} car commands in 100 ticks, {n} allocations");
    assert!(
        sent >= 50,
        "the bridge path ran: {sent} car commands in 100 ticks"
    );
    assert_eq!(
        n, 0,
        "{n} heap allocations in 100 warm ticks ({sent} car commands sent)"
    );
}

#[test]
fn a_warm_tick_allocates_nothing() {
    ticks_allocate_nothing(None);
}

#[test]
fn a_warm_tick_with_guidance_allocates_nothing() {
    ticks_allocate_nothing(Some(1.0));
}
