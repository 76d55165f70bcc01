//! Camera sources, preprocessing of goal inputs, and the MCAP record → replay round trip.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

use image::{Rgb, RgbImage};
use runtime::camera::{
    open_source, CameraError, DirSource, Frame, FrameSource, MockCamera, SourceOptions,
};
use runtime::preprocess::{
    load_goal_image, load_goal_mask, mask_from_box, parse_goal_box, GoalError, Preprocessor,
};
use runtime::record::{
    read_recording, tmp_path_for, ActionSelection, AgentAction, CameraEncoding, PolicyStep,
    RecordError, Recorder, RecorderOptions, Replay, ReplayEvent, RunMeta, StageTimings, Telemetry,
    Visibility,
};
use voxel_sim::room::Layout as RoomLayout;

// ---------------------------------------------------------------------------------------------
// Allocation counting, per thread, so parallel tests do not disturb each other.

struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocs() -> usize {
    ALLOCS.with(|c| c.get())
}

// ---------------------------------------------------------------------------------------------
// dir:PATH

fn solid(path: &Path, w: u32, h: u32, c: [u8; 3]) {
    RgbImage::from_pixel(w, h, Rgb(c)).save(path).unwrap();
}

#[test]
fn dir_source_delivers_images_sorted_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Byte order of names: "10.png" < "2.png" < "a.jpg" < "b.png" < "c.JPEG".
    solid(&d.join("b.png"), 4, 3, [40, 0, 0]);
    solid(&d.join("2.png"), 5, 2, [20, 0, 0]);
    solid(&d.join("10.png"), 3, 3, [10, 0, 0]);
    solid(&d.join("a.jpg"), 8, 8, [200, 200, 200]);
    RgbImage::from_pixel(8, 8, Rgb([100, 100, 100]))
        .save_with_format(d.join("c.JPEG"), image::ImageFormat::Jpeg)
        .unwrap();
    std::fs::write(d.join("notes.txt"), "not an image").unwrap();
    std::fs::create_dir(d.join("z.png")).unwrap(); // a directory, not a file

    let mut src = open_source(&format!("dir:{}", d.display()), &SourceOptions::default()).unwrap();
    let mut frame = Frame::new();
    let mut seen = Vec::new();
    while src.next_frame_into(&mut frame).unwrap() {
        assert_eq!(frame.rgb.len(), (frame.width * frame.height * 3) as usize);
        seen.push((frame.seq, frame.width, frame.height, frame.rgb[0]));
    }
    let sizes: Vec<_> = seen.iter().map(|&(s, w, h, _)| (s, w, h)).collect();
    assert_eq!(
        sizes,
        [(0, 3, 3), (1, 5, 2), (2, 8, 8), (3, 4, 3), (4, 8, 8)]
    );
    // PNGs are exact; JPEGs of a flat colour are within a step or two.
    assert_eq!(seen[0].3, 10);
    assert_eq!(seen[1].3, 20);
    assert_eq!(seen[3].3, 40);
    assert!(seen[2].3.abs_diff(200) <= 2 && seen[4].3.abs_diff(100) <= 2);
    assert!(
        !src.next_frame_into(&mut frame).unwrap(),
        "the stream stays ended"
    );
}

#[test]
fn dir_source_errors_name_the_directory_or_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("readme.txt"), "x").unwrap();
    let err = DirSource::open(dir.path()).unwrap_err();
    assert!(matches!(err, CameraError::EmptyDir { .. }), "{err:?}");
    assert!(err.to_string().contains(&dir.path().display().to_string()));

    let missing = dir.path().join("nope");
    let err = DirSource::open(&missing).unwrap_err();
    assert!(matches!(err, CameraError::ReadDir { .. }), "{err:?}");
    assert!(err.to_string().contains("nope"));

    solid(&dir.path().join("a.png"), 2, 2, [1, 2, 3]);
    std::fs::write(dir.path().join("b.png"), b"\x89PNG but not really").unwrap();
    let mut src = DirSource::open(dir.path()).unwrap();
    let mut frame = Frame::new();
    assert!(src.next_frame_into(&mut frame).unwrap());
    let err = src.next_frame_into(&mut frame).unwrap_err();
    assert!(matches!(err, CameraError::Image { .. }), "{err:?}");
    assert!(err.to_string().contains("b.png"), "{err}");
}

// ---------------------------------------------------------------------------------------------
// mock

/// Centroid `(column, row)` of the ball's pixels in the last frame (from the exact id
/// buffer), and how many there are.
fn ball_centroid(cam: &MockCamera) -> Option<(f32, f32, usize)> {
    let w = cam.size().0 as usize;
    let (x, y, n) = cam.room().ball_centroid(cam.ids(), w)?;
    Some((x as f32, y as f32, n))
}

fn mock_frame(cam: &mut MockCamera) -> Frame {
    cam.next_frame().unwrap().unwrap()
}

fn open_room(w: u32, h: u32) -> MockCamera {
    MockCamera::with_layout(w, h, RoomLayout::Open)
}

#[test]
fn mock_camera_is_deterministic_and_has_structure() {
    let mut a = open_room(160, 90);
    let mut b = open_room(160, 90);
    a.set_pose(0.3, -0.2, 0.1, 0.05);
    b.set_pose(0.3, -0.2, 0.1, 0.05);
    let (fa, fb) = (mock_frame(&mut a), mock_frame(&mut b));
    assert_eq!(fa.rgb, fb.rgb);
    assert_eq!(mock_frame(&mut a).rgb, fa.rgb, "same pose, same image");
    assert_eq!((fa.width, fa.height, fa.seq), (160, 90, 0));

    // Floor planks, walls, furniture and the ball, textured: many distinct colours.
    let mut colours: Vec<[u8; 3]> = fa.rgb.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
    colours.sort();
    colours.dedup();
    assert!(colours.len() > 100, "{} colours", colours.len());
    let (cx, cy, n) = ball_centroid(&a).expect("the ball is in view");
    assert!(n > 5, "{n} ball pixels");
    let (px, py) = a.ball_pixel().unwrap();
    assert!(
        (cx - px).abs() < 1.0 && (cy - py).abs() < 1.0,
        "{cx},{cy} vs {px},{py}"
    );
    // The ball's pixels are yellow.
    let k = 3 * (py as usize * 160 + px as usize);
    let p = &fa.rgb[k..k + 3];
    assert!(p[0] > 150 && p[1] > 120 && p[2] < 60, "{p:?}");
}

/// Turning the camera left (counter-clockwise, +yaw) swings the world, and the ball, to the
/// right of the image; turning right swings it left. Pitching up moves it down.
#[test]
fn mock_ball_moves_opposite_to_the_camera_turn() {
    let mut cam = open_room(160, 90);
    let centre = |cam: &mut MockCamera| {
        mock_frame(cam);
        ball_centroid(cam).unwrap()
    };
    cam.set_pose(0.0, 0.0, 0.0, 0.0);
    let (x0, y0, _) = centre(&mut cam);
    assert!(
        (x0 - 80.0).abs() < 1.0,
        "ahead of the camera, the ball is centred: {x0}"
    );
    cam.set_pose(0.0, 0.0, 0.3, 0.0);
    let (x_left, _, _) = centre(&mut cam);
    cam.set_pose(0.0, 0.0, -0.3, 0.0);
    let (x_right, _, _) = centre(&mut cam);
    assert!(x_left > x0 + 10.0, "yaw left: ball at {x_left}, was {x0}");
    assert!(
        x_right < x0 - 10.0,
        "yaw right: ball at {x_right}, was {x0}"
    );
    cam.set_pose(0.0, 0.0, 0.0, 0.2);
    let (_, y_up, _) = centre(&mut cam);
    assert!(y_up > y0 + 5.0, "pitch up: ball at row {y_up}, was {y0}");
    // Moving the ball to the car's left puts it left in the image.
    cam.set_pose(0.0, 0.0, 0.0, 0.0);
    cam.set_ball(2.0, 0.8);
    let (x_ball_left, _, _) = centre(&mut cam);
    assert!(x_ball_left < x0 - 10.0);
}

/// The default `mock` room is the paper's easy layout: the ball starts out of view.
#[test]
fn default_mock_is_the_easy_room_with_the_ball_out_of_view() {
    let mut src = open_source("mock", &SourceOptions::default()).unwrap();
    let cam = src.as_mock_mut().unwrap();
    assert_eq!(cam.room().layout, RoomLayout::Easy);
    mock_frame(cam);
    assert_eq!(cam.ball_pixels(), 0);
    assert!(!cam.success());
    cam.set_pose(0.0, 0.0, (-40f32).to_radians(), 0.0);
    mock_frame(cam);
    assert!(cam.ball_pixels() > 20, "{}", cam.ball_pixels());
    let mut hard = open_source("mock:hard", &SourceOptions::default()).unwrap();
    assert_eq!(hard.as_mock_mut().unwrap().room().layout, RoomLayout::Hard);
}

#[test]
fn mock_spec_with_a_count_ends() {
    let opts = SourceOptions {
        width: 32,
        height: 18,
        ..SourceOptions::default()
    };
    let mut src = open_source("mock:3", &opts).unwrap();
    assert!(src.as_mock_mut().is_some());
    let mut f = Frame::new();
    let mut n = 0;
    while src.next_frame_into(&mut f).unwrap() {
        assert_eq!((f.width, f.height, f.seq), (32, 18, n));
        n += 1;
    }
    assert_eq!(n, 3);
}

/// After the first frame, capture (mock) and preprocessing to 224×224 allocate nothing.
#[test]
fn mock_capture_and_preprocess_do_not_allocate_after_warm_up() {
    let mut cam = MockCamera::new(640, 360);
    let mut pre = Preprocessor::new(224);
    let mut frame = Frame::new();
    let mut input = vec![0u8; pre.output_len()];
    cam.next_frame_into(&mut frame).unwrap();
    pre.run(&frame.rgb, frame.width, frame.height, &mut input)
        .unwrap();
    let before = allocs();
    for i in 0..3 {
        cam.set_pose(0.0, 0.0, 0.05 * i as f32, 0.0);
        cam.next_frame_into(&mut frame).unwrap();
        pre.run(&frame.rgb, frame.width, frame.height, &mut input)
            .unwrap();
    }
    assert_eq!(allocs() - before, 0);
}

// ---------------------------------------------------------------------------------------------
// v4l2

#[test]
fn v4l2_errors_name_the_device() {
    let opts = SourceOptions::default();
    let Err(err) = open_source("v4l2:/dev/no-such-video-device", &opts) else {
        panic!("a missing device opened");
    };
    assert!(
        err.to_string().contains("/dev/no-such-video-device"),
        "{err}"
    );
    if cfg!(target_os = "linux") && Path::new("/dev/null").exists() {
        let Err(err) = open_source("v4l2:/dev/null", &opts) else {
            panic!("/dev/null opened as a camera");
        };
        assert!(matches!(err, CameraError::Unsupported { .. }), "{err:?}");
        assert!(err.to_string().contains("/dev/null"), "{err}");
    }
}

// ---------------------------------------------------------------------------------------------
// Goal inputs

#[test]
fn goal_mask_of_another_size_is_refused_naming_both_sizes() {
    let dir = tempfile::tempdir().unwrap();
    let goal = dir.path().join("goal.png");
    let mask = dir.path().join("mask.png");
    solid(&goal, 8, 6, [50, 60, 70]);
    image::GrayImage::from_pixel(8, 5, image::Luma([255]))
        .save(&mask)
        .unwrap();
    let g = load_goal_image(&goal, 4).unwrap();
    assert_eq!(g.source_size, (8, 6));
    assert_eq!(g.rgb.len(), 4 * 4 * 3);
    assert!(g.rgb.chunks_exact(3).all(|p| p == [50, 60, 70]));

    let err = load_goal_mask(&mask, g.source_size, 4).unwrap_err();
    assert!(matches!(err, GoalError::MaskSizeMismatch { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(
        msg.contains("mask.png") && msg.contains("8x5") && msg.contains("8x6"),
        "{msg}"
    );
}

#[test]
fn goal_mask_nonzero_is_one() {
    let dir = tempfile::tempdir().unwrap();
    let mask = dir.path().join("mask.png");
    // Left half 0, right half any nonzero value (here 7, dark but set).
    let img = image::GrayImage::from_fn(8, 4, |x, _| image::Luma([if x >= 4 { 7 } else { 0 }]));
    img.save(&mask).unwrap();
    let m = load_goal_mask(&mask, (8, 4), 4).unwrap();
    #[rustfmt::skip]
    assert_eq!(m, [
        0, 0, 1, 1,
        0, 0, 1, 1,
        0, 0, 1, 1,
        0, 0, 1, 1,
    ]);
    let err = load_goal_mask(&dir.path().join("none.png"), (8, 4), 4).unwrap_err();
    assert!(err.to_string().contains("none.png"), "{err}");
}

#[test]
fn goal_box_from_the_command_line() {
    let [x0, y0, x1, y1] = parse_goal_box("2,0,6,4").unwrap();
    let m = mask_from_box(x0, y0, x1, y1, 8, 4, 4).unwrap();
    assert_eq!(&m[..4], &[0, 1, 1, 0]);
    let err = mask_from_box(6, 0, 2, 4, 8, 4, 4).unwrap_err();
    assert!(err.to_string().contains("x1"), "{err}");
}

// ---------------------------------------------------------------------------------------------
// Recording and replay

fn png_options() -> RecorderOptions {
    RecorderOptions {
        camera: CameraEncoding::Png,
        ..RecorderOptions::default()
    }
}

/// A stand-in policy: deterministic in the 224×224 input. It "turns" toward the yellow side.
fn toy_policy(input: &[u8], step: u64, frame: &Frame) -> PolicyStep {
    let (mut left, mut right) = (0u32, 0u32);
    for (i, p) in input.chunks_exact(3).enumerate() {
        if p[0] > 100 && p[1] > 80 && p[2] < 70 {
            if i % 224 < 112 {
                left += 1;
            } else {
                right += 1;
            }
        }
    }
    let camera = match left.cmp(&right) {
        std::cmp::Ordering::Greater => 59,
        std::cmp::Ordering::Less => 61,
        std::cmp::Ordering::Equal => 60,
    };
    let mut env = export::vpt::EnvAction::noop();
    env.forward = left + right > 0;
    env.camera = [0.0, (camera as f32 - 60.0) * 10.0];
    PolicyStep {
        step,
        frame_seq: frame.seq,
        frame_stamp_ns: frame.stamp_ns,
        agent_action: AgentAction {
            buttons: u16::from(env.forward),
            camera,
        },
        env_action: env,
        selection: ActionSelection::Greedy,
        visibility: Visibility {
            exist_prob: (left + right) as f32 / (224.0 * 224.0),
            point_yx: [0.5, left as f32 / (left + right).max(1) as f32],
            bbox: [0.1, 0.2, 0.3, 0.4],
        },
        timings_ms: StageTimings {
            capture: 1.0,
            tick: 20.0,
            ..StageTimings::default()
        },
        car_plan: vec![format!("yaw {camera}")],
    }
}

fn telemetry(i: u32) -> Telemetry {
    Telemetry {
        time_ms: 1000 + i * 50,
        wheel_rad_s: [0.1, 0.2, 0.3, 0.4],
        x_m: 0.01 * i as f32,
        y_m: 0.0,
        yaw_rad: 0.1 * i as f32,
        camera_pitch_deg: -5.0,
        battery_mv: 7400,
        faults: 0,
        active_move_seq: i as u16,
        last_done_move_seq: 0,
        rx_errors: 0,
    }
}

/// Records a short mock run and returns the frames, the steps and the path.
fn record_run(path: &Path, opts: RecorderOptions) -> (Vec<Frame>, Vec<PolicyStep>) {
    let mut rec = Recorder::create(path, opts).unwrap();
    let meta = RunMeta {
        model_dir: "models/rocket2-1x".into(),
        seed: 42,
        camera: "mock".into(),
        flags: [("goal-box".to_string(), "1,2,3,4".to_string())].into(),
        argv: vec!["edge-run".into(), "--camera".into(), "mock".into()],
        version: "test".into(),
    };
    rec.write_meta(1, &meta).unwrap();
    let goal: Vec<u8> = (0..16 * 16 * 3).map(|i| (i * 7 % 256) as u8).collect();
    rec.write_goal_image(2, &goal, 16, 16).unwrap();
    let mask = mask_from_box(4, 4, 12, 8, 16, 16, 16).unwrap();
    rec.write_goal_mask(3, &mask, 16, 16).unwrap();

    let mut cam = MockCamera::new(96, 54);
    let mut pre = Preprocessor::new(224);
    let mut input = vec![0; pre.output_len()];
    let (mut frames, mut steps) = (Vec::new(), Vec::new());
    for i in 0..6u32 {
        cam.set_pose(0.05 * i as f32, 0.0, 0.15 * (i as f32 - 2.5), 0.0);
        let mut frame = mock_frame(&mut cam);
        frame.stamp_ns = 1_000_000_000 + u64::from(i) * 33_333_333;
        rec.write_camera(&frame).unwrap();
        pre.run(&frame.rgb, frame.width, frame.height, &mut input)
            .unwrap();
        let step = toy_policy(&input, u64::from(i), &frame);
        rec.write_step(frame.stamp_ns + 1, &step).unwrap();
        rec.write_telemetry(frame.stamp_ns + 2, &telemetry(i))
            .unwrap();
        frames.push(frame);
        steps.push(step);
    }
    assert!(
        !path.exists(),
        "the final file must not exist before finish"
    );
    assert!(rec.tmp_path().exists());
    let done = rec.finish().unwrap();
    assert_eq!(done, path);
    (frames, steps)
}

#[test]
fn record_then_replay_is_lossless_with_png() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let (frames, steps) = record_run(&path, png_options());
    assert!(path.exists());
    assert!(!tmp_path_for(&path).exists(), "the temp file was renamed");

    let rec = read_recording(&path).unwrap();
    let meta = rec.meta.unwrap();
    assert_eq!(
        (meta.seed, meta.model_dir.as_str()),
        (42, "models/rocket2-1x")
    );
    assert_eq!(meta.flags["goal-box"], "1,2,3,4");
    let (goal, gw, gh) = rec.goal_image.unwrap();
    assert_eq!((gw, gh), (16, 16));
    assert_eq!(
        goal,
        (0..16 * 16 * 3)
            .map(|i| (i * 7 % 256) as u8)
            .collect::<Vec<_>>()
    );
    let (mask, _, _) = rec.goal_mask.unwrap();
    assert_eq!(mask, mask_from_box(4, 4, 12, 8, 16, 16, 16).unwrap());

    assert_eq!(rec.frames.len(), frames.len());
    for (got, want) in rec.frames.iter().zip(&frames) {
        assert_eq!(got.rgb, want.rgb, "PNG frames are bit-identical");
        assert_eq!((got.width, got.height), (want.width, want.height));
        assert_eq!(got.stamp_ns, want.stamp_ns);
        assert_eq!(u64::from(got.sequence), want.seq);
    }
    assert_eq!(rec.steps, steps);
    assert_eq!(rec.telemetry.len(), 6);
    assert_eq!(
        rec.telemetry[3],
        (1_000_000_000 + 3 * 33_333_333 + 2, telemetry(3))
    );
}

/// The `mcap:` camera source replays the frames; the same preprocessing and the same
/// (deterministic) policy then give exactly the recorded actions.
#[test]
fn replayed_run_reproduces_its_actions() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let (frames, steps) = record_run(&path, png_options());

    let mut src = open_source(
        &format!("mcap:{}", path.display()),
        &SourceOptions::default(),
    )
    .unwrap();
    let mut pre = Preprocessor::new(224);
    let mut input = vec![0; pre.output_len()];
    let mut frame = Frame::new();
    let mut replayed = Vec::new();
    while src.next_frame_into(&mut frame).unwrap() {
        pre.run(&frame.rgb, frame.width, frame.height, &mut input)
            .unwrap();
        replayed.push(toy_policy(&input, replayed.len() as u64, &frame));
    }
    assert_eq!(replayed, steps);
    assert_eq!(
        frame.stamp_ns,
        frames.last().unwrap().stamp_ns,
        "original stamps"
    );
    // The steps do turn: the ball crosses the image during the run.
    let cams: Vec<u8> = steps.iter().map(|s| s.agent_action.camera).collect();
    assert!(cams.contains(&59) && cams.contains(&61), "{cams:?}");
}

#[test]
fn jpeg_recording_replays_close_to_the_original() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let (frames, _) = record_run(&path, RecorderOptions::default());
    let rec = read_recording(&path).unwrap();
    for (got, want) in rec.frames.iter().zip(&frames) {
        assert_eq!(got.rgb.len(), want.rgb.len());
        let mad: f64 = got
            .rgb
            .iter()
            .zip(&want.rgb)
            .map(|(&a, &b)| f64::from(a.abs_diff(b)))
            .sum::<f64>()
            / got.rgb.len() as f64;
        // The room's texel noise (±10 % per 6 cm texel) is what JPEG loses most of.
        assert!(mad < 6.0, "mean abs difference {mad}");
    }
}

/// What Foxglove reads: the channel schema and the JSON fields of `foxglove.CompressedImage`.
#[test]
fn camera_messages_are_foxglove_compressed_images() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let (frames, _) = record_run(&path, png_options());
    let bytes = std::fs::read(&path).unwrap();
    let mut topics = std::collections::BTreeSet::new();
    let mut camera = 0;
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        assert_eq!(msg.channel.message_encoding, "json");
        let schema = msg
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        assert_eq!(schema.encoding, "jsonschema");
        topics.insert(msg.channel.topic.clone());
        if msg.channel.topic == "/camera" {
            assert_eq!(schema.name, "foxglove.CompressedImage");
            let v: serde_json::Value = serde_json::from_slice(&msg.data).unwrap();
            let stamp = frames[camera].stamp_ns;
            assert_eq!(v["timestamp"]["sec"], stamp / 1_000_000_000);
            assert_eq!(v["timestamp"]["nsec"], stamp % 1_000_000_000);
            assert_eq!(v["frame_id"], "camera");
            assert_eq!(v["format"], "png");
            assert!(
                v["data"].as_str().unwrap().starts_with("iVBORw0KGgo"),
                "base64 PNG"
            );
            assert_eq!(msg.log_time, stamp);
            camera += 1;
        }
    }
    assert_eq!(camera, frames.len());
    let want = [
        "/camera",
        "/car/telemetry",
        "/goal/image",
        "/goal/mask",
        "/policy/step",
        "/run/meta",
    ];
    assert_eq!(topics.into_iter().collect::<Vec<_>>(), want);
}

#[test]
fn an_unfinished_run_leaves_only_the_temp_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("crash.mcap");
    let opts = RecorderOptions {
        camera: CameraEncoding::Png,
        flush_interval: std::time::Duration::ZERO,
        ..RecorderOptions::default()
    };
    let mut rec = Recorder::create(&path, opts).unwrap();
    let mut cam = MockCamera::new(32, 18);
    for i in 0..3 {
        let mut f = mock_frame(&mut cam);
        f.stamp_ns = 10 + i;
        rec.write_camera(&f).unwrap();
    }
    // A crash: nothing runs after this point, no finish, no destructor.
    std::mem::forget(rec);
    let tmp = tmp_path_for(&path);
    assert!(!path.exists());
    assert!(tmp.exists());

    // The flushed chunks are readable; the missing summary shows up as an error at the end.
    let mut replay = Replay::open(&tmp).unwrap();
    let mut got = 0;
    let mut ended_with_error = false;
    loop {
        match replay.next_event() {
            Ok(Some(ReplayEvent::Camera(_))) => got += 1,
            Ok(Some(_)) => {}
            Ok(None) => break,
            Err(_) => {
                ended_with_error = true;
                break;
            }
        }
    }
    assert!(got >= 2, "frames up to the last flush survive ({got})");
    assert!(
        ended_with_error,
        "a file without its footer is not taken as complete"
    );

    // A new recorder refuses to overwrite the unfinished one.
    let err = Recorder::create(&path, png_options())
        .map(|_| ())
        .unwrap_err();
    assert!(matches!(err, RecordError::TmpExists { .. }), "{err:?}");
    assert!(err.to_string().contains("crash.mcap.tmp"), "{err}");
}

#[test]
fn a_dropped_recorder_does_not_publish_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dropped.mcap");
    {
        let mut rec = Recorder::create(&path, png_options()).unwrap();
        rec.write_meta(0, &RunMeta::default()).unwrap();
    }
    assert!(!path.exists());
    assert!(tmp_path_for(&path).exists());
}
