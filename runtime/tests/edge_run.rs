//! `edge-run` end to end, as a separate process: a `dir:` camera, the mock car on a real PTY,
//! a recording; the car receives exactly the mapped commands of the policy's actions, and the
//! recording replays (`--camera mcap:`) to the same actions.

use car_protocol::Msg;
use firmware_bridge::{CarConfig, MockCarServer};
use runtime::action_map::{ActionMap, CarCommand};
use runtime::record::read_recording;
use std::path::Path;
use std::process::Command;

mod common;
use common::{exported_small_model, write_inputs};

fn edge_run(
    dir: &Path,
    camera: &str,
    bridge: &str,
    record: &Path,
    extra: &[&str],
) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_edge-run"))
        .args(["--camera", camera, "--bridge", bridge, "--threads", "1"])
        // No deadline unless the test sets one.
        .args(if extra.contains(&"--hz") {
            &[][..]
        } else {
            &["--no-deadline"][..]
        })
        .arg("--goal")
        .arg(dir.join("goal.png"))
        .arg("--goal-mask")
        .arg(dir.join("mask.png"))
        .arg("--model")
        .arg(dir.join("model"))
        .arg("--record")
        .arg(record)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn edge_run_drives_the_mock_car_over_a_pty_with_exactly_the_mapped_commands_and_replays() {
    let tmp = exported_small_model();
    let dir = tmp.path();
    let n = 6;
    write_inputs(dir, n);
    let server = MockCarServer::spawn_pty(CarConfig::embedded_default()).unwrap();
    let tty = format!("serial:{}", server.tty_path().unwrap());
    let rec = dir.join("run.mcap");
    let camera = format!("dir:{}", dir.join("frames").display());
    let out = edge_run(dir, &camera, &tty, &rec, &["--max-steps", "6"]);
    assert!(
        out.status.success(),
        "edge-run failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );

    let recording = read_recording(&rec).unwrap();
    assert_eq!(recording.steps.len(), n, "one record per step");
    assert_eq!(recording.frames.len(), n, "every camera frame recorded");
    assert!(recording.goal_image.is_some() && recording.goal_mask.is_some());

    // What the action map makes of the recorded actions, in order.
    let map = ActionMap::robot_car_default();
    let mut expected = Vec::new();
    for s in &recording.steps {
        let env = s.env_action;
        assert_eq!(
            export::vpt::agent_to_env(&s.agent_action),
            env,
            "recorded env action = decoded agent action"
        );
        expected.extend(map.car_commands(&env, 0.0).iter().copied());
    }
    // What the car executed (the final Stop comes from shutdown).
    let car = server.car();
    let mut executed: Vec<Msg> = car.executed().iter().map(|e| e.msg).collect();
    assert_eq!(
        executed.pop(),
        Some(Msg::Stop),
        "stop at the end of the run"
    );
    assert!(
        !expected.is_empty(),
        "the policy did something the car can do"
    );
    assert_eq!(
        executed.len(),
        expected.len(),
        "executed {executed:?}\nexpected {expected:?}"
    );
    for (got, want) in executed.iter().zip(&expected) {
        match (got, want) {
            (Msg::Translate { dx_m, dy_m }, CarCommand::Translate { dx_m: x, dy_m: y }) => {
                assert_eq!((*dx_m, *dy_m), (*x as f32, *y as f32))
            }
            (Msg::Rotate { yaw_deg }, CarCommand::Rotate { deg }) => {
                assert_eq!(*yaw_deg, *deg as f32)
            }
            (
                Msg::Beep {
                    freq_hz,
                    duration_ms,
                },
                CarCommand::Beep {
                    freq_hz: f,
                    duration_ms: d,
                },
            ) => {
                assert_eq!((*freq_hz, *duration_ms), (*f, *d))
            }
            // The absolute pitch target depends on the pitch the car reported at that moment.
            (Msg::CameraPitch { .. }, CarCommand::CameraPitch { .. }) => {}
            (g, w) => panic!("car executed {g:?} where the map says {w:?}"),
        }
    }
    drop(car);

    // Replay: same model, same flags, frames from the recording → same actions.
    let rec2 = dir.join("replay.mcap");
    let out = edge_run(dir, &format!("mcap:{}", rec.display()), "mock", &rec2, &[]);
    assert!(
        out.status.success(),
        "replay failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let replay = read_recording(&rec2).unwrap();
    let a: Vec<_> = recording.steps.iter().map(|s| s.agent_action).collect();
    let b: Vec<_> = replay.steps.iter().map(|s| s.agent_action).collect();
    assert_eq!(a, b, "the replay reproduces the actions");
}

/// Run `edge-run` with the camera, goal and model of `dir` plus `args`; expect failure and
/// return stderr.
fn edge_run_fails(
    dir: &Path,
    goal_args: &[&std::ffi::OsStr],
    model: &str,
    args: &[&std::ffi::OsStr],
) -> String {
    let camera = format!("dir:{}", dir.join("frames").display());
    let out = Command::new(env!("CARGO_BIN_EXE_edge-run"))
        .args(["--camera", &camera, "--max-steps", "1"])
        .arg("--goal")
        .arg(dir.join("goal.png"))
        .args(goal_args)
        .arg("--model")
        .arg(dir.join(model))
        .args(args)
        .output()
        .unwrap();
    assert!(
        !out.status.success(),
        "edge-run succeeded with {goal_args:?} {args:?}"
    );
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    // Every cause is printed once (a wrapper does not repeat its source's text).
    if let Some(i) = err.find("(os error") {
        assert!(!err[i + 1..].contains("(os error"), "{args:?}: {err}");
    }
    err
}

#[test]
fn edge_run_bad_inputs_give_clear_errors() {
    let tmp = exported_small_model();
    let dir = tmp.path();
    write_inputs(dir, 2);
    let mask = dir.join("mask.png");
    let mask_args = [std::ffi::OsStr::new("--goal-mask"), mask.as_os_str()];
    // A mask whose size differs from the goal image.
    image::GrayImage::new(100, 100)
        .save(dir.join("small_mask.png"))
        .unwrap();
    let small = dir.join("small_mask.png");
    let err = edge_run_fails(
        dir,
        &[std::ffi::OsStr::new("--goal-mask"), small.as_os_str()],
        "model",
        &[],
    );
    assert!(
        err.contains("small_mask.png") && err.contains("100") && err.contains("320"),
        "{err}"
    );
    // An action map naming an unknown action.
    let bad_map = dir.join("bad_map.toml");
    std::fs::write(
        &bad_map,
        runtime::action_map::ROBOT_CAR_TOML
            .replace("[actions]", "[actions]\nfly = { to = \"masked\" }"),
    )
    .unwrap();
    let err = edge_run_fails(
        dir,
        &mask_args,
        "model",
        &[std::ffi::OsStr::new("--action-map"), bad_map.as_os_str()],
    );
    assert!(err.contains("fly") && err.contains("bad_map.toml"), "{err}");
    // An action map file that does not exist.
    let err = edge_run_fails(
        dir,
        &mask_args,
        "model",
        &[
            std::ffi::OsStr::new("--action-map"),
            std::ffi::OsStr::new("/nonexistent/map.toml"),
        ],
    );
    assert!(err.contains("/nonexistent/map.toml"), "{err}");
    // A model directory that does not exist.
    let err = edge_run_fails(dir, &mask_args, "nope", &[]);
    assert!(
        err.contains("nope") && err.contains("manifest.json"),
        "{err}"
    );
    // A goal box outside the goal image.
    let err = edge_run_fails(
        dir,
        &[
            std::ffi::OsStr::new("--goal-box"),
            std::ffi::OsStr::new("10,10,500,50"),
        ],
        "model",
        &[],
    );
    assert!(err.contains("goal box") && err.contains("500"), "{err}");
    // Rates that are not rates.
    for hz in ["0", "-2", "NaN", "inf", "fast"] {
        let err = edge_run_fails(
            dir,
            &mask_args,
            "model",
            &[std::ffi::OsStr::new("--hz"), std::ffi::OsStr::new(hz)],
        );
        assert!(err.contains("--hz") && err.contains(hz), "--hz {hz}: {err}");
    }
}

/// `--cfg-scale K`: with K = 0 the guided mix `(1+0)·cond − 0·uncond` is the conditioned
/// pass itself, so the actions equal an unguided run's; the recording notes the scale. A
/// scale that is not a number is refused before anything starts.
#[test]
fn cfg_scale_zero_equals_no_guidance_and_is_recorded() {
    let tmp = exported_small_model();
    let dir = tmp.path();
    write_inputs(dir, 3);
    let camera = format!("dir:{}", dir.join("frames").display());
    let actions = |rec: &Path, extra: &[&str]| {
        let out = edge_run(dir, &camera, "mock", rec, extra);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        read_recording(rec).unwrap()
    };
    let plain = actions(&dir.join("plain.mcap"), &[]);
    let zero = actions(&dir.join("zero.mcap"), &["--cfg-scale", "0"]);
    let strong = actions(&dir.join("strong.mcap"), &["--cfg-scale", "3"]);
    let acts = |r: &runtime::record::Recording| -> Vec<_> {
        r.steps.iter().map(|s| s.agent_action).collect()
    };
    assert_eq!(plain.steps.len(), 3);
    assert_eq!(acts(&plain), acts(&zero));
    assert_eq!(strong.steps.len(), 3);
    let scale =
        |r: &runtime::record::Recording| r.meta.as_ref().unwrap().flags.get("cfg_scale").cloned();
    assert_eq!(scale(&zero).as_deref(), Some("0"));
    assert_eq!(scale(&strong).as_deref(), Some("3"));
    assert_eq!(scale(&plain), None);

    let out = edge_run(
        dir,
        &camera,
        "mock",
        &dir.join("nan.mcap"),
        &["--cfg-scale", "NaN"],
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--cfg-scale") && err.contains("finite"),
        "{err}"
    );
}

/// `--temperature T` with `--seed`: T = 1 is plain sampling; as T → 0 the draw is the
/// greedy action; a temperature that is not a positive number is refused before anything
/// starts.
#[test]
fn sampling_temperature_runs_from_greedy_to_plain_sampling() {
    let tmp = exported_small_model();
    let dir = tmp.path();
    write_inputs(dir, 3);
    let camera = format!("dir:{}", dir.join("frames").display());
    let actions = |name: &str, extra: &[&str]| -> Vec<_> {
        let rec = dir.join(name);
        let out = edge_run(dir, &camera, "mock", &rec, extra);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        read_recording(&rec)
            .unwrap()
            .steps
            .iter()
            .map(|s| s.agent_action)
            .collect()
    };
    let greedy = actions("greedy.mcap", &[]);
    let sampled = actions("sampled.mcap", &["--seed", "5"]);
    let t1 = actions("t1.mcap", &["--seed", "5", "--temperature", "1"]);
    let cold = actions("cold.mcap", &["--seed", "5", "--temperature", "1e-6"]);
    assert_eq!(greedy.len(), 3);
    assert_eq!(sampled, t1, "temperature 1 is plain sampling");
    assert_eq!(cold, greedy, "a temperature near 0 decodes greedily");
    assert_ne!(
        sampled, greedy,
        "an untrained model's samples are not its argmax"
    );
    for bad in ["0", "-1", "NaN"] {
        let out = edge_run(
            dir,
            &camera,
            "mock",
            &dir.join("bad.mcap"),
            &["--seed", "5", "--temperature", bad],
        );
        assert!(!out.status.success(), "--temperature {bad} was accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("--temperature") && err.contains("above 0"),
            "{bad}: {err}"
        );
    }
    // Greedy buttons: the first step's buttons are the greedy run's (later steps see their
    // own previous action, whose camera was sampled, so they may part), and a near-zero
    // camera temperature makes every action greedy again.
    let bg = actions("bg.mcap", &["--seed", "5", "--buttons-temperature", "0"]);
    let bg_cold = actions(
        "bg-cold.mcap",
        &[
            "--seed",
            "5",
            "--buttons-temperature",
            "0",
            "--temperature",
            "1e-6",
        ],
    );
    assert_eq!(bg.len(), 3);
    assert_eq!(
        bg[0].buttons, greedy[0].buttons,
        "greedy buttons left the argmax"
    );
    assert_eq!(bg_cold, greedy);
    let out = edge_run(
        dir,
        &camera,
        "mock",
        &dir.join("bad.mcap"),
        &["--seed", "5", "--buttons-temperature", "-0.5"],
    );
    assert!(
        !out.status.success(),
        "--buttons-temperature -0.5 was accepted"
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--buttons-temperature") && err.contains("at least 0"),
        "{err}"
    );
}

#[test]
fn ctrl_c_stops_the_car_and_closes_the_recording() {
    let tmp = exported_small_model();
    let dir = tmp.path();
    write_inputs(dir, 1);
    let server = MockCarServer::spawn_pty(CarConfig::embedded_default()).unwrap();
    let rec = dir.join("int.mcap");
    let mut child = Command::new(env!("CARGO_BIN_EXE_edge-run"))
        .args(["--camera", "mock", "--hz", "5", "--threads", "1"])
        .arg("--bridge")
        .arg(format!("serial:{}", server.tty_path().unwrap()))
        .arg("--goal")
        .arg(dir.join("goal.png"))
        .arg("--goal-mask")
        .arg(dir.join("mask.png"))
        .arg("--model")
        .arg(dir.join("model"))
        .arg("--record")
        .arg(&rec)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Let it run a few ticks (the mock camera never ends).
    let start = std::time::Instant::now();
    while server.car().executed().len() < 2 && start.elapsed() < std::time::Duration::from_secs(30)
    {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert!(Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    let t = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            t.elapsed() < std::time::Duration::from_secs(20),
            "edge-run did not exit after Ctrl+C"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let mut out = String::new();
    std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut out).unwrap();
    assert!(status.success(), "Ctrl+C is a clean end: {out}");
    assert!(out.contains("Interrupted"), "{out}");
    assert_eq!(
        server.car().executed().last().map(|e| e.msg),
        Some(Msg::Stop),
        "Stop sent on Ctrl+C"
    );
    let recording = read_recording(&rec).expect("the recording was finished, not left as .tmp");
    assert!(!recording.steps.is_empty());
}

/// `--camera mock --bridge mock`: the simulator's room seen from the mock car. The first
/// frame is the room from the start pose at the car config's camera height; whenever the car
/// moved between two ticks the view changed; the run reports the room's success rule.
#[test]
fn edge_run_closes_the_loop_with_the_mock_room_and_the_mock_car() {
    let tmp = exported_small_model();
    let dir = tmp.path();
    write_inputs(dir, 0);
    let rec = dir.join("loop.mcap");
    let out = edge_run(dir, "mock:open", "mock", &rec, &["--max-steps", "5"]);
    assert!(
        out.status.success(),
        "edge-run failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("room: not at the ball"), "{stdout}");

    let recording = read_recording(&rec).unwrap();
    assert_eq!(recording.frames.len(), 5);
    let mut cam = runtime::camera::MockCamera::with_layout(640, 360, voxel_sim::room::Layout::Open);
    cam.room_mut().camera_height = CarConfig::embedded_default().geometry.camera_height_m;
    let mut first = Vec::new();
    cam.render_into(&mut first);
    assert_eq!(
        recording.frames[0].rgb, first,
        "frame 0: the room from the start pose"
    );
    let moved = |s: &runtime::record::PolicyStep| {
        s.car_plan
            .iter()
            .any(|c| c.starts_with("Translate") || c.starts_with("Rotate"))
    };
    assert!(
        recording.steps.iter().take(4).any(moved),
        "the policy moved the car at least once: {:?}",
        recording
            .steps
            .iter()
            .map(|s| &s.car_plan)
            .collect::<Vec<_>>()
    );
    for (k, s) in recording.steps.iter().enumerate().take(4) {
        let changed = recording.frames[k].rgb != recording.frames[k + 1].rgb;
        // A pitch command may leave the view as it was (already at the target, or clamped).
        let pitched = s.car_plan.iter().any(|c| c.starts_with("CameraPitch"));
        assert!(
            !moved(s) || changed,
            "step {k} plan {:?}: the car moved, so the view must change",
            s.car_plan
        );
        assert!(
            !changed || moved(s) || pitched,
            "step {k} plan {:?}: the view changed without a command",
            s.car_plan
        );
    }
}

/// `mock:LAYOUT:start=…`: the car starts where the spec says (frame 0 is the room from that
/// pose), and the run ends at the first step after which the room's success rule holds. Here
/// the car starts 0.3 m before the ball facing it, pitch masked, so any one step of the
/// (untrained) policy leaves it within 0.5 m with the ball in view.
#[test]
fn edge_run_starts_where_the_spec_says_and_ends_at_the_ball() {
    let tmp = exported_small_model();
    let dir = tmp.path();
    write_inputs(dir, 0);
    let no_pitch = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../configs/action_maps/robot_car_no_pitch.toml"
    );
    let rec = dir.join("start.mcap");
    let extra = ["--max-steps", "20", "--action-map", no_pitch];
    let out = edge_run(dir, "mock:open:start=1.7,0,0", "mock", &rec, &extra);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("room: success after 1 step "), "{stdout}");
    assert!(
        stdout.contains("steps 1 "),
        "ended after one step of 20: {stdout}"
    );
    let recording = read_recording(&rec).unwrap();
    let height = CarConfig::embedded_default().geometry.camera_height_m;
    let first = |start: voxel_sim::room::CarPose| {
        let mut cam =
            runtime::camera::MockCamera::with_layout(640, 360, voxel_sim::room::Layout::Open);
        cam.room_mut().camera_height = height;
        cam.set_pose(start.x as f32, start.y as f32, start.yaw as f32, 0.0);
        let mut rgb = Vec::new();
        cam.render_into(&mut rgb);
        rgb
    };
    let near = voxel_sim::room::CarPose {
        x: 1.7,
        ..Default::default()
    };
    assert_eq!(
        recording.frames[0].rgb,
        first(near),
        "frame 0 from the given pose"
    );

    // Starting inside the cardboard box (open layout: x 2.8–3.2, y 0.6–1.2): after one step
    // (at most ~0.14 m of moves) the car still touches it, and the run ends as a collision.
    let rec = dir.join("box.mcap");
    let out = edge_run(dir, "mock:open:start=3,0.9,0", "mock", &rec, &extra);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("room: hit the cardboard box after 1 step "),
        "{stdout}"
    );
    assert!(!stdout.contains("not at the ball"), "{stdout}");

    // A trial seed: frame 0 is the room from `trial_start(seed)`, not from the origin.
    let rec = dir.join("seed.mcap");
    let extra = ["--max-steps", "1"];
    let out = edge_run(dir, "mock:open:start=4", "mock", &rec, &extra);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let recording = read_recording(&rec).unwrap();
    let pose = voxel_sim::room::trial_start(4);
    assert_ne!(pose, voxel_sim::room::CarPose::default());
    assert_eq!(
        recording.frames[0].rgb,
        first(pose),
        "frame 0 from trial pose 4"
    );
    assert_ne!(recording.frames[0].rgb, first(Default::default()));
}

#[test]
fn the_run_summary_keeps_only_the_last_actions() {
    // 20 steps on the mock camera and the in-process mock car: the summary holds the last 16
    // actions (numbered 4..=19), the recording all 20.
    let tmp = exported_small_model();
    let dir = tmp.path();
    write_inputs(dir, 0);
    let rec = dir.join("long.mcap");
    let out = edge_run(dir, "mock:open", "mock", &rec, &["--max-steps", "20"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let numbers: Vec<u64> = stdout
        .lines()
        .filter_map(|l| l.strip_prefix("action "))
        .map(|l| l.split(':').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(numbers.len(), runtime::edge::RECENT_ACTIONS, "{stdout}");
    assert_eq!(numbers, (4..20).collect::<Vec<_>>());
    assert_eq!(read_recording(&rec).unwrap().steps.len(), 20);
}
