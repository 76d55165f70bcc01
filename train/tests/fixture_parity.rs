//! Parity with the reference Python implementation (`shared/fixtures`): every step's head
//! outputs in step-by-step, whole-sequence and chunked mode, intermediates, and the recurrent
//! state, within the fixture README's tolerances. Weights are rebuilt with rule `r2fix-v1`.

use export::model_config::ModelConfig;
use std::collections::HashMap;
use tch::{nn, Device, Kind, Tensor};
use train::checkpoint::fill_r2fix;
use train::model::{PolicyInput, PolicyOutput, PolicyState, Rocket2};

use export::fixtures::dir as fixtures_dir;

struct Fixture {
    name: &'static str,
    t: HashMap<String, Tensor>,
}

impl Fixture {
    fn load(name: &'static str) -> Self {
        let path = fixtures_dir().join(name).join("outputs.safetensors");
        let t =
            Tensor::read_safetensors(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        Self {
            name,
            t: t.into_iter().collect(),
        }
    }
    fn get(&self, k: &str) -> &Tensor {
        self.t
            .get(k)
            .unwrap_or_else(|| panic!("{}: no tensor {k}", self.name))
    }
}

/// Max of |a − b| − (atol + rtol·|b|); ≤ 0 means within tolerance.
fn check_close(what: &str, a: &Tensor, b: &Tensor, atol: f64, rtol: f64) {
    let a = a.to_kind(Kind::Double).reshape([-1]);
    let b = b.to_kind(Kind::Double).reshape([-1]);
    assert_eq!(a.size(), b.size(), "{what}: shapes differ");
    let excess = ((&a - &b).abs() - (b.abs() * rtol + atol))
        .max()
        .double_value(&[]);
    let maxdiff = (&a - &b).abs().max().double_value(&[]);
    assert!(
        excess <= 0.0,
        "{what}: max |a-b| = {maxdiff:.3e} exceeds {atol:e} + {rtol:e}|b|"
    );
}

fn check_heads(f: &Fixture, mode: &str, out: &PolicyOutput, model: &Rocket2) {
    let (atol, rtol) = (1e-4, 1e-3);
    check_close(
        &format!("{mode}.pi_buttons_logp"),
        &out.buttons_logp.squeeze_dim(0),
        f.get(&format!("{mode}.pi_buttons_logp")),
        atol,
        rtol,
    );
    check_close(
        &format!("{mode}.pi_camera_logp"),
        &out.camera_logp.squeeze_dim(0),
        f.get(&format!("{mode}.pi_camera_logp")),
        atol,
        rtol,
    );
    check_close(
        &format!("{mode}.vpred_raw"),
        &out.vpred.squeeze_dim(0),
        f.get(&format!("{mode}.vpred_raw")),
        atol,
        rtol,
    );
    check_close(
        &format!("{mode}.vpred_denorm"),
        &model.denormalize_value(&out.vpred).squeeze_dim(0),
        f.get(&format!("{mode}.vpred_denorm")),
        atol,
        rtol,
    );
    check_close(
        &format!("{mode}.aux_vis"),
        &out.aux_vis.squeeze_dim(0),
        f.get(&format!("{mode}.aux_vis")),
        atol,
        rtol,
    );
}

/// Per block: [sum K, sum K², sum V, sum V², #valid] in float64.
fn check_state_summary(what: &str, state: &PolicyState, want: &Tensor) {
    for (i, s) in state.blocks.iter().enumerate() {
        let k = s.k.to_kind(Kind::Double);
        let v = s.v.to_kind(Kind::Double);
        let w: Vec<f64> = Vec::<f64>::try_from(want.get(i as i64)).unwrap();
        let got = [
            k.sum(Kind::Double).double_value(&[]),
            k.square().sum(Kind::Double).double_value(&[]),
            v.sum(Kind::Double).double_value(&[]),
            v.square().sum(Kind::Double).double_value(&[]),
            s.valid
                .to_kind(Kind::Int64)
                .sum(Kind::Int64)
                .int64_value(&[]) as f64,
        ];
        for (j, name) in ["sum K", "sum K^2", "sum V", "sum V^2"].iter().enumerate() {
            let tol = if j % 2 == 0 { 1e-2 } else { 1e-5 * w[j].abs() };
            assert!(
                (got[j] - w[j]).abs() <= tol,
                "{what} block {i} {name}: {} vs {}",
                got[j],
                w[j]
            );
        }
        assert_eq!(got[4], w[4], "{what} block {i}: valid mask count");
    }
}

fn run_fixture(name: &'static str, preset: &str) {
    tch::set_num_threads(2);
    let f = Fixture::load(name);
    let cfg = ModelConfig::preset(preset).unwrap();
    let vs = nn::VarStore::new(Device::Cpu);
    let model = Rocket2::new(&vs, &cfg);
    fill_r2fix(&vs);
    let _guard = tch::no_grad_guard();

    let image = f.get("input.obs_image").unsqueeze(0); // (1, T, S, S, 3) u8
    let t_len = image.size()[1];
    let obj_id = f.get("input.obj_id").unsqueeze(0);
    let prev_buttons = f.get("input.prev_buttons").unsqueeze(0);
    let prev_camera = f.get("input.prev_camera").unsqueeze(0);
    let goal = f.get("input.goal_image").unsqueeze(0);
    let mask = f.get("input.goal_mask").unsqueeze(0);

    // Intermediates, to localise a failure.
    let (atol, rtol) = (1e-4, 1e-3);
    let g = 14;
    let goal_feat = model.view_features(&goal); // (1, N, 768)
    check_close(
        "inter.goal_backbone_feat",
        &goal_feat.transpose(1, 2).reshape([-1, g, g]),
        f.get("inter.goal_backbone_feat"),
        atol,
        rtol,
    );
    let obs0 = model.view_features(&image.select(1, 0));
    check_close(
        "inter.obs_backbone_feat_step0",
        &obs0.transpose(1, 2).reshape([-1, g, g]),
        f.get("inter.obs_backbone_feat_step0"),
        atol,
        rtol,
    );
    let cross = model.encode_goal(&goal, &mask);
    check_close(
        "inter.cross_tokens",
        &cross.squeeze_dim(0),
        f.get("inter.cross_tokens"),
        atol,
        rtol,
    );

    // Whole sequence.
    let input = PolicyInput {
        image: &image,
        obj_id: &obj_id,
        prev_buttons: &prev_buttons,
        prev_camera: &prev_camera,
    };
    let view = model.view_tokens(&image, &cross);
    check_close(
        "inter.view_tokens",
        &view.squeeze_dim(0),
        f.get("inter.view_tokens"),
        atol,
        rtol,
    );
    let tokens = model.step_tokens(&view, &input);
    check_close(
        "inter.recurrent_in",
        &tokens.squeeze_dim(0),
        f.get("inter.recurrent_in"),
        atol,
        rtol,
    );
    let mut state = PolicyState::initial(&cfg, 1, Device::Cpu);
    let full = model.forward(&input, &cross, &mut state);
    check_close(
        "inter.latent",
        &full.latent.squeeze_dim(0),
        f.get("inter.latent"),
        atol,
        rtol,
    );
    check_heads(&f, "full", &full, &model);
    check_state_summary("full", &state, f.get("full.state_summary"));

    // Step by step, the whole pipeline per step (the goal is encoded once).
    let mut state = PolicyState::initial(&cfg, 1, Device::Cpu);
    let mut outs = Vec::new();
    for t in 0..t_len {
        let sl = |x: &Tensor| x.narrow(1, t, 1);
        let (im, oid, pb, pc) = (sl(&image), sl(&obj_id), sl(&prev_buttons), sl(&prev_camera));
        let step = PolicyInput {
            image: &im,
            obj_id: &oid,
            prev_buttons: &pb,
            prev_camera: &pc,
        };
        outs.push(model.forward(&step, &cross, &mut state));
        if let Some(per_step) = f.t.get("step.state_summary_per_step") {
            check_state_summary(&format!("step {t}"), &state, &per_step.get(t));
        }
    }
    let cat =
        |g: fn(&PolicyOutput) -> &Tensor| Tensor::cat(&outs.iter().map(g).collect::<Vec<_>>(), 1);
    let step = PolicyOutput {
        buttons_logp: cat(|o| &o.buttons_logp),
        camera_logp: cat(|o| &o.camera_logp),
        vpred: cat(|o| &o.vpred),
        aux_vis: cat(|o| &o.aux_vis),
        latent: cat(|o| &o.latent),
    };
    check_close(
        "step.latent",
        &step.latent.squeeze_dim(0),
        f.get("step.latent"),
        atol,
        rtol,
    );
    check_heads(&f, "step", &step, &model);
    check_state_summary("step", &state, f.get("step.state_summary"));
    if let Some(k0) = f.t.get("step.state_block0_K") {
        check_close(
            "step.state_block0_K",
            &state.blocks[0].k.squeeze_dim(0),
            k0,
            1e-4,
            0.0,
        );
        check_close(
            "step.state_block0_V",
            &state.blocks[0].v.squeeze_dim(0),
            f.get("step.state_block0_V"),
            1e-4,
            0.0,
        );
        let m: Vec<bool> = Vec::<bool>::try_from(state.blocks[0].valid.squeeze_dim(0)).unwrap();
        let want: Vec<bool> = Vec::<bool>::try_from(f.get("step.state_block0_mask")).unwrap();
        assert_eq!(m, want, "block 0 mask");
    }

    // Chunked [3, 5, 4] (or what fits), reusing the step tokens.
    let chunks: Vec<i64> = if t_len == 12 {
        vec![3, 5, 4]
    } else {
        vec![2, 3, t_len - 5]
    };
    let mut state = PolicyState::initial(&cfg, 1, Device::Cpu);
    let mut start = 0;
    let mut outs = Vec::new();
    for c in chunks {
        outs.push(model.forward_tokens(&tokens.narrow(1, start, c), &mut state));
        start += c;
    }
    let chunked = PolicyOutput {
        buttons_logp: cat(|o| &o.buttons_logp),
        camera_logp: cat(|o| &o.camera_logp),
        vpred: cat(|o| &o.vpred),
        aux_vis: cat(|o| &o.aux_vis),
        latent: cat(|o| &o.latent),
    };
    if f.t.contains_key("chunked.pi_buttons_logp") {
        check_heads(&f, "chunked", &chunked, &model);
        check_state_summary("chunked", &state, f.get("chunked.state_summary"));
    }
}

#[test]
fn rocket2_window_matches_the_reference_in_every_mode() {
    run_fixture("rocket2-window", "rocket2-window");
}

#[test]
fn rocket2_1x_matches_the_reference_in_every_mode() {
    run_fixture("rocket2-1x", "rocket2-1x");
}

#[test]
fn varstore_names_and_shapes_equal_the_reference_keys() {
    for (fixture, preset) in [
        ("rocket2-1x", "rocket2-1x"),
        ("rocket2-window", "rocket2-window"),
    ] {
        let path = fixtures_dir().join(fixture).join("keys.json");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let want: Vec<(String, Vec<i64>)> = json["keys"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| {
                (
                    e["key"].as_str().unwrap().to_string(),
                    e["shape"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|d| d.as_i64().unwrap())
                        .collect(),
                )
            })
            .collect();
        let cfg = ModelConfig::preset(preset).unwrap();
        let vs = nn::VarStore::new(Device::Cpu);
        let _model = Rocket2::new(&vs, &cfg);
        let mut got: Vec<(String, Vec<i64>)> = vs
            .variables()
            .into_iter()
            .map(|(k, t)| (k, t.size()))
            .collect();
        got.sort();
        let mut want_sorted = want.clone();
        want_sorted.sort();
        assert_eq!(got, want_sorted, "{fixture}");
        // The config's spec lists the same keys in the reference state_dict order.
        let spec: Vec<(String, Vec<i64>)> = cfg
            .state_dict_spec()
            .into_iter()
            .map(|(k, s)| (k, s.into_iter().map(|d| d as i64).collect()))
            .collect();
        assert_eq!(spec, want, "{fixture}: state_dict order");
    }
}
