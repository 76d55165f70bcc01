//! The car's room as training data (`rocket-train room-demos`) and the shipped-policy format
//! (`rocket-train ship`).

use rocket_tasks::demo::DemoSet;
use std::path::Path;
use std::process::Command;
use tch::{nn, Kind};
use train::checkpoint::{fill_r2fix, save, StateDict};

fn rocket_train(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rocket-train"))
        .args(args)
        .output()
        .unwrap()
}

fn shard_bytes(dir: &Path) -> Vec<Vec<u8>> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "safetensors"))
        .collect();
    files.sort();
    files.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

#[test]
fn room_demos_write_a_set_of_expert_episodes_independent_of_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for (dir, threads) in [(&a, "2"), (&b, "1")] {
        let out = rocket_train(&[
            "room-demos",
            "--episodes",
            "6",
            "--size",
            "32",
            "--threads",
            threads,
            "--quiet",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let set = DemoSet::open(&a).unwrap();
    let m = &set.manifest;
    assert_eq!(m.episodes, 6);
    assert!(
        m.successes >= 5,
        "expert success {}/6 with perturbations",
        m.successes
    );
    assert!(
        m.frames >= 6 * 5 && m.frames <= 6 * 100,
        "{} frames",
        m.frames
    );
    let sh = set.shard(0).unwrap();
    assert_eq!(sh.frames.len(), sh.label_camera.len() * 32 * 32 * 3);
    // Approach, in the room's obj_id; some perturbed steps; the aux target sees the ball.
    assert!(sh.episodes.iter().all(|e| e[3] == 6 && e[5] == 0));
    assert!(sh.perturbed.contains(&1) && sh.perturbed.contains(&0));
    assert!(sh.aux.chunks(7).any(|a| a[0] == 1.0) && sh.aux.chunks(7).any(|a| a[0] == 0.0));
    assert_eq!(
        shard_bytes(&a),
        shard_bytes(&b),
        "1 and 2 threads write the same set"
    );

    // Bad flags are named.
    let out = rocket_train(&[
        "room-demos",
        "--episodes",
        "1",
        "--mix",
        "easy=1,lobby=2",
        "--out",
        tmp.path().join("c").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--mix") && err.contains("lobby"), "{err}");
}

#[test]
fn ship_writes_float16_that_reads_back_within_half_precision() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = export::model_config::ModelConfig::preset("rocket2-tiny").unwrap();
    let vs = nn::VarStore::new(tch::Device::Cpu);
    let _m = train::model::Rocket2::new(&vs, &cfg);
    fill_r2fix(&vs);
    let full = tmp.path().join("full.safetensors");
    save(&vs, &full).unwrap();
    let half = tmp.path().join("policy/half.safetensors");
    let out = rocket_train(&[
        "ship",
        "--weights",
        full.to_str().unwrap(),
        "--config",
        "rocket2-tiny",
        "--out",
        half.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (a, b) = (
        std::fs::metadata(&full).unwrap().len(),
        std::fs::metadata(&half).unwrap().len(),
    );
    assert!(b < a * 6 / 10, "{b} bytes against {a}");
    let (f, h) = (
        StateDict::read(&full).unwrap(),
        StateDict::read(&half).unwrap(),
    );
    assert_eq!(
        f.tensors.keys().collect::<Vec<_>>(),
        h.tensors.keys().collect::<Vec<_>>()
    );
    for (k, t) in &f.tensors {
        let u = &h.tensors[k];
        assert_eq!(u.kind(), Kind::Float, "{k} widened on read");
        // f16 keeps 11 significant bits: relative error ≤ 2^-11 (plus subnormals near 0).
        let err = (t - u).abs() - t.abs() * 2f64.powi(-11);
        assert!(err.max().double_value(&[]) <= 6.0e-8, "{k}");
    }
    // The wrong model: an error naming the flag and the preset.
    let out = rocket_train(&[
        "ship",
        "--weights",
        full.to_str().unwrap(),
        "--config",
        "rocket2-tiny-96",
        "--out",
        tmp.path().join("x.safetensors").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not a rocket2-tiny-96 checkpoint"), "{err}");
    assert!(!tmp.path().join("x.safetensors").exists());
}
