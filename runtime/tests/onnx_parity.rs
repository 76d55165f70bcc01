//! ONNX Runtime on graphs exported from the fixture weights (rule r2fix-v1) reproduces the
//! reference outputs of `shared/fixtures` step by step, within the fixture tolerances.

use export::graph::{Precision, Weights};
use export::model_config::ModelConfig;
use export::package::export_policy;
use runtime::policy::EdgeModel;
use std::collections::HashMap;

struct Fixture(HashMap<String, (Vec<usize>, Vec<u8>, safetensors::Dtype)>);

impl Fixture {
    fn load(name: &str) -> Self {
        let path = export::fixtures::dir()
            .join(name)
            .join("outputs.safetensors");
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
        Self(
            st.tensors()
                .into_iter()
                .map(|(k, v)| (k, (v.shape().to_vec(), v.data().to_vec(), v.dtype())))
                .collect(),
        )
    }
    fn u8s(&self, k: &str) -> &[u8] {
        &self.0[k].1
    }
    fn f32s(&self, k: &str) -> Vec<f32> {
        let (_, d, t) = &self.0[k];
        assert_eq!(*t, safetensors::Dtype::F32, "{k}");
        d.chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    }
    fn f64s(&self, k: &str) -> Vec<f64> {
        self.0[k]
            .1
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
    fn i64s(&self, k: &str) -> Vec<i64> {
        self.0[k]
            .1
            .chunks_exact(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
}

fn assert_close(what: &str, got: &[f32], want: &[f32]) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    let mut worst = 0.0f64;
    for (g, w) in got.iter().zip(want) {
        let (g, w) = (*g as f64, *w as f64);
        let excess = (g - w).abs() - (1e-4 + 1e-3 * w.abs());
        assert!(excess <= 0.0, "{what}: {g} vs {w}");
        worst = worst.max((g - w).abs());
    }
    eprintln!("{what}: max |diff| {worst:.2e}");
}

fn run(fixture: &str, preset: &str) {
    let f = Fixture::load(fixture);
    let cfg = ModelConfig::preset(preset).unwrap();
    let dir = tempfile::tempdir().unwrap();
    export_policy(
        &cfg,
        &Weights::r2fix(&cfg),
        Precision::F32,
        dir.path(),
        "r2fix",
    )
    .unwrap();
    let model = EdgeModel::load(dir.path(), 2).unwrap();
    let mut p = model.new_state().unwrap();
    model
        .begin_episode(
            &mut p,
            f.u8s("input.goal_image"),
            f.u8s("input.goal_mask"),
            f.i64s("input.obj_id")[0],
        )
        .unwrap();
    let frames = f.u8s("input.obs_image");
    let s = cfg.image_size();
    let t_len = frames.len() / (s * s * 3);
    let buttons = f.i64s("input.prev_buttons");
    let camera = f.f32s("input.prev_camera");
    let (wb, wc, wv, wa) = (
        f.f32s("step.pi_buttons_logp"),
        f.f32s("step.pi_camera_logp"),
        f.f32s("step.vpred_raw"),
        f.f32s("step.aux_vis"),
    );
    for t in 0..t_len {
        let mut b = [0i64; 19];
        b.copy_from_slice(&buttons[t * 19..(t + 1) * 19]);
        p.set_prev_action(&b, [camera[2 * t], camera[2 * t + 1]]);
        model
            .vision(&mut p, &frames[t * s * s * 3..(t + 1) * s * s * 3])
            .unwrap();
        let out = model.step(&mut p).unwrap();
        assert_close(
            &format!("{fixture} step {t} buttons"),
            out.buttons_logp,
            &wb[t * 8641..(t + 1) * 8641],
        );
        assert_close(
            &format!("{fixture} step {t} camera"),
            out.camera_logp,
            &wc[t * 121..(t + 1) * 121],
        );
        assert_close(
            &format!("{fixture} step {t} vpred"),
            &[out.vpred],
            &wv[t..t + 1],
        );
        assert_close(
            &format!("{fixture} step {t} aux"),
            out.aux_vis,
            &wa[t * 7..(t + 1) * 7],
        );
    }
    // Final memory: per block [sum K, sum K², sum V, sum V², #valid].
    let summary = f.f64s("step.state_summary");
    for i in 0..cfg.num_layers() {
        let (k, v, valid) = p.memory(i);
        let sum = |x: &[f32]| x.iter().map(|&a| a as f64).sum::<f64>();
        let sq = |x: &[f32]| x.iter().map(|&a| (a as f64) * (a as f64)).sum::<f64>();
        let w = &summary[i * 5..(i + 1) * 5];
        assert!(
            (sum(k) - w[0]).abs() <= 1e-2 && (sum(v) - w[2]).abs() <= 1e-2,
            "block {i} sums"
        );
        assert!(
            (sq(k) - w[1]).abs() <= 1e-5 * w[1] && (sq(v) - w[3]).abs() <= 1e-5 * w[3],
            "block {i} squares"
        );
        assert_eq!(
            valid.iter().filter(|&&b| b).count() as f64,
            w[4],
            "block {i} valid count"
        );
    }
}

#[test]
fn onnx_runtime_matches_the_rocket2_window_fixture_step_by_step() {
    run("rocket2-window", "rocket2-window");
}

#[test]
fn onnx_runtime_matches_the_rocket2_1x_fixture_step_by_step() {
    run("rocket2-1x", "rocket2-1x");
}
