//! Time per step of a ROCKET-2 preset, batch 1, on this machine, in f32 and bf16.
//!
//! `cargo bench -p train --bench policy_step [-- PRESET [STEPS]]` (default `rocket2-1x`, 20).
//! A step is what the agent does per frame: view ViT on one frame, resampler, the recurrent
//! stack with a *full* memory window (the worst case: the window is filled before timing), and
//! the heads. The goal is encoded once per episode and is timed separately. Prints one line per
//! precision with median and mean; the figures go to docs/BENCHMARKS.md.

use export::model_config::ModelConfig;
use std::time::Instant;
use tch::{nn, Device, Kind, Tensor};
use train::checkpoint::fill_r2fix;
use train::model::{PolicyInput, PolicyState, Rocket2};

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let preset = args.first().map(String::as_str).unwrap_or("rocket2-1x");
    let steps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let cfg = ModelConfig::preset_or_file(preset).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("preset {preset}, {} threads", tch::get_num_threads());
    for kind in [Kind::Float, Kind::BFloat16] {
        let mut vs = nn::VarStore::new(Device::Cpu);
        let model = Rocket2::new(&vs, &cfg);
        fill_r2fix(&vs);
        if kind == Kind::BFloat16 {
            vs.bfloat16();
        }
        let _g = tch::no_grad_guard();
        let s = cfg.image_size() as i64;
        tch::manual_seed(0);
        let goal = Tensor::randint(256, [1, s, s, 3], (Kind::Uint8, Device::Cpu));
        let mask = Tensor::randint(2, [1, s, s], (Kind::Uint8, Device::Cpu));
        let t0 = Instant::now();
        let cross = model.encode_goal(&goal, &mask);
        let goal_ms = t0.elapsed().as_secs_f64() * 1e3;
        // Fill the memory window with one long chunk of tokens.
        let mut state = PolicyState::initial_kind(&cfg, 1, Device::Cpu, kind);
        let n = cfg.tokens_per_step() as i64;
        let warm = Tensor::randn(
            [1, cfg.file.mem_len as i64, n, cfg.hiddim() as i64],
            (kind, Device::Cpu),
        );
        model.forward_tokens(&warm, &mut state);
        let frame = Tensor::randint(256, [1, 1, s, s, 3], (Kind::Uint8, Device::Cpu));
        let obj = Tensor::from_slice(&[2i64]).view([1, 1]);
        let buttons = Tensor::zeros([1, 1, 19], (Kind::Int64, Device::Cpu));
        let camera = Tensor::zeros([1, 1, 2], (Kind::Float, Device::Cpu));
        let input = PolicyInput {
            image: &frame,
            obj_id: &obj,
            prev_buttons: &buttons,
            prev_camera: &camera,
        };
        let mut times = Vec::new();
        for i in 0..steps + 2 {
            let t = Instant::now();
            let out = model.forward(&input, &cross, &mut state);
            let _ = out.buttons_logp.argmax(-1, false).int64_value(&[0, 0]);
            if i >= 2 {
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
        }
        times.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let median = times[times.len() / 2];
        let mean = times.iter().sum::<f64>() / times.len() as f64;
        println!(
            "policy_step preset={preset} kind={kind:?} batch=1 steps={steps} median_ms={median:.1} mean_ms={mean:.1} min_ms={:.1} goal_encode_ms={goal_ms:.1}",
            times[0]
        );
    }
}
