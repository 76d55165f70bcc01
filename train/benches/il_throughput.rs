//! Imitation training throughput: frames per second through forward + backward + AdamW of
//! `rocket-train il`'s step (tBPTT chunks, BC + aux losses), on random frames, in float32 and
//! with the model in bfloat16. tch exposes no CPU autocast, so "bf16" here is the whole model
//! in bf16 with f32 optimizer moments.
//!
//! `cargo bench -p train --bench il_throughput [-- PRESET [BATCH [SEQ_LEN [STEPS]]]]`
//! (defaults rocket2-tiny, 16, 32, 10). Prints one line per precision.

use export::model_config::ModelConfig;
use std::time::Instant;
use tch::{nn, Device, Kind, Tensor};
use train::il::adamw::AdamW;
use train::il::data::Batch;
use train::il::{run_batch, AuxHeads};
use train::model::Rocket2;

fn batch(cfg: &ModelConfig, b: i64, l: i64) -> Batch {
    let s = cfg.image_size() as i64;
    let u8s = |shape: &[i64]| Tensor::randint(256, shape, (Kind::Uint8, Device::Cpu));
    Batch {
        image: u8s(&[b, l, s, s, 3]),
        goal_image: u8s(&[b, s, s, 3]),
        goal_mask: Tensor::randint(2, [b, s, s], (Kind::Uint8, Device::Cpu)),
        obj_id: Tensor::full([b, l], 6, (Kind::Int64, Device::Cpu)),
        prev_buttons: Tensor::randint(2, [b, l, 19], (Kind::Int64, Device::Cpu)),
        prev_camera: Tensor::randn([b, l, 2], (Kind::Float, Device::Cpu)),
        label_buttons: Tensor::randint(8641, [b, l], (Kind::Int64, Device::Cpu)),
        label_camera: Tensor::randint(121, [b, l], (Kind::Int64, Device::Cpu)),
        // No step weighted apart: `--act-weight` (default 1) does not change the work.
        label_act: Tensor::zeros([b, l], (Kind::Float, Device::Cpu)),
        aux: Tensor::rand([b, l, 7], (Kind::Float, Device::Cpu)).round(),
        scene: None,
        valid: Tensor::ones([b, l], (Kind::Float, Device::Cpu)),
        bc_keep: Tensor::ones([b, 1], (Kind::Float, Device::Cpu)),
        goal_task: (0..b).collect(),
        steps: (b * l) as usize,
    }
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let preset = args.first().map(String::as_str).unwrap_or("rocket2-tiny");
    let b: i64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(16);
    let l: i64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(32);
    let steps: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(10);
    let cfg = ModelConfig::preset_or_file(preset).unwrap_or_else(|e| panic!("{e}"));
    tch::manual_seed(0);
    let data = batch(&cfg, b, l);
    for kind in [Kind::Float, Kind::BFloat16] {
        let mut vs = nn::VarStore::new(Device::Cpu);
        let model = Rocket2::new(&vs, &cfg);
        if kind == Kind::BFloat16 {
            vs.bfloat16();
        }
        let mut opt = AdamW::new(&vs, 0.001);
        let mut times = Vec::new();
        for i in 0..steps + 2 {
            let t = Instant::now();
            opt.zero_grad();
            let m = run_batch(
                &model,
                &AuxHeads::none(),
                &cfg,
                &data,
                Device::Cpu,
                true,
                &Default::default(),
            )
            .expect("no aux heads, no scene labels needed");
            opt.clip_grad_norm(1.0);
            opt.step(1e-4);
            assert!(m.loss.is_finite(), "{kind:?}: loss {}", m.loss);
            if i >= 2 {
                times.push(t.elapsed().as_secs_f64());
            }
        }
        times.sort_by(f64::total_cmp);
        let med = times[times.len() / 2];
        println!(
            "il_throughput preset={preset} kind={} batch={b} seq_len={l} threads={} step_s={med:.3} frames_per_s={:.0}",
            if kind == Kind::Float { "f32" } else { "bf16" },
            tch::get_num_threads(),
            (b * l) as f64 / med
        );
    }
}
