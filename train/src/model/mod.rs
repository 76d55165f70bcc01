//! ROCKET-2 `CrossViewRocket`, layer for layer, in tch. Every parameter is created through
//! `nn::Path` so its VarStore name *is* the reference state-dict key
//! (`view_backbone.model.blocks.3.attn.qkv.weight`, `recurrent.blocks.0.r.orc_block.b_nd`, …).
//!
//! Data flow for one step t (B = batch, S = image size, g = S / 16, N = g², H = hiddim):
//! ```text
//!  obs u8 (B,S,S,3) ─ norm ─▶ view ViT ─▶ (B,N,768) ─ updim_obs ─▶ obs tokens (B,N,H) ─┐
//!  goal u8 + mask  ─ norm ─▶ view ViT ‖ mask ViT ─▶ (B,N,960) ─ updim_cross ─▶ (B,N,H) ─┤ (once per episode)
//!  view_cls_tokens (nv,H) ──────────────────────────────────────────────────────────────┴▶ resampler ▶ v0..v(nv-1)
//!  step tokens [v0 … v(nv-1), interaction[obj_id+1], prev-action embedding] (n tokens)
//!  ─▶ recurrent blocks (K/V memory, window maxlen tokens) ─▶ relu ▶ lastlayer ▶ final_ln
//!  ─▶ pi heads on token n−1 (log-softmax 8641 + 121), value on n−1, aux_vis on n−3
//! ```
//! The model is immutable (`&self`); the episode memory lives in [`PolicyState`].

pub mod recurrent;
pub mod resampler;
pub mod vit;

use export::model_config::{
    ModelConfig, AUX_VIS_DIM, BUTTON_CLASSES, CAMERA_CLASSES, INTERACTION_ROWS,
};
use recurrent::{BlockState, RecurrentBlock};
use resampler::Resampler;
use tch::nn::{self, Module};
use tch::{Device, Kind, Tensor};
use vit::Vit;

/// ImageNet mean/std (timm's data config of `vit_base_patch16_224.dino`), defined once in the
/// model contract: the exported graphs and the manifest use the same values.
pub use export::policy_onnx::{RGB_MEAN, RGB_STD};

/// Per-episode recurrent memory, one [`BlockState`] per block.
#[derive(Debug)]
pub struct PolicyState {
    pub blocks: Vec<BlockState>,
}

impl PolicyState {
    /// The reference `initial_state()`: zeros, nothing valid (float32).
    pub fn initial(cfg: &ModelConfig, batch: usize, device: Device) -> Self {
        Self::initial_kind(cfg, batch, device, Kind::Float)
    }

    /// As [`PolicyState::initial`] in another float kind (bf16 inference).
    pub fn initial_kind(cfg: &ModelConfig, batch: usize, device: Device, kind: Kind) -> Self {
        let (b, m, h) = (batch as i64, cfg.maxlen() as i64, cfg.hiddim() as i64);
        let blocks = (0..cfg.num_layers())
            .map(|_| BlockState::zeros(b, m, h, device, kind))
            .collect();
        Self { blocks }
    }

    /// Reset the batch elements whose flag is `true` (episode boundaries), keep the others.
    pub fn reset_where(&mut self, reset: &[bool]) {
        let device = self.blocks[0].k.device();
        let keep =
            Tensor::from_slice(&reset.iter().map(|&r| !r).collect::<Vec<_>>()).to_device(device);
        for s in &mut self.blocks {
            let kf = keep.to_kind(s.k.kind()).view([-1, 1, 1]);
            s.k = &s.k * &kf;
            s.v = &s.v * &kf;
            s.valid = s.valid.logical_and(&keep.view([-1, 1]));
        }
    }

    /// A deep copy (e.g. for classifier-free guidance's unconditioned memory).
    pub fn copy(&self) -> Self {
        Self {
            blocks: self
                .blocks
                .iter()
                .map(|s| BlockState {
                    k: s.k.copy(),
                    v: s.v.copy(),
                    valid: s.valid.copy(),
                })
                .collect(),
        }
    }
}

/// One chunk of T steps for a batch of B episodes.
#[derive(Debug)]
pub struct PolicyInput<'a> {
    /// (B, T, S, S, 3) u8 RGB agent view.
    pub image: &'a Tensor,
    /// (B, T) i64 interaction id (−1 = none).
    pub obj_id: &'a Tensor,
    /// (B, T, 19) i64 previous env buttons in BINARY_KEYS order (ignored without prev-action).
    pub prev_buttons: &'a Tensor,
    /// (B, T, 2) f32 previous env camera [pitch, yaw] in degrees.
    pub prev_camera: &'a Tensor,
}

/// Head outputs for every step of a chunk.
#[derive(Debug)]
pub struct PolicyOutput {
    /// (B, T, 8641) log-probabilities.
    pub buttons_logp: Tensor,
    /// (B, T, 121) log-probabilities.
    pub camera_logp: Tensor,
    /// (B, T) raw value (normalized space, what `forward()` returns).
    pub vpred: Tensor,
    /// (B, T, 7) raw [exist, point(2), bbox(4)].
    pub aux_vis: Tensor,
    /// (B, T, n, H) final latent of every token.
    pub latent: Tensor,
}

#[derive(Debug)]
struct ValueHead {
    linear: nn::Linear,
    running_mean: Tensor,
    running_mean_sq: Tensor,
    debiasing_term: Tensor,
}

impl ValueHead {
    /// `v · sqrt(var) + mean` with the debiased EWMA statistics (MineStudio `denormalize`).
    fn denormalize(&self, v: &Tensor) -> Tensor {
        let deb = self.debiasing_term.clamp_min(1e-5);
        let mean = &self.running_mean / &deb;
        let var = (&self.running_mean_sq / &deb - mean.square()).clamp_min(1e-2);
        v * var.sqrt() + mean
    }
}

/// PyTorch's default for a `Linear`/`Conv2d` weight: uniform ±1/√fan_in.
pub(crate) fn fan_in_uniform(fan_in: i64) -> nn::Init {
    let b = 1.0 / (fan_in as f64).sqrt();
    nn::Init::Uniform { lo: -b, up: b }
}

/// Learned tokens and position embeddings: N(0, 0.02), as timm draws `pos_embed`.
pub(crate) fn token_init() -> nn::Init {
    nn::Init::Randn {
        mean: 0.0,
        stdev: 0.02,
    }
}

/// The policy.
#[derive(Debug)]
pub struct Rocket2 {
    cfg: ModelConfig,
    view_backbone: Vit,
    mask_backbone: Vit,
    updim_obs: Tensor,
    updim_cross: Tensor,
    view_cls_tokens: Tensor,
    /// Used by the reference only with prev-action dropout (training); kept for the state dict.
    pub dropout_embedding: Tensor,
    view_resampler: Resampler,
    interaction: nn::Embedding,
    camera_layer: Option<nn::Linear>,
    binary_layers: Vec<nn::Embedding>,
    blocks: Vec<RecurrentBlock>,
    lastlayer_norm: nn::LayerNorm,
    lastlayer: nn::Linear,
    final_ln: nn::LayerNorm,
    pi_buttons: nn::Linear,
    pi_camera: nn::Linear,
    value: ValueHead,
    aux_vis_head: nn::Linear,
    device: Device,
}

impl Rocket2 {
    /// Build under the root of `vs` (names = reference keys, no prefix).
    pub fn new(vs: &nn::VarStore, cfg: &ModelConfig) -> Self {
        let p = vs.root();
        let c = &cfg.file;
        let h = c.hiddim as i64;
        let nv = c.num_view_tokens as i64;
        let np = cfg.num_patches();
        let ln = |p: nn::Path| {
            nn::layer_norm(
                p,
                vec![h],
                nn::LayerNormConfig {
                    eps: 1e-5,
                    ..Default::default()
                },
            )
        };
        let lin =
            |p: nn::Path, i: usize, o: usize| nn::linear(p, i as i64, o as i64, Default::default());
        let nobias = nn::LinearConfig {
            bias: false,
            ..Default::default()
        };
        let vd = c.view_backbone.embed_dim as i64;
        let md = c.mask_backbone.embed_dim as i64;
        let emb = |p: nn::Path, n: usize| nn::embedding(p, n as i64, h, Default::default());
        let (camera_layer, binary_layers) = if c.use_prev_action {
            let a = &p / "action_embedding_layer";
            (
                Some(nn::linear(&a / "camera_layer", 2, h, Default::default())),
                export::vpt::BINARY_KEYS
                    .iter()
                    .map(|k| {
                        emb(
                            &a / "binary_layers" / format!("act_{}", k.module_suffix()),
                            2,
                        )
                    })
                    .collect(),
            )
        } else {
            (None, Vec::new())
        };
        let vh = &p / "value_head";
        let norm = &vh / "normalizer";
        Self {
            view_backbone: Vit::new(&p / "view_backbone", &c.view_backbone, np),
            mask_backbone: Vit::new(&p / "mask_backbone", &c.mask_backbone, np),
            // PyTorch's defaults for a fresh model (a checkpoint overwrites them): a 1×1
            // `Conv2d` is uniform ±1/√fan_in. These must not start at zero: a zero token
            // projection in front of the resampler's attention passes no gradient at all.
            updim_obs: (&p / "updim_obs").var("weight", &[h, vd, 1, 1], fan_in_uniform(vd)),
            updim_cross: (&p / "updim_cross").var(
                "weight",
                &[h, vd + md, 1, 1],
                fan_in_uniform(vd + md),
            ),
            view_cls_tokens: p.var("view_cls_tokens", &[1, nv, h], token_init()),
            dropout_embedding: p.zeros("dropout_embedding", &[1, 1, h]),
            view_resampler: Resampler::new(
                &p / "view_resampler",
                c.hiddim,
                c.num_heads,
                cfg.resampler_ffn(),
                c.num_layers,
            ),
            interaction: emb(&p / "interaction", INTERACTION_ROWS),
            camera_layer,
            binary_layers,
            blocks: (0..c.num_layers)
                .map(|i| {
                    RecurrentBlock::new(
                        &p / "recurrent" / "blocks" / i,
                        c.hiddim,
                        c.num_heads,
                        cfg.maxlen(),
                        cfg.recurrent_mlp(),
                    )
                })
                .collect(),
            lastlayer_norm: ln(&p / "lastlayer" / "norm"),
            lastlayer: nn::linear(&p / "lastlayer" / "layer", h, h, nobias),
            final_ln: ln(&p / "final_ln"),
            pi_buttons: lin(
                &p / "pi_head" / "buttons" / "linear_layer",
                c.hiddim,
                BUTTON_CLASSES,
            ),
            pi_camera: lin(
                &p / "pi_head" / "camera" / "linear_layer",
                c.hiddim,
                CAMERA_CLASSES,
            ),
            value: ValueHead {
                linear: lin(&vh / "linear", c.hiddim, 1),
                running_mean: norm.zeros_no_train("running_mean", &[1]),
                running_mean_sq: norm.zeros_no_train("running_mean_sq", &[1]),
                debiasing_term: norm.zeros_no_train("debiasing_term", &[]),
            },
            aux_vis_head: lin(&p / "aux_vis_head", c.hiddim, AUX_VIS_DIM),
            cfg: cfg.clone(),
            device: vs.device(),
        }
    }

    pub fn config(&self) -> &ModelConfig {
        &self.cfg
    }

    /// The reference trains with the DINO view backbone frozen: no gradients flow into
    /// `view_backbone.*` (an optimizer must also leave those variables out).
    pub fn freeze_view_backbone(vs: &nn::VarStore) {
        for (name, t) in vs.variables() {
            if name.starts_with("view_backbone.") {
                let _ = t.set_requires_grad(false);
            }
        }
    }

    pub fn device(&self) -> Device {
        self.device
    }

    /// Float kind of the parameters (f32, or bf16 after `VarStore::bfloat16`).
    pub fn kind(&self) -> Kind {
        self.view_cls_tokens.kind()
    }

    /// u8 (…, S, S, 3) RGB → float (…·, 3, S, S) normalized with ImageNet mean/std.
    fn preprocess_rgb(&self, img: &Tensor) -> Tensor {
        let s = self.cfg.image_size() as i64;
        let x = img
            .to_device(self.device)
            .to_kind(Kind::Float)
            .view([-1, s, s, 3])
            .permute([0, 3, 1, 2])
            / 255.0;
        let mean = Tensor::from_slice(&RGB_MEAN)
            .to_kind(Kind::Float)
            .to_device(self.device)
            .view([1, 3, 1, 1]);
        let std = Tensor::from_slice(&RGB_STD)
            .to_kind(Kind::Float)
            .to_device(self.device)
            .view([1, 3, 1, 1]);
        ((x - mean) / std).to_kind(self.kind())
    }

    /// 1×1 conv without bias on token features: (B, N, Cin) → (B, N, H).
    fn updim(w: &Tensor, x: &Tensor) -> Tensor {
        x.matmul(&w.flatten(1, 3).transpose(0, 1))
    }

    /// Goal encoding, once per episode: goal image u8 (B, S, S, 3) and mask 0/1 (B, S, S) →
    /// cross tokens (B, N, H). The mask enters as one raw channel (no normalization).
    pub fn encode_goal(&self, goal_image: &Tensor, goal_mask: &Tensor) -> Tensor {
        let s = self.cfg.image_size() as i64;
        let g = self.view_backbone.forward(&self.preprocess_rgb(goal_image));
        let m = goal_mask
            .to_device(self.device)
            .to_kind(self.kind())
            .view([-1, 1, s, s]);
        let mf = self.mask_backbone.forward(&m);
        Self::updim(&self.updim_cross, &Tensor::cat(&[g, mf], 2))
    }

    /// View-backbone features of frames (…, S, S, 3) → (B·T, N, 768) (the fixture's
    /// `inter.obs_backbone_feat_*`, token-major).
    pub fn view_features(&self, image: &Tensor) -> Tensor {
        self.view_backbone.forward(&self.preprocess_rgb(image))
    }

    /// Frames (B, T, S, S, 3) and cross tokens (B, N, H), or per step (B, T, N, H) when the
    /// chunk spans episodes with different goals → view tokens (B, T, nv, H).
    pub fn view_tokens(&self, image: &Tensor, cross: &Tensor) -> Tensor {
        self.view_tokens_and_patches(image, cross).0
    }

    /// As [`Rocket2::view_tokens`], also returning the resampler's output at the frame's
    /// patch positions, (B, T, N, H) in the view ViT's row-major patch order: each patch's
    /// token after it has attended to the goal's cross tokens. Training-only aux heads read
    /// them (`il --patch-weight`); the policy itself uses only the view tokens.
    pub fn view_tokens_and_patches(&self, image: &Tensor, cross: &Tensor) -> (Tensor, Tensor) {
        let (view, patches, _) = self.view_tokens_patches_features(image, cross);
        (view, patches)
    }

    /// As [`Rocket2::view_tokens_and_patches`], also returning the view ViT's own patch
    /// features of the frames, (B·T, N, D) ([`Rocket2::view_features`]): what the
    /// training-only scene head (`il --scene-weight`) reads.
    pub fn view_tokens_patches_features(
        &self,
        image: &Tensor,
        cross: &Tensor,
    ) -> (Tensor, Tensor, Tensor) {
        let (b, t) = (image.size()[0], image.size()[1]);
        let nv = self.cfg.num_view_tokens() as i64;
        let h = self.cfg.hiddim() as i64;
        let feats = self.view_features(image); // (B·T, N, D)
        let obs = Self::updim(&self.updim_obs, &feats); // (B·T, N, H)
        let n = obs.size()[1];
        let cross = if cross.dim() == 4 {
            cross.reshape([b * t, n, h])
        } else {
            cross
                .unsqueeze(1)
                .expand([b, t, n, h], false)
                .reshape([b * t, n, h])
        };
        let cls = self.view_cls_tokens.expand([b * t, nv, h], false);
        let seq = Tensor::cat(&[cls, obs, cross], 1);
        let out = self.view_resampler.forward(&seq);
        (
            out.narrow(1, 0, nv).view([b, t, nv, h]),
            out.narrow(1, nv, n).view([b, t, n, h]),
            feats,
        )
    }

    /// Previous-action embedding: (B, T, 19) i64 buttons, (B, T, 2) f32 camera → (B, T, H).
    pub fn prev_action_tokens(&self, buttons: &Tensor, camera: &Tensor) -> Option<Tensor> {
        let cam = self.camera_layer.as_ref()?;
        let buttons = buttons.to_device(self.device);
        let mut act = cam.forward(&camera.to_device(self.device).to_kind(self.kind()));
        for (k, table) in self.binary_layers.iter().enumerate() {
            act += table.forward(&buttons.select(2, k as i64));
        }
        Some(act)
    }

    /// Step tokens (B, T, n, H): `[view tokens | interaction | prev action]`.
    pub fn step_tokens(&self, view_tokens: &Tensor, input: &PolicyInput) -> Tensor {
        let cond = self
            .interaction
            .forward(&(input.obj_id.to_device(self.device) + 1))
            .unsqueeze(2);
        let mut parts = vec![view_tokens.shallow_clone(), cond];
        if let Some(act) = self.prev_action_tokens(input.prev_buttons, input.prev_camera) {
            parts.push(act.unsqueeze(2));
        }
        Tensor::cat(&parts, 2)
    }

    /// The recurrent stack and the heads on step tokens (B, T, n, H).
    pub fn forward_tokens(&self, tokens: &Tensor, state: &mut PolicyState) -> PolicyOutput {
        self.forward_tokens_seg(tokens, state, None)
    }

    /// As [`Rocket2::forward_tokens`], with `first` (B, T) bool marking the steps that start
    /// an episode inside the chunk (see [`RecurrentBlock::forward_seg`]).
    pub fn forward_tokens_seg(
        &self,
        tokens: &Tensor,
        state: &mut PolicyState,
        first: Option<&Tensor>,
    ) -> PolicyOutput {
        let (b, t, n, h) = tokens.size4().unwrap();
        let mut x = tokens.reshape([b, t * n, h]); // time-major token order

        // A memoryless model: every step starts an episode of its own.
        let every_step;
        let first = if self.cfg.file.memoryless {
            every_step = Tensor::ones([b, t], (Kind::Bool, self.device));
            Some(&every_step)
        } else {
            first
        };
        let seg = first.map(|f| {
            f.to_device(self.device)
                .to_kind(Kind::Int64)
                .cumsum(1, Kind::Int64)
                .unsqueeze(2)
                .expand([b, t, n], false)
                .reshape([b, t * n])
        });
        for (blk, s) in self.blocks.iter().zip(state.blocks.iter_mut()) {
            x = blk.forward_seg(&x, s, seg.as_ref());
        }
        let z = self
            .lastlayer
            .forward(&self.lastlayer_norm.forward(&x.relu()))
            .relu();
        let z = self.final_ln.forward(&z).view([b, t, n, h]);
        let pi = z.select(2, self.cfg.pi_token() as i64);
        let aux = z.select(2, self.cfg.aux_token() as i64);
        PolicyOutput {
            buttons_logp: self.pi_buttons.forward(&pi).log_softmax(-1, Kind::Float),
            camera_logp: self.pi_camera.forward(&pi).log_softmax(-1, Kind::Float),
            vpred: self.value.linear.forward(&pi).squeeze_dim(-1),
            aux_vis: self.aux_vis_head.forward(&aux),
            latent: z,
        }
    }

    /// Whole-chunk forward: T steps at once, memory threaded through `state`.
    pub fn forward(
        &self,
        input: &PolicyInput,
        cross: &Tensor,
        state: &mut PolicyState,
    ) -> PolicyOutput {
        let view = self.view_tokens(input.image, cross);
        self.forward_tokens(&self.step_tokens(&view, input), state)
    }

    /// As [`Rocket2::forward`], also returning the resampler's patch tokens and the view
    /// ViT's patch features of [`Rocket2::view_tokens_patches_features`].
    pub fn forward_with_patches(
        &self,
        input: &PolicyInput,
        cross: &Tensor,
        state: &mut PolicyState,
    ) -> (PolicyOutput, Tensor, Tensor) {
        let (view, patches, feats) = self.view_tokens_patches_features(input.image, cross);
        (
            self.forward_tokens(&self.step_tokens(&view, input), state),
            patches,
            feats,
        )
    }

    /// A chunk that may span episodes: per-step cross tokens (B, T, N, H) and `first`
    /// (B, T) bool. Equal to stepping through it one step at a time with the memory reset
    /// at every `first` step (tested in `tests/rl.rs`).
    pub fn forward_episodes(
        &self,
        input: &PolicyInput,
        cross_steps: &Tensor,
        first: &Tensor,
        state: &mut PolicyState,
    ) -> PolicyOutput {
        let view = self.view_tokens(input.image, cross_steps);
        self.forward_tokens_seg(&self.step_tokens(&view, input), state, Some(first))
    }

    /// The goal of the unconditioned pass of classifier-free guidance (the reference's
    /// `cfg_wrapper.py`): zero goal image and mask → cross tokens (B, N, H).
    pub fn unconditioned_goal(&self, batch: usize) -> Tensor {
        let s = self.cfg.image_size() as i64;
        let b = batch as i64;
        let img = Tensor::zeros([b, s, s, 3], (Kind::Uint8, self.device));
        let mask = Tensor::zeros([b, s, s], (Kind::Uint8, self.device));
        self.encode_goal(&img, &mask)
    }

    /// Classifier-free guidance: a conditioned pass with `cond_state` and an unconditioned one
    /// (zero goal, obj_id −1) with its own memory `uncond_state`; the log-probabilities are
    /// mixed as `(1+k)·cond − k·uncond` (not re-normalized, like the reference); value and aux
    /// come from the conditioned pass.
    pub fn forward_cfg(
        &self,
        input: &PolicyInput,
        cross: &Tensor,
        cross_uncond: &Tensor,
        k: f64,
        cond_state: &mut PolicyState,
        uncond_state: &mut PolicyState,
    ) -> PolicyOutput {
        let view = self.view_tokens(input.image, cross);
        let cond = self.forward_tokens(&self.step_tokens(&view, input), cond_state);
        let none = input.obj_id.full_like(-1);
        let uinput = PolicyInput {
            obj_id: &none,
            ..*input
        };
        let uview = self.view_tokens(input.image, cross_uncond);
        let uncond = self.forward_tokens(&self.step_tokens(&uview, &uinput), uncond_state);
        PolicyOutput {
            buttons_logp: &cond.buttons_logp * (1.0 + k) - &uncond.buttons_logp * k,
            camera_logp: &cond.camera_logp * (1.0 + k) - &uncond.camera_logp * k,
            ..cond
        }
    }

    /// `value_head.denormalize`.
    pub fn denormalize_value(&self, v: &Tensor) -> Tensor {
        self.value.denormalize(v)
    }
}
