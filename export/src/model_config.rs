//! Typed configuration of the ROCKET-2 `CrossViewRocket` policy, shared by training (`train`),
//! export and the runtime. The TOML files in `configs/models/` deserialize into
//! [`ModelConfigFile`] (fields = file keys) and are validated once into [`ModelConfig`].
//!
//! Derived sizes follow the reference code (see `shared/fixtures/*/README.md` §2):
//! tokens per step `n = num_view_tokens + 1 (+1 with the previous-action token)`, attention
//! window `maxlen = mem_len · n` tokens, recurrent head dim `hiddim / num_heads`, resampler
//! FFN `2 · hiddim`, recurrent MLP `4 · hiddim`, `timesteps` has no numerical effect.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Number of rows of `interaction.weight`: obj_id −1 ("none") … 8.
pub const INTERACTION_ROWS: usize = 10;
pub use crate::vpt::{BUTTON_CLASSES, CAMERA_CLASSES};
/// Size of the auxiliary visibility head: [exist, point(2), bbox(4)].
pub const AUX_VIS_DIM: usize = 7;
/// Number of relative-position basis functions per head (`b_nd` rows).
pub const REL_BIAS_BASIS: usize = 10;

/// A timm VisionTransformer as the reference instantiates it (`features_only`, last block).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VitConfig {
    pub embed_dim: usize,
    pub depth: usize,
    pub num_heads: usize,
    pub mlp_dim: usize,
    pub patch_size: usize,
    pub in_chans: usize,
}

/// The file format of `configs/models/*.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfigFile {
    pub name: String,
    /// Input resolution (square); the reference uses 224.
    pub image_size: usize,
    pub hiddim: usize,
    pub num_heads: usize,
    pub num_layers: usize,
    /// Memory length in steps: the attention window is `mem_len · tokens_per_step` tokens.
    pub mem_len: usize,
    /// Training chunk length in steps (metadata only; no numerical effect).
    pub timesteps: usize,
    pub use_prev_action: bool,
    pub num_view_tokens: usize,
    /// No memory across steps: every step is an episode start of its own, so the policy acts
    /// on the current frame and the goal alone. `Rocket2` masks the memory at every step and
    /// `EdgeModel::step` invalidates it before every step, so the two agree. A remedy for
    /// the copycat failure of behaviour cloning from observation histories (the frames before
    /// the current one give away the expert's last action); docs/TRAINING.md §3 (run 12).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub memoryless: bool,
    pub view_backbone: VitConfig,
    pub mask_backbone: VitConfig,
}

/// A validated model configuration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelConfig {
    pub file: ModelConfigFile,
}

/// Why a model config was refused.
#[derive(Debug, thiserror::Error)]
pub enum ModelConfigError {
    // The io error is the `source`, printed by the error chain; not repeated here.
    #[error("reading model config {path}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("parsing model config {path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("model config {path}: `{key}` is {got}, expected {expected}")]
    Invalid {
        path: PathBuf,
        key: String,
        expected: String,
        got: String,
    },
    #[error("unknown model preset `{0}`; presets: {1}")]
    UnknownPreset(String, String),
    #[error("weights {path}: cannot infer the architecture: {message}")]
    Infer { path: PathBuf, message: String },
}

/// Presets shipped in `configs/models/`, embedded.
pub const PRESETS: &[(&str, &str)] = &[
    (
        "rocket2-1x",
        include_str!("../../configs/models/rocket2-1x.toml"),
    ),
    (
        "rocket2-1.5x",
        include_str!("../../configs/models/rocket2-1.5x.toml"),
    ),
    (
        "rocket2-window",
        include_str!("../../configs/models/rocket2-window.toml"),
    ),
    (
        "rocket2-cpu-small",
        include_str!("../../configs/models/rocket2-cpu-small.toml"),
    ),
    (
        "rocket2-tiny",
        include_str!("../../configs/models/rocket2-tiny.toml"),
    ),
    (
        "rocket2-tiny-p8",
        include_str!("../../configs/models/rocket2-tiny-p8.toml"),
    ),
    (
        "rocket2-tiny-96",
        include_str!("../../configs/models/rocket2-tiny-96.toml"),
    ),
    (
        "rocket2-tiny-96-nomem",
        include_str!("../../configs/models/rocket2-tiny-96-nomem.toml"),
    ),
    (
        "rocket2-tiny-96-p8-nomem",
        include_str!("../../configs/models/rocket2-tiny-96-p8-nomem.toml"),
    ),
];

impl ModelConfig {
    /// A named preset (`rocket2-1x`, `rocket2-1.5x`, `rocket2-window`, `rocket2-cpu-small`,
    /// `rocket2-tiny`, `rocket2-tiny-p8`, `rocket2-tiny-96`, `rocket2-tiny-96-nomem`,
    /// `rocket2-tiny-96-p8-nomem`).
    pub fn preset(name: &str) -> Result<Self, ModelConfigError> {
        let (_, text) = PRESETS.iter().find(|(n, _)| *n == name).ok_or_else(|| {
            ModelConfigError::UnknownPreset(
                name.into(),
                PRESETS
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", "),
            )
        })?;
        Self::from_toml_str(text, Path::new(&format!("configs/models/{name}.toml")))
    }

    /// A preset name or a path to a TOML file. A bare name that is neither (no `/`, no
    /// `.toml`, no such file) is an unknown preset, and the error lists the presets.
    pub fn preset_or_file(spec: &str) -> Result<Self, ModelConfigError> {
        let looks_like_a_path = spec.contains('/') || spec.ends_with(".toml");
        if PRESETS.iter().any(|(n, _)| *n == spec)
            || (!looks_like_a_path && !Path::new(spec).exists())
        {
            Self::preset(spec)
        } else {
            Self::from_file(spec)
        }
    }

    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ModelConfigError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ModelConfigError::Read {
            path: path.into(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self, ModelConfigError> {
        let file: ModelConfigFile = toml::from_str(text).map_err(|e| ModelConfigError::Parse {
            path: origin.into(),
            message: e.to_string(),
        })?;
        Self::validate(file, origin)
    }

    /// Validate a config built in code.
    pub fn validate(file: ModelConfigFile, origin: &Path) -> Result<Self, ModelConfigError> {
        let bad = |key: &str, expected: &str, got: String| ModelConfigError::Invalid {
            path: origin.into(),
            key: key.into(),
            expected: expected.into(),
            got,
        };
        for (key, v) in [
            ("image_size", file.image_size),
            ("hiddim", file.hiddim),
            ("num_heads", file.num_heads),
            ("num_layers", file.num_layers),
            ("mem_len", file.mem_len),
            ("timesteps", file.timesteps),
            ("num_view_tokens", file.num_view_tokens),
        ] {
            if v == 0 {
                return Err(bad(key, "> 0", v.to_string()));
            }
        }
        if file.hiddim % file.num_heads != 0 {
            return Err(bad(
                "hiddim",
                "a multiple of num_heads",
                format!("{} (num_heads {})", file.hiddim, file.num_heads),
            ));
        }
        for (name, vit, chans) in [
            ("view_backbone", &file.view_backbone, 3),
            ("mask_backbone", &file.mask_backbone, 1),
        ] {
            for (key, v) in [
                ("embed_dim", vit.embed_dim),
                ("depth", vit.depth),
                ("num_heads", vit.num_heads),
                ("mlp_dim", vit.mlp_dim),
                ("patch_size", vit.patch_size),
            ] {
                if v == 0 {
                    return Err(bad(&format!("{name}.{key}"), "> 0", v.to_string()));
                }
            }
            if vit.embed_dim % vit.num_heads != 0 {
                return Err(bad(
                    &format!("{name}.embed_dim"),
                    "a multiple of num_heads",
                    vit.embed_dim.to_string(),
                ));
            }
            if vit.in_chans != chans {
                return Err(bad(
                    &format!("{name}.in_chans"),
                    &chans.to_string(),
                    vit.in_chans.to_string(),
                ));
            }
            if file.image_size % vit.patch_size != 0 {
                return Err(bad(
                    &format!("{name}.patch_size"),
                    "a divisor of image_size",
                    vit.patch_size.to_string(),
                ));
            }
        }
        if file.view_backbone.patch_size != file.mask_backbone.patch_size {
            return Err(bad(
                "mask_backbone.patch_size",
                "equal to view_backbone.patch_size (goal image and mask tokens are concatenated per patch)",
                file.mask_backbone.patch_size.to_string(),
            ));
        }
        Ok(Self { file })
    }

    pub fn name(&self) -> &str {
        &self.file.name
    }
    pub fn hiddim(&self) -> usize {
        self.file.hiddim
    }
    pub fn num_heads(&self) -> usize {
        self.file.num_heads
    }
    pub fn num_layers(&self) -> usize {
        self.file.num_layers
    }
    pub fn head_dim(&self) -> usize {
        self.file.hiddim / self.file.num_heads
    }
    pub fn num_view_tokens(&self) -> usize {
        self.file.num_view_tokens
    }
    pub fn use_prev_action(&self) -> bool {
        self.file.use_prev_action
    }
    pub fn image_size(&self) -> usize {
        self.file.image_size
    }
    /// Tokens per step: view tokens, the interaction token, and the previous-action token.
    pub fn tokens_per_step(&self) -> usize {
        self.file.num_view_tokens + 1 + usize::from(self.file.use_prev_action)
    }
    /// Attention window in tokens (`MaskedAttention.maxlen`).
    pub fn maxlen(&self) -> usize {
        self.file.mem_len * self.tokens_per_step()
    }
    /// Patches per side.
    pub fn grid(&self) -> usize {
        self.file.image_size / self.file.view_backbone.patch_size
    }
    pub fn num_patches(&self) -> usize {
        self.grid() * self.grid()
    }
    pub fn resampler_ffn(&self) -> usize {
        2 * self.file.hiddim
    }
    pub fn recurrent_mlp(&self) -> usize {
        4 * self.file.hiddim
    }
    /// Index of the token the pi and value heads read (last token of the step).
    pub fn pi_token(&self) -> usize {
        self.tokens_per_step() - 1
    }
    /// Index of the token the aux visibility head reads: the reference's `index_bias` is −2,
    /// or −3 with the previous-action token, i.e. always the last view token.
    pub fn aux_token(&self) -> usize {
        self.file.num_view_tokens - 1
    }

    /// Every state-dict key with its shape, in the reference `state_dict()` order.
    pub fn state_dict_spec(&self) -> Vec<(String, Vec<usize>)> {
        let h = self.file.hiddim;
        let nv = self.file.num_view_tokens;
        let mut v: Vec<(String, Vec<usize>)> = Vec::new();
        let mut push = |k: String, s: &[usize]| v.push((k, s.to_vec()));
        push("view_cls_tokens".into(), &[1, nv, h]);
        push("dropout_embedding".into(), &[1, 1, h]);
        push("value_head.linear.weight".into(), &[1, h]);
        push("value_head.linear.bias".into(), &[1]);
        push("value_head.normalizer.running_mean".into(), &[1]);
        push("value_head.normalizer.running_mean_sq".into(), &[1]);
        push("value_head.normalizer.debiasing_term".into(), &[]);
        push(
            "pi_head.buttons.linear_layer.weight".into(),
            &[BUTTON_CLASSES, h],
        );
        push(
            "pi_head.buttons.linear_layer.bias".into(),
            &[BUTTON_CLASSES],
        );
        push(
            "pi_head.camera.linear_layer.weight".into(),
            &[CAMERA_CLASSES, h],
        );
        push("pi_head.camera.linear_layer.bias".into(), &[CAMERA_CLASSES]);
        let positions = self.num_patches() + 1;
        for (root, vit) in [
            ("view_backbone.model", &self.file.view_backbone),
            ("mask_backbone.model", &self.file.mask_backbone),
        ] {
            let d = vit.embed_dim;
            let p = vit.patch_size;
            push(format!("{root}.cls_token"), &[1, 1, d]);
            push(format!("{root}.pos_embed"), &[1, positions, d]);
            push(
                format!("{root}.patch_embed.proj.weight"),
                &[d, vit.in_chans, p, p],
            );
            push(format!("{root}.patch_embed.proj.bias"), &[d]);
            for b in 0..vit.depth {
                let k = format!("{root}.blocks.{b}");
                push(format!("{k}.norm1.weight"), &[d]);
                push(format!("{k}.norm1.bias"), &[d]);
                push(format!("{k}.attn.qkv.weight"), &[3 * d, d]);
                push(format!("{k}.attn.qkv.bias"), &[3 * d]);
                push(format!("{k}.attn.proj.weight"), &[d, d]);
                push(format!("{k}.attn.proj.bias"), &[d]);
                push(format!("{k}.norm2.weight"), &[d]);
                push(format!("{k}.norm2.bias"), &[d]);
                push(format!("{k}.mlp.fc1.weight"), &[vit.mlp_dim, d]);
                push(format!("{k}.mlp.fc1.bias"), &[vit.mlp_dim]);
                push(format!("{k}.mlp.fc2.weight"), &[d, vit.mlp_dim]);
                push(format!("{k}.mlp.fc2.bias"), &[d]);
            }
        }
        let vd = self.file.view_backbone.embed_dim;
        let md = self.file.mask_backbone.embed_dim;
        push("updim_obs.weight".into(), &[h, vd, 1, 1]);
        push("updim_cross.weight".into(), &[h, vd + md, 1, 1]);
        for l in 0..self.file.num_layers {
            let k = format!("view_resampler.layers.{l}");
            push(format!("{k}.self_attn.in_proj_weight"), &[3 * h, h]);
            push(format!("{k}.self_attn.in_proj_bias"), &[3 * h]);
            push(format!("{k}.self_attn.out_proj.weight"), &[h, h]);
            push(format!("{k}.self_attn.out_proj.bias"), &[h]);
            push(format!("{k}.linear1.weight"), &[self.resampler_ffn(), h]);
            push(format!("{k}.linear1.bias"), &[self.resampler_ffn()]);
            push(format!("{k}.linear2.weight"), &[h, self.resampler_ffn()]);
            push(format!("{k}.linear2.bias"), &[h]);
            push(format!("{k}.norm1.weight"), &[h]);
            push(format!("{k}.norm1.bias"), &[h]);
            push(format!("{k}.norm2.weight"), &[h]);
            push(format!("{k}.norm2.bias"), &[h]);
        }
        push("interaction.weight".into(), &[INTERACTION_ROWS, h]);
        if self.file.use_prev_action {
            push("action_embedding_layer.camera_layer.weight".into(), &[h, 2]);
            push("action_embedding_layer.camera_layer.bias".into(), &[h]);
            for key in crate::vpt::BINARY_KEYS {
                push(
                    format!(
                        "action_embedding_layer.binary_layers.act_{}.weight",
                        key.module_suffix()
                    ),
                    &[2, h],
                );
            }
        }
        let maxlen = self.maxlen();
        for b in 0..self.file.num_layers {
            let k = format!("recurrent.blocks.{b}");
            push(format!("{k}.mlp0.norm.weight"), &[h]);
            push(format!("{k}.mlp0.norm.bias"), &[h]);
            push(format!("{k}.mlp0.layer.weight"), &[self.recurrent_mlp(), h]);
            push(format!("{k}.mlp1.layer.weight"), &[h, self.recurrent_mlp()]);
            push(format!("{k}.mlp1.layer.bias"), &[h]);
            push(format!("{k}.pre_r_ln.weight"), &[h]);
            push(format!("{k}.pre_r_ln.bias"), &[h]);
            let o = format!("{k}.r.orc_block");
            push(format!("{o}.b_nd"), &[REL_BIAS_BASIS, maxlen]);
            push(format!("{o}.q_layer.weight"), &[h, h]);
            push(format!("{o}.q_layer.bias"), &[h]);
            push(format!("{o}.k_layer.weight"), &[h, h]);
            push(format!("{o}.v_layer.weight"), &[h, h]);
            push(format!("{o}.proj_layer.weight"), &[h, h]);
            push(format!("{o}.proj_layer.bias"), &[h]);
            push(
                format!("{o}.r_layer.weight"),
                &[REL_BIAS_BASIS * self.file.num_heads, h],
            );
            push(
                format!("{o}.r_layer.bias"),
                &[REL_BIAS_BASIS * self.file.num_heads],
            );
        }
        push("lastlayer.norm.weight".into(), &[h]);
        push("lastlayer.norm.bias".into(), &[h]);
        push("lastlayer.layer.weight".into(), &[h, h]);
        push("final_ln.weight".into(), &[h]);
        push("final_ln.bias".into(), &[h]);
        push("aux_vis_head.weight".into(), &[AUX_VIS_DIM, h]);
        push("aux_vis_head.bias".into(), &[AUX_VIS_DIM]);
        v
    }
}

/// What [`infer_config`] starts from when no config is given: what the weights cannot tell
/// — the backbones (timm ViT-B/16 for the view, ViT-Ti/16 for the mask), the image size
/// (224) and `timesteps` — from `rocket2-1x`, named `inferred`.
pub fn inference_base() -> ModelConfig {
    let mut c = ModelConfig::preset("rocket2-1x").expect("the embedded preset is valid");
    c.file.name = "inferred".into();
    c
}

/// Reads the recurrent architecture from a state dict's key → shape map, starting from
/// `base` for what the weights cannot tell (backbones, image size, `timesteps`, the name):
///
/// | field | from |
/// |---|---|
/// | `hiddim` | `final_ln.weight` length |
/// | `num_view_tokens` | `view_cls_tokens` (1, nv, H) |
/// | `use_prev_action` | any `action_embedding_layer.*` key |
/// | `num_layers` | `recurrent.blocks.N.pre_r_ln.weight` count |
/// | `num_heads` | `recurrent.blocks.0.r.orc_block.r_layer.weight` rows / 10 |
/// | `mem_len` | `recurrent.blocks.0.r.orc_block.b_nd` columns / tokens per step |
///
/// `origin` names the weights in errors. The result is validated; whether every key then
/// matches (backbones included) is [`crate::graph::Weights::check`]'s job.
pub fn infer_config(
    base: &ModelConfig,
    shapes: &std::collections::BTreeMap<String, Vec<usize>>,
    origin: &Path,
) -> Result<ModelConfig, ModelConfigError> {
    let err = |message: String| ModelConfigError::Infer {
        path: origin.into(),
        message,
    };
    let need = |key: &str| {
        shapes
            .get(key)
            .ok_or_else(|| err(format!("key `{key}` is missing")))
    };
    let mut file = base.file.clone();
    let final_ln = need("final_ln.weight")?;
    if final_ln.len() != 1 {
        return Err(err(format!(
            "`final_ln.weight` has shape {final_ln:?}, expected (H,)"
        )));
    }
    file.hiddim = final_ln[0];
    let cls = need("view_cls_tokens")?;
    if cls.len() != 3 {
        return Err(err(format!(
            "`view_cls_tokens` has shape {cls:?}, expected (1, nv, H)"
        )));
    }
    file.num_view_tokens = cls[1];
    file.use_prev_action = shapes
        .keys()
        .any(|k| k.starts_with("action_embedding_layer."));
    let blocks = (0..)
        .take_while(|i| shapes.contains_key(&format!("recurrent.blocks.{i}.pre_r_ln.weight")))
        .count();
    if blocks == 0 {
        return Err(err("no `recurrent.blocks.0.*` keys".into()));
    }
    file.num_layers = blocks;
    let r = need("recurrent.blocks.0.r.orc_block.r_layer.weight")?;
    if r.len() != 2 || r[0] % 10 != 0 {
        return Err(err(format!(
            "`recurrent.blocks.0.r.orc_block.r_layer.weight` has shape {r:?}, expected (10·heads, H)"
        )));
    }
    file.num_heads = r[0] / 10;
    let b_nd = need("recurrent.blocks.0.r.orc_block.b_nd")?;
    if b_nd.len() != 2 {
        return Err(err(format!(
            "`recurrent.blocks.0.r.orc_block.b_nd` has shape {b_nd:?}, expected (heads, maxlen)"
        )));
    }
    let n = file.num_view_tokens + 1 + usize::from(file.use_prev_action);
    let maxlen = b_nd[1];
    if maxlen % n != 0 {
        return Err(err(format!(
            "b_nd has {maxlen} columns, not a multiple of {n} tokens per step"
        )));
    }
    file.mem_len = maxlen / n;
    ModelConfig::validate(file, origin)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate_and_derive_the_reference_sizes() {
        let c = ModelConfig::preset("rocket2-1x").unwrap();
        assert_eq!(
            (
                c.tokens_per_step(),
                c.maxlen(),
                c.head_dim(),
                c.num_patches()
            ),
            (11, 1408, 128, 196)
        );
        let w = ModelConfig::preset("rocket2-window").unwrap();
        assert_eq!(
            (w.tokens_per_step(), w.maxlen(), w.head_dim()),
            (11, 33, 64)
        );
        for (name, _) in PRESETS {
            ModelConfig::preset(name).unwrap();
        }
    }

    fn spec_shapes(c: &ModelConfig) -> std::collections::BTreeMap<String, Vec<usize>> {
        c.state_dict_spec().into_iter().collect()
    }

    #[test]
    fn the_1_5x_preset_is_config_xl_with_16_heads() {
        let c = ModelConfig::preset("rocket2-1.5x").unwrap();
        assert_eq!(
            (
                c.hiddim(),
                c.num_heads(),
                c.head_dim(),
                c.num_layers(),
                c.num_view_tokens(),
                c.use_prev_action()
            ),
            (1536, 16, 96, 4, 9, true)
        );
    }

    #[test]
    fn every_preset_is_inferred_back_from_its_own_key_layout() {
        for (name, _) in PRESETS {
            let c = ModelConfig::preset(name).unwrap();
            let got = infer_config(&c, &spec_shapes(&c), Path::new("w.safetensors")).unwrap();
            assert_eq!(got, c, "{name}");
        }
        // The published layouts with no config: only the name differs.
        for name in ["rocket2-1x", "rocket2-1.5x"] {
            let c = ModelConfig::preset(name).unwrap();
            let mut got =
                infer_config(&inference_base(), &spec_shapes(&c), Path::new("w")).unwrap();
            assert_eq!(got.name(), "inferred");
            got.file.name = c.file.name.clone();
            assert_eq!(got, c, "{name}");
        }
    }

    #[test]
    fn a_variant_layout_is_inferred_with_the_default_backbones() {
        let mut f = inference_base().file;
        (
            f.hiddim,
            f.num_heads,
            f.num_view_tokens,
            f.use_prev_action,
            f.mem_len,
        ) = (512, 8, 1, false, 32);
        let want = ModelConfig::validate(f, Path::new("<variant>")).unwrap();
        let got = infer_config(&inference_base(), &spec_shapes(&want), Path::new("w")).unwrap();
        assert_eq!(got, want);
        assert_eq!(got.tokens_per_step(), 2);
    }

    #[test]
    fn weights_without_the_telltale_keys_name_the_key() {
        let c = ModelConfig::preset("rocket2-window").unwrap();
        let mut shapes = spec_shapes(&c);
        shapes.remove("recurrent.blocks.0.r.orc_block.b_nd");
        let err = infer_config(&c, &shapes, Path::new("m.safetensors"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("m.safetensors") && err.contains("b_nd"),
            "{err}"
        );
        let mut shapes = spec_shapes(&c);
        shapes.insert(
            "recurrent.blocks.0.r.orc_block.r_layer.weight".into(),
            vec![33, 256],
        );
        let err = infer_config(&c, &shapes, Path::new("m"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("10·heads"), "{err}");
    }

    #[test]
    fn bad_config_names_the_key() {
        let text = PRESETS[0].1.replace("num_heads = 8", "num_heads = 7");
        let err = ModelConfig::from_toml_str(&text, Path::new("m.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("m.toml") && err.contains("hiddim") && err.contains("num_heads"),
            "{err}"
        );
        let err = ModelConfig::preset("nope").unwrap_err().to_string();
        assert!(err.contains("rocket2-1x"), "{err}");
    }
}
