//! Per-step latency of the exported policy on ONNX Runtime, batch 1, this machine.
//!
//! `cargo bench -p runtime --bench edge_step -- PRESET STEPS LATE_T`
//! (defaults `rocket2-1x 10 200`). For f32 and int8 exports of the preset (fixture weights,
//! cached under target/bench-models/): vision, step and whole tick (vision + step + greedy
//! decode) at t = 1…STEPS, the step again at t = LATE_T (memory full), the raw ONNX Runtime
//! `Session::run` of the same step graph for our overhead, and the greedy-action agreement of
//! int8 with f32 on the same inputs: on the timing run's pseudo-random frames, and on
//! `REAL_STEPS` (default 200) real frames, half a generated world, half the car's room
//! (`common/real_frames.rs`), with the log-probability errors. Prints `key=value` lines for
//! docs/BENCHMARKS.md.
//! `EDGE_EP=cuda` (or `tensorrt`) runs the policy's graphs on that execution provider
//! (edge-run's `--ep`; the raw-ORT line stays on the CPU) and adds `ep=…` to the lines.

use export::graph::{Precision, Weights};
use export::model_config::ModelConfig;
use export::package::export_policy;
use export::vpt;
use runtime::policy::{EdgeModel, Provider};
use std::path::PathBuf;
use std::time::Instant;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

#[path = "common/frame.rs"]
mod frame;
use frame::frame;
#[path = "common/agreement.rs"]
mod agreement;
#[path = "common/real_frames.rs"]
mod real_frames;

fn model_dir(cfg: &ModelConfig, p: Precision) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../target/bench-models")
        .join(format!("{}-{p:?}", cfg.name()));
    if !dir.join("manifest.json").exists() {
        eprintln!("exporting {} {p:?} into {}", cfg.name(), dir.display());
        export_policy(cfg, &Weights::r2fix(cfg), p, &dir, "r2fix").unwrap();
    }
    dir
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let preset = args.first().map(String::as_str).unwrap_or("rocket2-1x");
    let steps: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let late: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
    let cfg = ModelConfig::preset(preset).unwrap();
    let provider = match std::env::var("EDGE_EP") {
        Ok(s) => <Provider as clap::ValueEnum>::from_str(&s, true)
            .unwrap_or_else(|e| panic!("EDGE_EP={s}: {e} (expected cpu, cuda or tensorrt)")),
        Err(_) => Provider::Cpu,
    };
    let ep = match provider {
        Provider::Cpu => String::new(),
        p => format!(" ep={p}"),
    };
    let s = cfg.image_size();
    let goal = frame(s * s * 3, 999_999);
    let mask: Vec<u8> = (0..s * s)
        .map(|i| u8::from((i % s) > s / 3 && (i % s) < s / 2 && (i / s) > s / 3))
        .collect();
    let mut greedy: Vec<Vec<vpt::AgentAction>> = Vec::new();
    // Both models, kept for the real-frame comparison after the timings.
    let mut models = Vec::new();
    for p in [Precision::F32, Precision::Int8] {
        let dir = model_dir(&cfg, p);
        let model = EdgeModel::load_on(&dir, 2, provider).unwrap_or_else(|e| panic!("{e}"));
        let mut st = model.new_state().unwrap();
        model.begin_episode(&mut st, &goal, &mask, 6).unwrap();
        let (mut tv, mut ts, mut tt) = (Vec::new(), Vec::new(), Vec::new());
        let mut actions = Vec::new();
        for t in 0..steps.max(late) {
            // Past the measured steps, fast-forward to LATE_T with the step graph alone (the
            // memory only depends on it; the vision output of the last frame is reused).
            let t0 = Instant::now();
            if t < steps || t + 1 == late {
                model.vision(&mut st, &frame(s * s * 3, t)).unwrap();
            }
            let t1 = Instant::now();
            let out = model.step(&mut st).unwrap();
            let t2 = Instant::now();
            let a = vpt::greedy(out.buttons_logp, out.camera_logp);
            let t3 = Instant::now();
            if t < steps {
                tv.push((t1 - t0).as_secs_f64() * 1e3);
                ts.push((t2 - t1).as_secs_f64() * 1e3);
                tt.push((t3 - t0).as_secs_f64() * 1e3);
                actions.push(a);
            }
            if t + 1 == late {
                println!(
                    "edge_step preset={preset} precision={p:?} step_ms_at_t{late}={:.1}",
                    (t2 - t1).as_secs_f64() * 1e3
                );
            }
            let env = vpt::agent_to_env(&a);
            st.set_prev_action(&env.binary_values(), env.camera);
        }
        println!(
            "edge_step preset={preset} precision={p:?} steps={steps} vision_ms={:.1} step_ms={:.1} step_ms_at_t1={:.1} tick_ms={:.1}{ep}",
            median(&mut tv.clone()),
            median(&mut ts.clone()),
            ts[0],
            median(&mut tt)
        );
        greedy.push(actions);
        models.push(model);

        // Raw ONNX Runtime on the same step graph: Session::run with freshly built inputs.
        let env = runtime::environment().unwrap();
        let mut sess = ort::session::Session::builder(&env)
            .unwrap()
            .with_intra_threads(2)
            .unwrap()
            .commit_from_file(dir.join("step.onnx"))
            .unwrap();
        let (np, h, m) = (cfg.num_patches(), cfg.hiddim(), cfg.maxlen());
        let mut raw = Vec::new();
        for _ in 0..steps.min(5) {
            let mut inputs: Vec<(String, ort::value::DynValue)> = vec![
                (
                    "obs_tokens".into(),
                    ort::value::Tensor::from_array(([1, np, h], vec![0.1f32; np * h]))
                        .unwrap()
                        .into_dyn(),
                ),
                (
                    "cross_tokens".into(),
                    ort::value::Tensor::from_array(([1, np, h], vec![0.1f32; np * h]))
                        .unwrap()
                        .into_dyn(),
                ),
                (
                    "obj_id".into(),
                    ort::value::Tensor::from_array(([1usize], vec![6i64]))
                        .unwrap()
                        .into_dyn(),
                ),
                (
                    "prev_buttons".into(),
                    ort::value::Tensor::from_array(([1usize, 19], vec![0i64; 19]))
                        .unwrap()
                        .into_dyn(),
                ),
                (
                    "prev_camera".into(),
                    ort::value::Tensor::from_array(([1usize, 2], vec![0f32; 2]))
                        .unwrap()
                        .into_dyn(),
                ),
            ];
            for i in 0..cfg.num_layers() {
                inputs.push((
                    format!("mem_k_{i}"),
                    ort::value::Tensor::from_array(([1, m, h], vec![0f32; m * h]))
                        .unwrap()
                        .into_dyn(),
                ));
                inputs.push((
                    format!("mem_v_{i}"),
                    ort::value::Tensor::from_array(([1, m, h], vec![0f32; m * h]))
                        .unwrap()
                        .into_dyn(),
                ));
                inputs.push((
                    format!("mem_valid_{i}"),
                    ort::value::Tensor::from_array(([1, m], vec![true; m]))
                        .unwrap()
                        .into_dyn(),
                ));
            }
            let t0 = Instant::now();
            let out = sess.run(inputs).unwrap();
            raw.push(t0.elapsed().as_secs_f64() * 1e3);
            drop(out);
        }
        println!("edge_step preset={preset} precision={p:?} raw_ort_step_ms={:.1} (Session::run, inputs built per call)", median(&mut raw));
    }
    let n = greedy[0].len();
    let same_b = greedy[0]
        .iter()
        .zip(&greedy[1])
        .filter(|(a, b)| a.buttons == b.buttons)
        .count();
    let same_c = greedy[0]
        .iter()
        .zip(&greedy[1])
        .filter(|(a, b)| a.camera == b.camera)
        .count();
    println!(
        "edge_step preset={preset} int8_vs_f32_greedy_agreement buttons={same_b}/{n} camera={same_c}/{n} (each run closed-loop on its own actions; frames identical)"
    );

    // The quality gate on real frames: half a walk through a generated world, half a drive
    // through the car's room, teacher-forced (`REAL_STEPS=0` skips it).
    let real: usize = std::env::var("REAL_STEPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200);
    if real > 0 {
        let clips = real_frames::gate_clips(s, real);
        let a = agreement::compare(&models[0], &models[1], &clips);
        println!(
            "edge_step preset={preset} int8_vs_f32_real_frames (sim {} + room {}, teacher-forced) {}{ep}",
            clips[0].frames.len(),
            clips[1].frames.len(),
            a.fields()
        );
    }
}
