//! The training model (tch) and the exported graphs (ONNX Runtime) run in lockstep, closed
//! loop (each step's greedy action is the next step's previous action), for more than twice
//! the memory window: log-probabilities agree within the fixture tolerance and the greedy
//! actions are identical at every step.

use export::graph::{Precision, Weights};
use export::model_config::ModelConfig;
use export::package::export_policy;
use export::vpt::{self, AgentAction};
use runtime::policy::EdgeModel;
use train::checkpoint::fill_r2fix;
use train::model::{PolicyInput, PolicyState, Rocket2};
use train::tch::{nn, Device, Kind, Tensor};

/// The r2fix fixture weights twice: exported and loaded in ONNX Runtime, and in the tch model.
fn both_models(cfg: &ModelConfig) -> (tempfile::TempDir, EdgeModel, nn::VarStore, Rocket2) {
    let dir = tempfile::tempdir().unwrap();
    export_policy(
        cfg,
        &Weights::r2fix(cfg),
        Precision::F32,
        dir.path(),
        "r2fix",
    )
    .unwrap();
    let onnx = EdgeModel::load(dir.path(), 2).unwrap();
    let vs = nn::VarStore::new(Device::Cpu);
    let model = Rocket2::new(&vs, cfg);
    fill_r2fix(&vs);
    (dir, onnx, vs, model)
}

fn lockstep(preset: &str, steps: usize) {
    lockstep_with(ModelConfig::preset(preset).unwrap(), steps)
}

fn lockstep_with(cfg: ModelConfig, steps: usize) {
    let preset = cfg.file.name.clone();
    let window_steps = cfg.file.mem_len;
    assert!(steps >= 2 * window_steps, "run at least twice the window");
    let (_dir, onnx, _vs, model) = both_models(&cfg);
    let mut st = onnx.new_state().unwrap();
    let _g = train::tch::no_grad_guard();

    let s = cfg.image_size();
    train::tch::manual_seed(42);
    let goal = Tensor::randint(256, [1, s as i64, s as i64, 3], (Kind::Uint8, Device::Cpu));
    let mask = (Tensor::rand([1, s as i64, s as i64], (Kind::Float, Device::Cpu)).gt(0.7))
        .to_kind(Kind::Uint8);
    let goal_v: Vec<u8> = Vec::try_from(goal.reshape([-1])).unwrap();
    let mask_v: Vec<u8> = Vec::try_from(mask.reshape([-1])).unwrap();
    let cross = model.encode_goal(&goal, &mask);
    onnx.begin_episode(&mut st, &goal_v, &mask_v, 3).unwrap();
    let mut state = PolicyState::initial(&cfg, 1, Device::Cpu);
    let mut prev = vpt::EnvAction::noop();
    let mut distinct = std::collections::HashSet::new();
    for t in 0..steps {
        let frame = Tensor::randint(
            256,
            [1, 1, s as i64, s as i64, 3],
            (Kind::Uint8, Device::Cpu),
        );
        let frame_v: Vec<u8> = Vec::try_from(frame.reshape([-1])).unwrap();
        let buttons = prev.binary_values();
        let camera = prev.camera;
        let bt = Tensor::from_slice(&buttons).view([1, 1, 19]);
        let ct = Tensor::from_slice(&camera).view([1, 1, 2]);
        let obj = Tensor::from_slice(&[3i64]).view([1, 1]);
        let out = model.forward(
            &PolicyInput {
                image: &frame,
                obj_id: &obj,
                prev_buttons: &bt,
                prev_camera: &ct,
            },
            &cross,
            &mut state,
        );
        let tb: Vec<f32> = Vec::try_from(out.buttons_logp.reshape([-1])).unwrap();
        let tc: Vec<f32> = Vec::try_from(out.camera_logp.reshape([-1])).unwrap();

        st.set_prev_action(&buttons, camera);
        onnx.vision(&mut st, &frame_v).unwrap();
        let o = onnx.step(&mut st).unwrap();
        for (what, a, b) in [
            ("buttons", o.buttons_logp, &tb),
            ("camera", o.camera_logp, &tc),
        ] {
            for (x, y) in a.iter().zip(b.iter()) {
                assert!(
                    (x - y).abs() <= 1e-4 + 1e-3 * y.abs(),
                    "{preset} step {t} {what}: ort {x} vs tch {y}"
                );
            }
        }
        let a_ort = vpt::greedy(o.buttons_logp, o.camera_logp);
        let a_tch = vpt::greedy(&tb, &tc);
        assert_eq!(a_ort, a_tch, "{preset} step {t}: greedy actions differ");
        distinct.insert((a_ort.buttons, a_ort.camera));
        prev = vpt::agent_to_env(&AgentAction { ..a_ort });
    }
    eprintln!(
        "{preset}: {steps} steps in lockstep, {} distinct greedy actions",
        distinct.len()
    );
}

#[test]
fn tch_and_onnx_runtime_agree_for_twice_the_window_cpu_small() {
    lockstep("rocket2-cpu-small", 40);
}

#[test]
fn tch_and_onnx_runtime_agree_for_twice_the_window_rocket2_window() {
    lockstep("rocket2-window", 9);
}

/// A memoryless model (`memoryless = true`): tch masks the memory at every step, the runtime
/// invalidates it before every step; were either to keep it, the log-probabilities would
/// part after the first step.
#[test]
fn tch_and_onnx_runtime_agree_for_a_memoryless_model() {
    let mut cfg = ModelConfig::preset("rocket2-window").unwrap();
    cfg.file.memoryless = true;
    cfg.file.name = "rocket2-window-memoryless".into();
    lockstep_with(cfg, 9);
}

/// `edge-run --cfg-scale K` against the training model's classifier-free guidance: two
/// episode states on one set of ONNX sessions (the goal one and the unconditioned one, zero
/// goal and obj_id −1, sharing one vision pass) mixed with `vpt::cfg_mix`, against
/// `Rocket2::forward_cfg` with its two memories, closed loop, on the r2fix fixture weights.
#[test]
fn classifier_free_guidance_on_two_states_matches_the_tch_cfg() {
    let cfg = ModelConfig::preset("rocket2-cpu-small").unwrap();
    let k = 1.5f32;
    let steps = 2 * cfg.file.mem_len + 2;
    let (_dir, onnx, _vs, model) = both_models(&cfg);
    let (mut cond, mut uncond) = (onnx.new_state().unwrap(), onnx.new_state().unwrap());
    let _g = train::tch::no_grad_guard();

    let s = cfg.image_size() as i64;
    train::tch::manual_seed(7);
    let goal = Tensor::randint(256, [1, s, s, 3], (Kind::Uint8, Device::Cpu));
    let mask = (Tensor::rand([1, s, s], (Kind::Float, Device::Cpu)).gt(0.6)).to_kind(Kind::Uint8);
    let goal_v: Vec<u8> = Vec::try_from(goal.reshape([-1])).unwrap();
    let mask_v: Vec<u8> = Vec::try_from(mask.reshape([-1])).unwrap();
    let cross = model.encode_goal(&goal, &mask);
    let cross_u = model.unconditioned_goal(1);
    onnx.begin_episode(&mut cond, &goal_v, &mask_v, 2).unwrap();
    onnx.begin_unconditioned(&mut uncond).unwrap();
    // The unconditioned goal tokens agree before any step.
    let cu: Vec<f32> = Vec::try_from(cross_u.reshape([-1])).unwrap();
    for (x, y) in uncond.cross_tokens().iter().zip(&cu) {
        assert!(
            (x - y).abs() <= 1e-4 + 1e-3 * y.abs(),
            "uncond goal {x} vs {y}"
        );
    }
    let (mut tc_state, mut tu_state) = (
        PolicyState::initial(&cfg, 1, Device::Cpu),
        PolicyState::initial(&cfg, 1, Device::Cpu),
    );
    let mut mixed_b = vec![0f32; vpt::BUTTON_CLASSES];
    let mut mixed_c = vec![0f32; vpt::CAMERA_CLASSES];
    let mut prev = vpt::EnvAction::noop();
    let mut differs_from_cond = 0;
    for t in 0..steps {
        let frame = Tensor::randint(256, [1, 1, s, s, 3], (Kind::Uint8, Device::Cpu));
        let frame_v: Vec<u8> = Vec::try_from(frame.reshape([-1])).unwrap();
        let buttons = prev.binary_values();
        let bt = Tensor::from_slice(&buttons).view([1, 1, 19]);
        let ct = Tensor::from_slice(&prev.camera).view([1, 1, 2]);
        let obj = Tensor::from_slice(&[2i64]).view([1, 1]);
        let out = model.forward_cfg(
            &PolicyInput {
                image: &frame,
                obj_id: &obj,
                prev_buttons: &bt,
                prev_camera: &ct,
            },
            &cross,
            &cross_u,
            f64::from(k),
            &mut tc_state,
            &mut tu_state,
        );
        let tb: Vec<f32> = Vec::try_from(out.buttons_logp.reshape([-1])).unwrap();
        let tcam: Vec<f32> = Vec::try_from(out.camera_logp.reshape([-1])).unwrap();

        cond.set_prev_action(&buttons, prev.camera);
        uncond.set_prev_action(&buttons, prev.camera);
        onnx.vision(&mut cond, &frame_v).unwrap();
        uncond.copy_vision_from(&cond).unwrap();
        let c = onnx.step(&mut cond).unwrap();
        let (cb, cc) = (c.buttons_logp.to_vec(), c.camera_logp.to_vec());
        let u = onnx.step(&mut uncond).unwrap();
        vpt::cfg_mix(&cb, u.buttons_logp, k, &mut mixed_b);
        vpt::cfg_mix(&cc, u.camera_logp, k, &mut mixed_c);
        // Mixed log-probabilities are (1+k)·a − k·b: errors scale by up to 1 + 2k.
        for (what, a, b) in [("buttons", &mixed_b, &tb), ("camera", &mixed_c, &tcam)] {
            for (x, y) in a.iter().zip(b.iter()) {
                assert!(
                    (x - y).abs() <= 4.0 * (1e-4 + 1e-3 * y.abs()),
                    "cfg step {t} {what}: ort {x} vs tch {y}"
                );
            }
        }
        let a_ort = vpt::greedy(&mixed_b, &mixed_c);
        assert_eq!(
            a_ort,
            vpt::greedy(&tb, &tcam),
            "cfg step {t}: greedy actions differ"
        );
        if a_ort != vpt::greedy(&cb, &cc) {
            differs_from_cond += 1;
        }
        prev = vpt::agent_to_env(&a_ort);
    }
    eprintln!("cfg k={k}: {steps} steps in lockstep; guidance changed the greedy action at {differs_from_cond}");
}
