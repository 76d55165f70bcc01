//! The training model (tch) and the exported graphs (ONNX Runtime) run in lockstep, closed
//! loop (each step's greedy action is the next step's previous action), for more than twice
//! the memory window: log-probabilities agree within the fixture tolerance and the greedy
//! actions are identical at every step.

use export::graph::{Precision, Weights};
use export::model_config::ModelConfig;
use export::package::export_policy;
use export::vpt::{self, AgentAction};
use runtime::policy::EdgePolicy;
use train::checkpoint::fill_r2fix;
use train::model::{PolicyInput, PolicyState, Rocket2};
use train::tch::{nn, Device, Kind, Tensor};

fn lockstep(preset: &str, steps: usize) {
    let cfg = ModelConfig::preset(preset).unwrap();
    let window_steps = cfg.file.mem_len;
    assert!(steps >= 2 * window_steps, "run at least twice the window");
    let dir = tempfile::tempdir().unwrap();
    export_policy(
        &cfg,
        &Weights::r2fix(&cfg),
        Precision::F32,
        dir.path(),
        "r2fix",
    )
    .unwrap();
    let mut onnx = EdgePolicy::load(dir.path(), 2).unwrap();
    let vs = nn::VarStore::new(Device::Cpu);
    let model = Rocket2::new(&vs, &cfg);
    fill_r2fix(&vs);
    let _g = train::tch::no_grad_guard();

    let s = cfg.image_size();
    train::tch::manual_seed(42);
    let goal = Tensor::randint(256, [1, s as i64, s as i64, 3], (Kind::Uint8, Device::Cpu));
    let mask = (Tensor::rand([1, s as i64, s as i64], (Kind::Float, Device::Cpu)).gt(0.7))
        .to_kind(Kind::Uint8);
    let goal_v: Vec<u8> = Vec::try_from(goal.reshape([-1])).unwrap();
    let mask_v: Vec<u8> = Vec::try_from(mask.reshape([-1])).unwrap();
    let cross = model.encode_goal(&goal, &mask);
    onnx.begin_episode(&goal_v, &mask_v, 3).unwrap();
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

        onnx.set_prev_action(&buttons, camera);
        onnx.vision(&frame_v).unwrap();
        let o = onnx.step().unwrap();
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
