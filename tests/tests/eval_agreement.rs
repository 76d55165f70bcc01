//! The evaluation harness's two model paths see the same policy: a rocket2-tiny checkpoint
//! run greedily in tch and its export run through the runtime's `EdgeModel` (the graphs and
//! decoding `edge-run` uses) choose the same action at every step of real task episodes
//! (`TaskEnv` frames at 64×64, the task's goal view and mask, the previous action fed back).

use export::graph::{Precision, Weights};
use export::model_config::ModelConfig;
use export::package::export_policy;
use export::vpt;
use rocket_tasks::vpt::from_env;
use rocket_tasks::{synthesize, Difficulty, GoalRenderer, SynthConfig, TaskEnv};
use runtime::policy::EdgeModel;
use train::model::{PolicyInput, PolicyState, Rocket2};
use train::tch::{nn, Device, Kind, Tensor};
use voxel_sim::pixel_env::ObsConfig;

#[test]
fn greedy_tch_and_onnx_evaluation_agree_on_actions() {
    let cfg = ModelConfig::preset("rocket2-tiny").unwrap();
    let dir = tempfile::tempdir().unwrap();
    train::tch::manual_seed(11);
    let vs = nn::VarStore::new(Device::Cpu);
    let model = Rocket2::new(&vs, &cfg);
    let ckpt = dir.path().join("checkpoint.safetensors");
    train::checkpoint::save(&vs, &ckpt).unwrap();
    let onnx_dir = dir.path().join("onnx");
    export_policy(
        &cfg,
        &Weights::from_safetensors(&ckpt).unwrap(),
        Precision::F32,
        &onnx_dir,
        "test",
    )
    .unwrap();
    let onnx = EdgeModel::load(&onnx_dir, 1).unwrap();
    let mut st = onnx.new_state().unwrap();
    let _g = train::tch::no_grad_guard();

    let config = SynthConfig {
        seed: 9,
        difficulties: vec![Difficulty::Easy],
        time_limit: 60,
        ..SynthConfig::default()
    };
    let (tasks, _) = synthesize(&config, 3, 2, &()).unwrap();
    let mut env = TaskEnv::new(ObsConfig {
        width: 64,
        height: 64,
        ids: true,
    });
    let mut goals = GoalRenderer::new();
    let (mut steps, mut distinct) = (0, std::collections::HashSet::new());
    for task in &tasks {
        env.reset(task).unwrap();
        let g = goals.goal(task, 64, 64).unwrap();
        onnx.begin_episode(&mut st, &g.rgb, &g.mask, task.obj_id)
            .unwrap();
        let gi = Tensor::from_slice(&g.rgb).view([1, 64, 64, 3]);
        let gm = Tensor::from_slice(&g.mask).view([1, 64, 64]);
        let cross = model.encode_goal(&gi, &gm);
        let mut state = PolicyState::initial(&cfg, 1, Device::Cpu);
        let mut prev = vpt::EnvAction::noop();
        while !env.done() {
            let frame = env.obs().rgb.to_vec();
            let b = prev.binary_values();
            let out = model.forward(
                &PolicyInput {
                    image: &Tensor::from_slice(&frame).view([1, 1, 64, 64, 3]),
                    obj_id: &Tensor::from_slice(&[task.obj_id]).view([1, 1]),
                    prev_buttons: &Tensor::from_slice(&b).view([1, 1, 19]),
                    prev_camera: &Tensor::from_slice(&prev.camera).view([1, 1, 2]),
                },
                &cross,
                &mut state,
            );
            let tb: Vec<f32> =
                Vec::try_from(out.buttons_logp.to_kind(Kind::Float).reshape([-1])).unwrap();
            let tc: Vec<f32> =
                Vec::try_from(out.camera_logp.to_kind(Kind::Float).reshape([-1])).unwrap();
            st.set_prev_action(&b, prev.camera);
            onnx.vision(&mut st, &frame).unwrap();
            let o = onnx.step(&mut st).unwrap();
            let a_onnx = vpt::greedy(o.buttons_logp, o.camera_logp);
            let a_tch = vpt::greedy(&tb, &tc);
            assert_eq!(a_onnx, a_tch, "task {} step {}", task.id, steps);
            distinct.insert((a_tch.buttons, a_tch.camera));
            prev = vpt::agent_to_env(&a_tch);
            env.step(&from_env(&prev));
            steps += 1;
        }
    }
    eprintln!(
        "{steps} steps in agreement, {} distinct actions",
        distinct.len()
    );
    assert!(steps >= 3 * 30);
}
