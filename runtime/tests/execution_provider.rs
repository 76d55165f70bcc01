//! `--ep cpu|cuda|tensorrt`: the provider switch of `edge-run` and `EdgeModel::load_on`.
//!
//! On a machine whose ONNX Runtime library lacks a provider (the CPU wheel of
//! scripts/setup.sh), asking for it is a clear error naming the flag, ONNX Runtime's provider
//! name and the library, never a silent fall-back to the CPU. Where the library has it (a GPU
//! machine with onnxruntime-gpu behind ORT_DYLIB_PATH), the same test loads the model on it
//! and checks that it acts as the CPU does on the same inputs.

use export::graph::{Precision, Weights};
use export::model_config::ModelConfig;
use export::package::export_policy;
use export::vpt;
use runtime::policy::{available_providers, EdgeModel, PolicyError, Provider};
use std::process::Command;

fn small_export(dir: &std::path::Path) -> ModelConfig {
    let cfg = ModelConfig::preset("rocket2-cpu-small").unwrap();
    export_policy(&cfg, &Weights::r2fix(&cfg), Precision::F32, dir, "r2fix").unwrap();
    cfg
}

/// Greedy actions and the button log-probabilities of 12 steps on fixed frames.
fn run(model: &EdgeModel, cfg: &ModelConfig) -> (Vec<vpt::AgentAction>, Vec<Vec<f32>>) {
    let s = cfg.image_size();
    let mut st = model.new_state().unwrap();
    let goal: Vec<u8> = (0..s * s * 3).map(|i| (i * 7 % 251) as u8).collect();
    let mask: Vec<u8> = (0..s * s).map(|i| u8::from(i % s > s / 3)).collect();
    model.begin_episode(&mut st, &goal, &mask, 2).unwrap();
    let (mut acts, mut logps) = (Vec::new(), Vec::new());
    for t in 0..12usize {
        let frame: Vec<u8> = (0..s * s * 3).map(|i| ((i + 31 * t) % 253) as u8).collect();
        model.vision(&mut st, &frame).unwrap();
        let out = model.step(&mut st).unwrap();
        let a = vpt::greedy(out.buttons_logp, out.camera_logp);
        logps.push(out.buttons_logp.to_vec());
        acts.push(a);
        let env = vpt::agent_to_env(&a);
        st.set_prev_action(&env.binary_values(), env.camera);
    }
    (acts, logps)
}

#[test]
fn providers_the_library_lacks_are_named_errors_and_present_ones_match_the_cpu() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small_export(dir.path());
    let available = available_providers().unwrap();
    assert!(
        available.iter().any(|p| p == "CPUExecutionProvider"),
        "every ONNX Runtime has the CPU provider: {available:?}"
    );
    let cpu = EdgeModel::load_on(dir.path(), 1, Provider::Cpu).unwrap();
    let (cpu_acts, cpu_logp) = run(&cpu, &cfg);
    let mut checked_on_device = 0;
    for p in [Provider::Cuda, Provider::TensorRt] {
        let needs_all = match p {
            Provider::TensorRt => vec!["TensorrtExecutionProvider", "CUDAExecutionProvider"],
            _ => vec!["CUDAExecutionProvider"],
        };
        let present = needs_all.iter().all(|n| available.iter().any(|a| a == n));
        match EdgeModel::load_on(dir.path(), 1, p) {
            Err(PolicyError::ProviderMissing { provider, .. }) if !present => {
                assert_eq!(provider, p);
                let msg = EdgeModel::load_on(dir.path(), 1, p)
                    .err()
                    .unwrap()
                    .to_string();
                assert!(msg.contains(&format!("--ep {p}")), "{msg}");
                assert!(msg.contains("ExecutionProvider"), "{msg}");
                assert!(
                    msg.contains("CPUExecutionProvider"),
                    "lists what there is: {msg}"
                );
                assert!(msg.contains("libonnxruntime"), "names the library: {msg}");
            }
            Ok(m) if present => {
                let (acts, logp) = run(&m, &cfg);
                assert_eq!(acts, cpu_acts, "--ep {p} acts as the CPU does");
                let worst = logp
                    .iter()
                    .flatten()
                    .zip(cpu_logp.iter().flatten())
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0f32, f32::max);
                assert!(worst < 1e-3, "--ep {p}: button log-prob error {worst}");
                checked_on_device += 1;
            }
            // A library that has the provider but a machine without the device: the error
            // must still say which flag failed.
            Err(e) if present => {
                let msg = e.to_string();
                assert!(msg.contains(&format!("--ep {p}")), "{msg}");
            }
            Err(e) => panic!("--ep {p}: unexpected error {e}"),
            Ok(_) => panic!("--ep {p} loaded though the library lacks it ({available:?})"),
        }
    }
    eprintln!("providers {available:?}; checked against the CPU on {checked_on_device}");
}

#[test]
fn edge_run_reports_a_missing_provider_and_rejects_unknown_ones() {
    let available = available_providers().unwrap();
    let bin = env!("CARGO_BIN_EXE_edge-run");
    let dir = tempfile::tempdir().unwrap();
    let bogus = Command::new(bin)
        .args([
            "--camera", "mock", "--goal", "g.png", "--model", "m", "--ep", "npu",
        ])
        .output()
        .unwrap();
    assert!(!bogus.status.success());
    let err = String::from_utf8_lossy(&bogus.stderr);
    assert!(
        err.contains("npu") && err.contains("cuda") && err.contains("tensorrt"),
        "{err}"
    );

    if available.iter().any(|a| a == "CUDAExecutionProvider") {
        return; // the flag's success path is the library test's job on such a machine
    }
    let cfg = small_export(dir.path());
    let s = cfg.image_size() as u32;
    let goal = dir.path().join("goal.png");
    image::RgbImage::from_pixel(s, s, image::Rgb([90, 140, 60]))
        .save(&goal)
        .unwrap();
    let out = Command::new(bin)
        .args(["--camera", "mock", "--goal"])
        .arg(&goal)
        .args(["--goal-box", "2,2,8,8", "--model"])
        .arg(dir.path())
        .args(["--ep", "cuda", "--max-steps", "2", "--no-deadline"])
        .output()
        .unwrap();
    assert!(!out.status.success(), "--ep cuda ran on a CPU-only library");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--ep cuda") && err.contains("CUDAExecutionProvider"),
        "{err}"
    );
}
