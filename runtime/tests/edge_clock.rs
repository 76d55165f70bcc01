//! The edge loop's timing behaviours on a mock clock, exactly: they do not depend on how fast
//! this machine is. Every test runs the loop in process, with a `dir:` camera and the mock car on
//! a real PTY that outlives the run, so the final stop is seen too.
//!
//! * A tick whose stages take longer than the period drops its action and stops the car.
//! * A frame older than `max_frame_age` when the tick reads it is refused and the car stopped.
//! * A tick that finishes early waits out its period: after N ticks virtual time is N periods.
//! * A shutdown request ends the run as interrupted and stops the car.

use car_protocol::Msg;
use firmware_bridge::{CarConfig, Endpoint, MockCarServer};
use runtime::clock::MockClock;
use runtime::edge::{EdgeOptions, EdgeRun, EndReason, Interaction};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

mod common;
use common::{exported_small_model, write_inputs};

fn options(dir: &Path, clock: Arc<MockClock>, tty: &str) -> EdgeOptions {
    EdgeOptions {
        camera: format!("dir:{}", dir.join("frames").display()),
        goal: dir.join("goal.png"),
        goal_mask: Some(dir.join("mask.png")),
        goal_box: None,
        interaction: Interaction::Approach,
        model: dir.join("model"),
        bridge: Endpoint::Serial {
            path: tty.into(),
            baud: 115_200,
        },
        car_config: None,
        hz: 10.0,
        cfg_scale: None,
        max_steps: None,
        record: None,
        seed: None,
        temperature: 1.0,
        buttons_temperature: None,
        action_map: None,
        threads: 1,
        provider: Default::default(),
        max_frame_age: Duration::from_secs(1),
        argv: vec![],
        clock,
    }
}

struct Rig {
    _tmp: tempfile::TempDir,
    server: MockCarServer,
    tty: String,
}

impl Rig {
    fn new(frames: usize) -> Rig {
        let tmp = exported_small_model();
        write_inputs(tmp.path(), frames);
        let server = MockCarServer::spawn_pty(CarConfig::embedded_default()).unwrap();
        let tty = server.tty_path().unwrap().to_string();
        Rig {
            _tmp: tmp,
            server,
            tty,
        }
    }

    fn dir(&self) -> &Path {
        self._tmp.path()
    }

    fn executed(&self) -> Vec<Msg> {
        self.server.car().executed().iter().map(|e| e.msg).collect()
    }
}

#[test]
fn a_tick_slower_than_its_period_drops_the_action_and_stops_the_car() {
    let rig = Rig::new(4);
    // Every clock reading costs 30 ms: a tick reads it about ten times before the action would
    // go out, far past the 100 ms period at 10 Hz; a frame is 30 ms old when checked.
    let clock = Arc::new(MockClock::with_cost_per_reading(Duration::from_millis(30)));
    let mut opts = options(rig.dir(), clock.clone(), &rig.tty);
    opts.max_steps = Some(4);
    let summary = EdgeRun::start(opts, Arc::new(AtomicBool::new(false)))
        .unwrap()
        .run()
        .unwrap();
    assert_eq!(summary.end, EndReason::MaxSteps);
    assert_eq!(
        (summary.steps, summary.overruns, summary.stale_frames),
        (4, 4, 0)
    );
    let executed = rig.executed();
    assert!(
        executed.iter().all(|m| *m == Msg::Stop),
        "only stops reach the car: {executed:?}"
    );
    assert_eq!(
        executed.len(),
        5,
        "one stop per late tick and one at the end"
    );
    // A late tick does not sleep.
    assert_eq!(clock.sleeps(), 0);
}

#[test]
fn a_stale_frame_is_refused_and_the_car_stopped() {
    let rig = Rig::new(3);
    // 1.2 s pass between the camera stamping a frame and the tick checking it (1 s allowed).
    let clock = Arc::new(MockClock::with_cost_per_reading(Duration::from_millis(
        1200,
    )));
    let opts = options(rig.dir(), clock, &rig.tty);
    let summary = EdgeRun::start(opts, Arc::new(AtomicBool::new(false)))
        .unwrap()
        .run()
        .unwrap();
    assert_eq!(summary.end, EndReason::CameraEnded);
    assert_eq!((summary.steps, summary.stale_frames), (0, 3));
    assert!(summary.actions.is_empty(), "no action from a stale frame");
    let executed = rig.executed();
    assert_eq!(
        executed,
        vec![Msg::Stop; 4],
        "a stop per stale frame, one at the end"
    );
}

#[test]
fn a_fast_tick_waits_out_its_period() {
    let rig = Rig::new(3);
    // Stages take no virtual time: whatever the real speed, no tick overruns, and each tick
    // sleeps until its deadline, so virtual time advances by exactly one period a tick.
    let clock = Arc::new(MockClock::new());
    let mut opts = options(rig.dir(), clock.clone(), &rig.tty);
    opts.hz = 5.0;
    let summary = EdgeRun::start(opts, Arc::new(AtomicBool::new(false)))
        .unwrap()
        .run()
        .unwrap();
    assert_eq!(summary.end, EndReason::CameraEnded);
    assert_eq!(
        (summary.steps, summary.overruns, summary.stale_frames),
        (3, 0, 0)
    );
    assert_eq!(clock.sleeps(), 3);
    assert_eq!(clock.elapsed(), Duration::from_millis(600));
    assert_eq!(
        rig.executed().last(),
        Some(&Msg::Stop),
        "the run ends with a stop"
    );
}

#[test]
fn a_shutdown_request_ends_the_run_and_stops_the_car() {
    let rig = Rig::new(5);
    let clock = Arc::new(MockClock::new());
    let shutdown = Arc::new(AtomicBool::new(false));
    let mut run = EdgeRun::start(options(rig.dir(), clock, &rig.tty), shutdown.clone()).unwrap();
    assert_eq!(run.tick().unwrap(), None);
    assert_eq!(run.tick().unwrap(), None);
    shutdown.store(true, Ordering::Relaxed);
    let end = run.tick().unwrap();
    assert_eq!(end, Some(EndReason::Interrupted));
    let summary = run.finish(end.unwrap()).unwrap();
    assert_eq!((summary.steps, summary.end), (2, EndReason::Interrupted));
    assert_eq!(rig.executed().last(), Some(&Msg::Stop));
}
