//! A policy in the car's room (`train::room`): room DAgger through an exported model (the
//! learner drives, the scripted expert labels) and the in-process room evaluation, on the
//! deployed graphs and decoding.

use export::graph::{Precision, Weights};
use export::model_config::ModelConfig;
use export::package::export_policy;
use rocket_tasks::demo::{DemoSet, Shard};
use std::path::{Path, PathBuf};
use train::model::Rocket2;
use train::room::{room_demos, room_eval, RoomDemoArgs, RoomEvalArgs, RoomKind, MAX_STEPS};
use train::tch::{nn, Device};

fn read(dir: &Path) -> Vec<Shard> {
    let set = DemoSet::open(dir).unwrap();
    (0..set.manifest.shards.len())
        .map(|i| set.shard(i).unwrap())
        .collect()
}

/// A fresh rocket2-tiny (64 px), exported: a policy that knows nothing.
fn fresh_policy(dir: &Path) -> PathBuf {
    let cfg = ModelConfig::preset("rocket2-tiny").unwrap();
    train::tch::manual_seed(9);
    let vs = nn::VarStore::new(Device::Cpu);
    let _model = Rocket2::new(&vs, &cfg);
    let ckpt = dir.join("checkpoint.safetensors");
    train::checkpoint::save(&vs, &ckpt).unwrap();
    let onnx = dir.join("onnx");
    export_policy(
        &cfg,
        &Weights::from_safetensors(&ckpt).unwrap(),
        Precision::F32,
        &onnx,
        "test",
    )
    .unwrap();
    onnx
}

fn args(out: PathBuf, policy: Option<PathBuf>, beta: f64, threads: usize) -> RoomDemoArgs {
    RoomDemoArgs {
        episodes: 4,
        out,
        size: 64,
        epsilon: 0.0,
        seed: 7,
        threads,
        policy,
        beta,
        quiet: true,
        ..RoomDemoArgs::default()
    }
}

#[test]
fn room_dagger_records_the_learner_with_expert_labels() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let onnx = fresh_policy(d);

    // β = 1: the expert drives every step, so the set is the plain expert's.
    room_demos(&args(d.join("plain"), None, 0.0, 2)).unwrap();
    room_demos(&args(d.join("b1"), Some(onnx.clone()), 1.0, 2)).unwrap();
    let (plain, b1) = (read(&d.join("plain")), read(&d.join("b1")));
    assert_eq!(plain[0].frames, b1[0].frames);
    assert_eq!(plain[0].label_camera, b1[0].label_camera);
    assert_eq!(plain[0].exec_buttons, b1[0].exec_buttons);
    assert!(b1[0].perturbed.iter().all(|&p| p == 0));

    // β = 0: the untrained learner drives; every label is still the expert's, and a step
    // is marked perturbed exactly when what ran differs from the label.
    room_demos(&args(d.join("b0"), Some(onnx.clone()), 0.0, 2)).unwrap();
    let b0 = read(&d.join("b0"));
    let sh = &b0[0];
    let mut learner_steps = 0;
    for i in 0..sh.len() {
        let differs =
            (sh.exec_buttons[i], sh.exec_camera[i]) != (sh.label_buttons[i], sh.label_camera[i]);
        assert_eq!(sh.perturbed[i] == 1, differs, "step {i}");
        learner_steps += usize::from(differs);
    }
    assert!(
        learner_steps * 2 > sh.len(),
        "{learner_steps} of {}",
        sh.len()
    );
    assert_ne!(sh.frames, plain[0].frames, "the learner went elsewhere");
    // Independent of the threads.
    room_demos(&args(d.join("b0-1"), Some(onnx.clone()), 0.0, 1)).unwrap();
    assert_eq!(read(&d.join("b0-1"))[0].frames, sh.frames);

    // A learner of the wrong size, and β without a learner, are named errors.
    let mut bad = args(d.join("bad"), Some(onnx.clone()), 0.5, 1);
    bad.size = 96;
    let e = room_demos(&bad).unwrap_err().to_string();
    assert!(e.contains("takes 64×64 frames but --size is 96"), "{e}");
    let e = room_demos(&args(d.join("bad2"), None, 0.5, 1))
        .unwrap_err()
        .to_string();
    assert!(e.contains("--beta") && e.contains("--policy"), "{e}");
}

#[test]
fn room_eval_runs_the_exported_policy_seeded_and_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let onnx = fresh_policy(dir.path());
    let a = RoomEvalArgs {
        policy: onnx,
        kind: RoomKind::Easy,
        episodes: 3,
        first_seed: 1,
        trial_starts: true,
        sample: Some(4),
        threads: 2,
        strips: true,
    };
    let eps = room_eval(&a).unwrap();
    assert_eq!(
        eps.iter().map(|e| e.seed).collect::<Vec<_>>(),
        vec![1, 2, 3]
    );
    for e in &eps {
        assert!(e.steps >= 1 && e.steps <= MAX_STEPS, "{e:?}");
        assert!(
            e.success || e.collided || e.steps == MAX_STEPS,
            "a failure hit something or ran to the cap: seed {}",
            e.seed
        );
        assert!(!(e.success && e.collided));
        assert!(e.final_distance_m.is_finite() && e.final_distance_m > 0.0);
    }
    // Seeded: the same episodes on one thread.
    let again = room_eval(&RoomEvalArgs {
        threads: 1,
        ..a.clone()
    })
    .unwrap();
    let key = |v: &[train::room::RoomEpisode]| {
        v.iter()
            .map(|e| (e.steps, e.final_distance_m.to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(key(&eps), key(&again));
    // Strips: the goal, then every 4th frame; the sheet is a PNG with a row per episode.
    for e in &eps {
        assert_eq!(e.strip.len(), 1 + e.steps.div_ceil(4), "seed {}", e.seed);
        assert!(e.strip.iter().all(|f| f.len() == 64 * 64 * 3));
    }
    let png = dir.path().join("strips.png");
    train::room::write_room_strips(&png, &eps, 64).unwrap();
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert_eq!(height, 3 * (64 + 4 + 14), "a row per episode");
    let e = room_eval(&RoomEvalArgs {
        kind: RoomKind::Random,
        ..a
    })
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("--trial-starts needs --kind easy or hard"),
        "{e}"
    );
}

/// The policy the repository ships (`deploy/policy/`, docs/TRAINING.md §7): float16, small,
/// exports like any checkpoint, and drives to the ball in the easy room in process (the
/// deployed-path trials are `scripts/room_trials.sh`).
#[test]
fn the_shipped_policy_is_small_exports_and_reaches_the_ball_in_the_easy_room() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let file = root.join("deploy/policy/rocket2-tiny-96-room.safetensors");
    let bytes = std::fs::read(&file).unwrap();
    assert!(bytes.len() <= 20 << 20, "{} bytes", bytes.len());
    // Every float tensor is stored as F16 (the safetensors header).
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header = std::str::from_utf8(&bytes[8..8 + n]).unwrap();
    assert!(
        header.contains("\"F16\"") && !header.contains("\"F32\""),
        "{header:.200}"
    );

    let dir = tempfile::tempdir().unwrap();
    let cfg = ModelConfig::preset("rocket2-tiny-96").unwrap();
    let onnx = dir.path().join("onnx");
    export_policy(
        &cfg,
        &Weights::from_safetensors(&file).unwrap(),
        Precision::F32,
        &onnx,
        "test",
    )
    .unwrap();
    let eps = room_eval(&RoomEvalArgs {
        policy: onnx,
        kind: RoomKind::Easy,
        episodes: 4,
        first_seed: 0,
        trial_starts: true,
        sample: Some(1),
        threads: 2,
        strips: false,
    })
    .unwrap();
    let ok = eps.iter().filter(|e| e.success).count();
    assert!(
        ok >= 3,
        "{ok}/4 easy trial starts reached the ball: {:?}",
        eps.iter()
            .map(|e| (e.seed, e.success, e.steps))
            .collect::<Vec<_>>()
    );
}
