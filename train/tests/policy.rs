//! Policy behaviour beyond the fixtures: stepping equals the whole-sequence run on random small
//! configs for lengths crossing the window, batches with per-element resets, checkpoints,
//! classifier-free guidance.

use export::model_config::{ModelConfig, ModelConfigFile, VitConfig};
use proptest::prelude::*;
use std::path::Path;
use tch::{nn, Device, Kind, Tensor};
use train::checkpoint::{self, fill_r2fix, CheckpointError, StateDict};
use train::model::{PolicyInput, PolicyOutput, PolicyState, Rocket2};

fn tiny(
    hiddim: usize,
    heads: usize,
    layers: usize,
    nv: usize,
    prev: bool,
    mem_len: usize,
) -> ModelConfig {
    let vit = |embed_dim, in_chans| VitConfig {
        embed_dim,
        depth: 1,
        num_heads: 2,
        mlp_dim: 2 * embed_dim,
        patch_size: 16,
        in_chans,
    };
    let file = ModelConfigFile {
        name: "tiny".into(),
        image_size: 32,
        hiddim,
        num_heads: heads,
        num_layers: layers,
        mem_len,
        timesteps: 4,
        use_prev_action: prev,
        num_view_tokens: nv,
        memoryless: false,
        view_backbone: vit(16, 3),
        mask_backbone: vit(8, 1),
    };
    ModelConfig::validate(file, Path::new("<test>")).unwrap()
}

struct Episode {
    image: Tensor,
    obj_id: Tensor,
    buttons: Tensor,
    camera: Tensor,
    goal: Tensor,
    mask: Tensor,
}

fn episode(cfg: &ModelConfig, b: i64, t: i64, seed: i64) -> Episode {
    tch::manual_seed(seed);
    let s = cfg.image_size() as i64;
    Episode {
        image: Tensor::randint(256, [b, t, s, s, 3], (Kind::Uint8, Device::Cpu)),
        obj_id: Tensor::randint_low(-1, 9, [b, t], (Kind::Int64, Device::Cpu)),
        buttons: Tensor::randint(2, [b, t, 19], (Kind::Int64, Device::Cpu)),
        camera: Tensor::randn([b, t, 2], (Kind::Float, Device::Cpu)) * 5.0,
        goal: Tensor::randint(256, [b, s, s, 3], (Kind::Uint8, Device::Cpu)),
        mask: Tensor::randint(2, [b, s, s], (Kind::Uint8, Device::Cpu)),
    }
}

impl Episode {
    /// The whole episode as the model's input.
    fn input(&self) -> PolicyInput<'_> {
        PolicyInput {
            image: &self.image,
            obj_id: &self.obj_id,
            prev_buttons: &self.buttons,
            prev_camera: &self.camera,
        }
    }

    /// The model's forward pass on step `i` alone (T = 1), carrying `state`.
    fn step(
        &self,
        model: &Rocket2,
        cross: &Tensor,
        state: &mut PolicyState,
        i: i64,
    ) -> PolicyOutput {
        let sl = |x: &Tensor| x.narrow(1, i, 1);
        let (im, o, bt, c) = (
            sl(&self.image),
            sl(&self.obj_id),
            sl(&self.buttons),
            sl(&self.camera),
        );
        let input = PolicyInput {
            image: &im,
            obj_id: &o,
            prev_buttons: &bt,
            prev_camera: &c,
        };
        model.forward(&input, cross, state)
    }
}

fn build(cfg: &ModelConfig) -> (nn::VarStore, Rocket2) {
    let vs = nn::VarStore::new(Device::Cpu);
    let model = Rocket2::new(&vs, cfg);
    fill_r2fix(&vs);
    (vs, model)
}

fn max_excess(a: &Tensor, b: &Tensor) -> f64 {
    ((a - b).abs() - (b.abs() * 1e-3 + 1e-4))
        .max()
        .double_value(&[])
}

/// Stepping with the cache equals the whole-sequence forward (every head, the final memory);
/// `Err` names the first step and head that differ.
fn stepping_matches_whole(
    h_heads: (usize, usize),
    layers: usize,
    nv: usize,
    prev: bool,
    mem_len: usize,
    len_frac: f64,
    seed: i64,
) -> Result<(), String> {
    let cfg = tiny(h_heads.0, h_heads.1, layers, nv, prev, mem_len);
    // Lengths from 1 to three times the window (in steps).
    let t = 1 + (len_frac * (3 * mem_len) as f64) as i64;
    let (_vs, model) = build(&cfg);
    let _g = tch::no_grad_guard();
    let ep = episode(&cfg, 2, t, seed);
    let cross = model.encode_goal(&ep.goal, &ep.mask);
    let input = ep.input();
    let mut s_full = PolicyState::initial(&cfg, 2, Device::Cpu);
    let full = model.forward(&input, &cross, &mut s_full);
    let mut s_step = PolicyState::initial(&cfg, 2, Device::Cpu);
    for i in 0..t {
        let sl = |x: &Tensor| x.narrow(1, i, 1);
        let step = ep.step(&model, &cross, &mut s_step, i);
        for (what, a, b) in [
            ("buttons", &step.buttons_logp, &full.buttons_logp),
            ("camera", &step.camera_logp, &full.camera_logp),
            ("value", &step.vpred, &full.vpred),
            ("aux", &step.aux_vis, &full.aux_vis),
        ] {
            if max_excess(a, &sl(b)) > 0.0 {
                return Err(format!("{what}, step {i}"));
            }
        }
    }
    for (a, b) in s_step.blocks.iter().zip(&s_full.blocks) {
        if (&a.k - &b.k).abs().max().double_value(&[]) > 1e-4 || !a.valid.equal(&b.valid) {
            return Err("final memory".into());
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn stepping_equals_the_whole_sequence_across_the_window(
        h_heads in prop_oneof![Just((16usize, 2usize)), Just((32, 4)), Just((24, 3))],
        layers in 1usize..=2, nv in 1usize..=3, prev in any::<bool>(), mem_len in 1usize..=3,
        len_frac in 0.0f64..1.0, seed in 0i64..1000,
    ) {
        let r = stepping_matches_whole(h_heads, layers, nv, prev, mem_len, len_frac, seed);
        prop_assert!(r.is_ok(), "{:?}", r);
    }
}

/// The case proptest once shrank a failure to (kept here because persistence is off, so a
/// regressions file would never be replayed): one block, one view token, no previous action,
/// a one-step window and a one-step episode.
#[test]
fn stepping_equals_the_whole_sequence_for_a_one_step_window_and_episode() {
    stepping_matches_whole((16, 2), 1, 1, false, 1, 0.0, 0).unwrap();
}

/// A memoryless model (`memoryless = true`) acts on each step alone: its whole-chunk forward
/// equals every step run from a fresh state, and carrying the state changes nothing. The
/// same weights with memory give other outputs after the first step (so the comparison can
/// fail).
#[test]
fn a_memoryless_model_acts_on_each_step_alone() {
    let with_memory = tiny(32, 4, 2, 2, false, 3);
    let mut cfg = with_memory.clone();
    cfg.file.memoryless = true;
    let (vs, model) = build(&cfg);
    let mut vs_mem = nn::VarStore::new(Device::Cpu);
    let model_mem = Rocket2::new(&vs_mem, &with_memory);
    vs_mem.copy(&vs).unwrap();
    let _g = tch::no_grad_guard();
    let t = 6;
    let ep = episode(&cfg, 2, t, 11);
    let cross = model.encode_goal(&ep.goal, &ep.mask);
    let input = ep.input();
    let whole = model.forward(
        &input,
        &cross,
        &mut PolicyState::initial(&cfg, 2, Device::Cpu),
    );
    let whole_mem = model_mem.forward(
        &input,
        &cross,
        &mut PolicyState::initial(&with_memory, 2, Device::Cpu),
    );
    let mut carried = PolicyState::initial(&cfg, 2, Device::Cpu);
    let mut parted = 0.0f64;
    for i in 0..t {
        let sl = |x: &Tensor| x.narrow(1, i, 1);
        let fresh = ep.step(
            &model,
            &cross,
            &mut PolicyState::initial(&cfg, 2, Device::Cpu),
            i,
        );
        let stepped = ep.step(&model, &cross, &mut carried, i);
        for (what, a, b, c) in [
            (
                "buttons",
                &fresh.buttons_logp,
                &whole.buttons_logp,
                &stepped.buttons_logp,
            ),
            (
                "camera",
                &fresh.camera_logp,
                &whole.camera_logp,
                &stepped.camera_logp,
            ),
            ("value", &fresh.vpred, &whole.vpred, &stepped.vpred),
        ] {
            assert!(
                max_excess(a, &sl(b)) <= 0.0,
                "{what}, step {i}: whole chunk"
            );
            assert!(max_excess(a, c) <= 0.0, "{what}, step {i}: carried state");
        }
        let d = (&fresh.buttons_logp - sl(&whole_mem.buttons_logp))
            .abs()
            .max()
            .double_value(&[]);
        if i == 0 {
            assert!(d < 1e-4, "step 0 has no memory either way: {d}");
        }
        parted = parted.max(d);
    }
    assert!(parted > 1e-3, "memory made no difference ({parted})");
}

#[test]
fn batch_elements_are_independent_and_reset_per_element() {
    let cfg = tiny(32, 4, 2, 2, true, 2);
    let (_vs, model) = build(&cfg);
    let _g = tch::no_grad_guard();
    let ep = episode(&cfg, 2, 6, 7);
    let cross = model.encode_goal(&ep.goal, &ep.mask);
    // Batch of two, element 1 is reset before step 3 (a new episode starts there).
    let mut state = PolicyState::initial(&cfg, 2, Device::Cpu);
    let mut batched = Vec::new();
    for i in 0..6 {
        if i == 3 {
            state.reset_where(&[false, true]);
        }
        batched.push(ep.step(&model, &cross, &mut state, i).buttons_logp);
    }
    // The same episodes run alone, batch 1.
    for e in 0..2i64 {
        let one = |x: &Tensor| x.narrow(0, e, 1);
        let cross1 = one(&cross);
        let mut s = PolicyState::initial(&cfg, 1, Device::Cpu);
        for i in 0..6 {
            if e == 1 && i == 3 {
                s = PolicyState::initial(&cfg, 1, Device::Cpu);
            }
            let sl = |x: &Tensor| one(x).narrow(1, i, 1);
            let (im, o, bt, c) = (
                sl(&ep.image),
                sl(&ep.obj_id),
                sl(&ep.buttons),
                sl(&ep.camera),
            );
            let out = model.forward(
                &PolicyInput {
                    image: &im,
                    obj_id: &o,
                    prev_buttons: &bt,
                    prev_camera: &c,
                },
                &cross1,
                &mut s,
            );
            assert!(
                max_excess(&batched[i as usize].narrow(0, e, 1), &out.buttons_logp) <= 0.0,
                "episode {e} step {i}"
            );
        }
    }
    // And the reset really changed element 1 (it is not a no-op).
    let mut s = PolicyState::initial(&cfg, 2, Device::Cpu);
    for i in 0..4 {
        let out = ep.step(&model, &cross, &mut s, i);
        if i == 3 {
            assert!(
                (out.buttons_logp.narrow(0, 1, 1) - batched[3].narrow(0, 1, 1))
                    .abs()
                    .max()
                    .double_value(&[])
                    > 1e-3
            );
        }
    }
}

#[test]
fn checkpoint_round_trip_with_and_without_prefix_and_config_inference() {
    let cfg = ModelConfig::preset("rocket2-window").unwrap();
    let (vs, _model) = build(&cfg);
    let dir = tempfile::tempdir().unwrap();
    let plain = dir.path().join("plain.safetensors");
    checkpoint::save(&vs, &plain).unwrap();
    // A Lightning-style file: every key under `mine_policy.`.
    let prefixed = dir.path().join("lightning.safetensors");
    let named: Vec<(String, Tensor)> = vs
        .variables()
        .into_iter()
        .map(|(k, t)| (format!("mine_policy.{k}"), t))
        .collect();
    Tensor::write_safetensors(&named, &prefixed).unwrap();
    // Infer the architecture from a different base: only backbones/image size come from it.
    let mut base = cfg.file.clone();
    base.hiddim = 64;
    base.num_heads = 2;
    base.num_layers = 1;
    base.num_view_tokens = 1;
    base.use_prev_action = false;
    base.mem_len = 9;
    let base = ModelConfig::validate(base, Path::new("<base>")).unwrap();
    for path in [&plain, &prefixed] {
        let sd = StateDict::read(path).unwrap();
        let inferred = checkpoint::infer_config(&base, &sd).unwrap();
        assert_eq!(
            (
                inferred.hiddim(),
                inferred.num_heads(),
                inferred.num_layers(),
                inferred.num_view_tokens(),
                inferred.use_prev_action(),
                inferred.maxlen()
            ),
            (256, 4, 2, 9, true, 33)
        );
        let mut vs2 = nn::VarStore::new(Device::Cpu);
        let _m2 = Rocket2::new(&vs2, &inferred);
        checkpoint::load_into(&mut vs2, &sd).unwrap();
        let a = vs.variables();
        for (k, t) in vs2.variables() {
            assert!(t.equal(&a[&k]), "{k} differs after the round trip");
        }
    }
}

#[test]
fn checkpoint_mismatch_names_every_missing_unexpected_and_misshaped_key() {
    let cfg = ModelConfig::preset("rocket2-window").unwrap();
    let (vs, _model) = build(&cfg);
    let mut vars: Vec<(String, Tensor)> = vs.variables().into_iter().collect();
    vars.retain(|(k, _)| k != "final_ln.bias"); // missing
    vars.push((
        "view_backbone.model.norm.weight".into(),
        Tensor::ones([768], (Kind::Float, Device::Cpu)),
    )); // unexpected
    for (k, t) in vars.iter_mut() {
        if k == "aux_vis_head.weight" {
            *t = Tensor::zeros([8, 256], (Kind::Float, Device::Cpu)); // wrong shape
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.safetensors");
    Tensor::write_safetensors(&vars, &path).unwrap();
    let sd = StateDict::read(&path).unwrap();
    let mut vs2 = nn::VarStore::new(Device::Cpu);
    let _m = Rocket2::new(&vs2, &cfg);
    let before = vs2.variables()["final_ln.weight"].copy();
    let err = checkpoint::load_into(&mut vs2, &sd).unwrap_err();
    let CheckpointError::Mismatch(m) = &err else {
        panic!("{err}")
    };
    assert_eq!(m.missing, vec!["final_ln.bias".to_string()]);
    assert_eq!(
        m.unexpected,
        vec!["view_backbone.model.norm.weight".to_string()]
    );
    assert_eq!(m.mis_shaped.len(), 1);
    assert_eq!(
        (
            m.mis_shaped[0].expected.clone(),
            m.mis_shaped[0].found.clone()
        ),
        (vec![7, 256], vec![8, 256])
    );
    let text = err.to_string();
    for needle in [
        "bad.safetensors",
        "final_ln.bias",
        "view_backbone.model.norm.weight",
        "aux_vis_head.weight",
        "[7, 256]",
        "[8, 256]",
    ] {
        assert!(text.contains(needle), "error text lacks {needle}:\n{text}");
    }
    assert!(
        vs2.variables()["final_ln.weight"].equal(&before),
        "nothing copied on mismatch"
    );
    // A file that is not safetensors at all names the path.
    std::fs::write(dir.path().join("junk.safetensors"), b"not a checkpoint").unwrap();
    let e = StateDict::read(dir.path().join("junk.safetensors"))
        .err()
        .expect("junk must not load")
        .to_string();
    assert!(e.contains("junk.safetensors"), "{e}");
}

#[test]
fn classifier_free_guidance_mixes_with_a_separate_memory() {
    let cfg = tiny(32, 4, 1, 2, true, 2);
    let (_vs, model) = build(&cfg);
    let _g = tch::no_grad_guard();
    let ep = episode(&cfg, 1, 3, 11);
    let cross = model.encode_goal(&ep.goal, &ep.mask);
    let uncond = model.unconditioned_goal(1);
    let input = ep.input();
    let (mut c, mut u) = (
        PolicyState::initial(&cfg, 1, Device::Cpu),
        PolicyState::initial(&cfg, 1, Device::Cpu),
    );
    let mixed = model.forward_cfg(&input, &cross, &uncond, 1.5, &mut c, &mut u);
    let cond = model.forward(
        &input,
        &cross,
        &mut PolicyState::initial(&cfg, 1, Device::Cpu),
    );
    let none = ep.obj_id.full_like(-1);
    let uinput = PolicyInput {
        obj_id: &none,
        ..input
    };
    let base = model.forward(
        &uinput,
        &uncond,
        &mut PolicyState::initial(&cfg, 1, Device::Cpu),
    );
    let want = &cond.buttons_logp * 2.5 - &base.buttons_logp * 1.5;
    assert!(max_excess(&mixed.buttons_logp, &want) <= 0.0);
    assert!(mixed.vpred.allclose(&cond.vpred, 0.0, 0.0, false));
    // The two memories evolved differently.
    assert!(
        (&c.blocks[0].k - &u.blocks[0].k)
            .abs()
            .max()
            .double_value(&[])
            > 1e-3
    );
}

#[test]
fn cpu_small_preset_trains_with_the_view_backbone_frozen() {
    let cfg = ModelConfig::preset("rocket2-cpu-small").unwrap();
    let (vs, model) = build(&cfg);
    Rocket2::freeze_view_backbone(&vs);
    let ep = episode(&cfg, 2, 3, 5);
    let cross = model.encode_goal(&ep.goal, &ep.mask);
    let input = ep.input();
    let out = model.forward(
        &input,
        &cross,
        &mut PolicyState::initial(&cfg, 2, Device::Cpu),
    );
    assert_eq!(out.buttons_logp.size(), vec![2, 3, 8641]);
    assert_eq!(out.camera_logp.size(), vec![2, 3, 121]);
    // Behaviour-cloning style loss on arbitrary targets; gradients reach everything but the view ViT.
    let loss = -out.buttons_logp.select(2, 288).mean(Kind::Float)
        - out.camera_logp.select(2, 60).mean(Kind::Float);
    loss.backward();
    let vars = vs.variables();
    assert!(
        !vars["view_backbone.model.blocks.0.attn.qkv.weight"]
            .grad()
            .defined(),
        "view backbone is frozen"
    );
    assert!(vars["mask_backbone.model.blocks.0.attn.qkv.weight"]
        .grad()
        .defined());
    assert!(
        vars["recurrent.blocks.0.r.orc_block.b_nd"]
            .grad()
            .abs()
            .sum(Kind::Float)
            .double_value(&[])
            > 0.0
    );
}

#[test]
fn resampled_patches_load_a_16_pixel_run_into_an_8_pixel_model() {
    let coarse = ModelConfig::preset("rocket2-tiny-96-nomem").unwrap();
    let fine = ModelConfig::preset("rocket2-tiny-96-p8-nomem").unwrap();
    let (vs, _m) = build(&coarse);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("coarse.safetensors");
    checkpoint::save(&vs, &path).unwrap();
    let mut sd = StateDict::read(&path).unwrap();
    let mut vs2 = nn::VarStore::new(Device::Cpu);
    let _m2 = Rocket2::new(&vs2, &fine);
    // Without resampling the two grids are refused by name.
    let err = checkpoint::load_into(&mut vs2, &sd)
        .unwrap_err()
        .to_string();
    assert!(err.contains("view_backbone.model.pos_embed"), "{err}");
    let done = checkpoint::resample_patches(&vs2, &mut sd).unwrap();
    let mut keys: Vec<&str> = done.iter().map(|r| r.key.as_str()).collect();
    keys.sort();
    assert_eq!(
        keys,
        [
            "mask_backbone.model.patch_embed.proj.weight",
            "mask_backbone.model.pos_embed",
            "view_backbone.model.patch_embed.proj.weight",
            "view_backbone.model.pos_embed",
        ]
    );
    checkpoint::load_into(&mut vs2, &sd).unwrap();
    let (a, b) = (vs.variables(), vs2.variables());
    // Every other weight comes over unchanged.
    for (k, t) in &b {
        if !keys.contains(&k.as_str()) {
            assert!(t.equal(&a[k]), "{k} changed");
        }
    }
    // The 8-pixel kernel on a patch gives the 16-pixel kernel's token on the same patch
    // magnified twice (nearest), exactly up to float rounding.
    let k16 = &a["view_backbone.model.patch_embed.proj.weight"];
    let k8 = &b["view_backbone.model.patch_embed.proj.weight"];
    let x8 = Tensor::rand([1, 3, 8, 8], (Kind::Float, Device::Cpu));
    let x16 = x8
        .repeat_interleave_self_int(2, 2, None)
        .repeat_interleave_self_int(2, 3, None);
    let t16 = x16.conv2d(k16, None::<Tensor>, [16, 16], [0, 0], [1, 1], 1);
    let t8 = x8.conv2d(k8, None::<Tensor>, [8, 8], [0, 0], [1, 1], 1);
    let err = (t16 - t8).abs().max().double_value(&[]);
    assert!(err < 1e-4, "token error {err}");
    // The position embedding keeps its cls row, and the grid is resized bilinearly with
    // align-corners off: a ramp along x (column j of the 6×6 grid holds j) reads
    // (x + 0.5) / 2 − 0.5 at column x of the 12×12 grid, clamped at the edges.
    assert_eq!(b["view_backbone.model.pos_embed"].size(), [1, 145, 96]);
    let mut ramp = StateDict::read(&path).unwrap();
    let cols = Tensor::arange(6, (Kind::Float, Device::Cpu))
        .view([1, 1, 6, 1])
        .expand([1, 6, 6, 96], true)
        .reshape([1, 36, 96]);
    let cls = Tensor::full([1, 1, 96], 7.0, (Kind::Float, Device::Cpu));
    ramp.tensors.insert(
        "view_backbone.model.pos_embed".into(),
        Tensor::cat(&[cls, cols], 1),
    );
    checkpoint::resample_patches(&vs2, &mut ramp).unwrap();
    let p = ramp.tensors["view_backbone.model.pos_embed"].shallow_clone();
    assert_eq!(p.double_value(&[0, 0, 5]), 7.0);
    for (row, col, want) in [
        (0, 5, 2.25),
        (7, 5, 2.25),
        (3, 0, 0.0),
        (3, 11, 5.0),
        (11, 6, 2.75),
    ] {
        let got = p.double_value(&[0, 1 + row * 12 + col, 40]);
        assert!(
            (got - want).abs() < 1e-5,
            "grid ({row}, {col}): {got}, expected {want}"
        );
    }
    // A kernel that is no integer multiple is refused, naming the key and both shapes.
    let mut bad = StateDict::read(&path).unwrap();
    bad.tensors.insert(
        "view_backbone.model.patch_embed.proj.weight".into(),
        Tensor::zeros([96, 3, 12, 12], (Kind::Float, Device::Cpu)),
    );
    let err = checkpoint::resample_patches(&vs2, &mut bad)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("view_backbone.model.patch_embed.proj.weight")
            && err.contains("[96, 3, 12, 12]")
            && err.contains("[96, 3, 8, 8]"),
        "{err}"
    );
}
