//! The step path allocates nothing on the Rust heap after warm-up (counting global
//! allocator), and bad model directories fail with errors that say what is wrong.

use export::graph::{Precision, Weights};
use export::model_config::ModelConfig;
use export::package::export_policy;
use runtime::policy::{EdgeModel, PolicyError};

mod common;
use common::alloc::{allocations_in, Counting};

#[global_allocator]
static GLOBAL: Counting = Counting;

fn small_export(dir: &std::path::Path) -> ModelConfig {
    let cfg = ModelConfig::preset("rocket2-cpu-small").unwrap();
    export_policy(&cfg, &Weights::r2fix(&cfg), Precision::F32, dir, "r2fix").unwrap();
    cfg
}

#[test]
fn vision_and_step_allocate_nothing_after_warm_up() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small_export(dir.path());
    let model = EdgeModel::load(dir.path(), 1).unwrap();
    let mut p = model.new_state().unwrap();
    let s = cfg.image_size();
    let goal = vec![100u8; s * s * 3];
    let mask = vec![1u8; s * s];
    model.begin_episode(&mut p, &goal, &mask, 2).unwrap();
    let mut frame = vec![0u8; s * s * 3];
    let mut best = [0usize; 1];
    for warm in 0..3 {
        frame.fill(warm as u8 * 40);
        model.vision(&mut p, &frame).unwrap();
        model.step(&mut p).unwrap();
    }
    // The counter itself works: one deliberate allocation is seen.
    assert_eq!(
        allocations_in(|| drop(std::hint::black_box(Vec::<u8>::with_capacity(16)))),
        1,
        "the counting allocator must see allocations"
    );
    let n = allocations_in(|| {
        for t in 0..40u8 {
            frame.fill(t.wrapping_mul(7));
            p.set_prev_action(&[0; 19], [0.0, 1.0]);
            model.vision(&mut p, &frame).unwrap();
            let out = model.step(&mut p).unwrap();
            best[0] = export::vpt::argmax(out.buttons_logp);
        }
    });
    assert_eq!(
        n, 0,
        "{n} heap allocations in 40 steps (last argmax {})",
        best[0]
    );
    assert_eq!(p.steps(), 43);
}

fn load_err(dir: &std::path::Path) -> String {
    match EdgeModel::load(dir, 1) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("{} loaded", dir.display()),
    }
}

#[test]
fn bad_model_directories_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    small_export(dir.path());
    let d = dir.path();

    // A graph file with different bytes than the manifest recorded.
    let step = d.join("step.onnx");
    let good = std::fs::read(&step).unwrap();
    let mut bad = good.clone();
    let mid = bad.len() / 2;
    bad[mid] ^= 0xFF;
    std::fs::write(&step, &bad).unwrap();
    let e = load_err(d);
    assert!(e.contains("step.onnx") && e.contains("sha256"), "{e}");

    // A missing graph.
    std::fs::remove_file(&step).unwrap();
    let e = load_err(d);
    assert!(e.contains("step.onnx"), "{e}");

    // A corrupt graph whose manifest hash was updated: ONNX Runtime refuses it, by name.
    std::fs::write(&step, b"definitely not protobuf").unwrap();
    let manifest_path = d.join("manifest.json");
    let mut m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&manifest_path).unwrap()).unwrap();
    use sha2::Digest;
    let hex: String = sha2::Sha256::digest(b"definitely not protobuf")
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    m["graphs"]["step"]["sha256"] = hex.into();
    std::fs::write(&manifest_path, serde_json::to_vec(&m).unwrap()).unwrap();
    let e = load_err(d);
    assert!(e.contains("step.onnx"), "{e}");

    // The right graph but a manifest that disagrees with it (a shape changed).
    std::fs::write(&step, &good).unwrap();
    let hex: String = sha2::Sha256::digest(&good)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    m["graphs"]["step"]["sha256"] = hex.into();
    m["graphs"]["step"]["inputs"][0]["shape"] = serde_json::json!([1, 99, 256]);
    std::fs::write(&manifest_path, serde_json::to_vec(&m).unwrap()).unwrap();
    let e = load_err(d);
    assert!(
        e.contains("do not match") && e.contains("obs_tokens"),
        "{e}"
    );

    // No manifest at all.
    std::fs::remove_file(&manifest_path).unwrap();
    let e = load_err(d);
    assert!(e.contains("manifest.json"), "{e}");

    // Frames of the wrong size are refused, not truncated.
    let dir2 = tempfile::tempdir().unwrap();
    small_export(dir2.path());
    let model = EdgeModel::load(dir2.path(), 1).unwrap();
    let mut p = model.new_state().unwrap();
    match model.vision(&mut p, &[0u8; 10]) {
        Err(PolicyError::Input {
            what,
            expected,
            got,
        }) => assert_eq!((what, got), ("frame", 10), "{expected}"),
        other => panic!("{:?}", other.err()),
    }
}

/// One model, two episode states: stepping them interleaved gives each exactly what it gets
/// alone (the states share sessions, nothing else), and a state refuses another model.
#[test]
fn episode_states_on_one_model_are_independent() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small_export(dir.path());
    let model = EdgeModel::load(dir.path(), 1).unwrap();
    let s = cfg.image_size();
    let frames: Vec<Vec<u8>> = (0..4u8)
        .map(|t| {
            (0..s * s * 3)
                .map(|i| (i as u8).wrapping_mul(t + 3))
                .collect()
        })
        .collect();
    let goals = [vec![30u8; s * s * 3], vec![220u8; s * s * 3]];
    let mask: Vec<u8> = (0..s * s).map(|i| u8::from(i % 5 == 0)).collect();
    let alone = |g: &[u8], obj: i64| -> Vec<Vec<f32>> {
        let mut st = model.new_state().unwrap();
        model.begin_episode(&mut st, g, &mask, obj).unwrap();
        frames
            .iter()
            .map(|f| {
                model.vision(&mut st, f).unwrap();
                model.step(&mut st).unwrap().buttons_logp.to_vec()
            })
            .collect()
    };
    let want = [alone(&goals[0], 2), alone(&goals[1], 6)];
    assert_ne!(want[0], want[1], "different goals give different outputs");
    let mut sts = [model.new_state().unwrap(), model.new_state().unwrap()];
    model
        .begin_episode(&mut sts[0], &goals[0], &mask, 2)
        .unwrap();
    model
        .begin_episode(&mut sts[1], &goals[1], &mask, 6)
        .unwrap();
    for (t, f) in frames.iter().enumerate() {
        for (i, st) in sts.iter_mut().enumerate() {
            model.vision(st, f).unwrap();
            let got = model.step(st).unwrap().buttons_logp.to_vec();
            assert_eq!(got, want[i][t], "state {i} step {t}");
        }
    }

    let dir2 = tempfile::tempdir().unwrap();
    small_export(dir2.path());
    let other = EdgeModel::load(dir2.path(), 1).unwrap();
    match other.step(&mut sts[0]) {
        Err(e @ PolicyError::ForeignState { .. }) => {
            assert!(e.to_string().contains("another model"), "{e}")
        }
        r => panic!("a state of another model ran: {:?}", r.err()),
    }
    let mut foreign = other.new_state().unwrap();
    assert!(matches!(
        foreign.copy_vision_from(&sts[0]),
        Err(PolicyError::ForeignState { .. })
    ));
}
