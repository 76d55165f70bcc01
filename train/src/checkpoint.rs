//! Checkpoints: safetensors with the reference state-dict names.
//!
//! * Loads files with or without the Lightning `mine_policy.` prefix.
//! * [`infer_config`] reads the architecture from the weights (the rule lives once, in
//!   `export::model_config::infer_config`: hiddim, blocks, heads, view tokens,
//!   previous-action token, memory length).
//! * [`load_into`] checks names and shapes against the VarStore and fails with one error
//!   listing every missing, unexpected and mis-shaped key; nothing is copied unless all match.
//! * [`save`] writes a state dict the reference code can `load_state_dict` (same names,
//!   float32), via a temporary file and a rename so a crash never leaves half a checkpoint.
//!
//! From a published checkpoint: a Hugging Face `model.safetensors` (`phython96/ROCKET-2-1x-22w`)
//! loads as is. A Lightning `.ckpt` is a pickle; convert it once with Python:
//! `sd = torch.load(p, map_location="cpu")["state_dict"]; safetensors.torch.save_file({k: v.float().contiguous() for k, v in sd.items()}, "rocket2.safetensors")`
//! (the `mine_policy.` prefix may stay; we strip it).

use export::model_config::{ModelConfig, ModelConfigError};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use tch::{nn, Kind, Tensor};

/// The prefix Lightning checkpoints put before every key.
pub const LIGHTNING_PREFIX: &str = "mine_policy.";

/// A key whose shape differs between the file and the model.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ShapeMismatch {
    pub key: String,
    pub expected: Vec<i64>,
    pub found: Vec<i64>,
}

/// Why a checkpoint could not be loaded or saved.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("reading checkpoint {path}: {message}")]
    Read { path: PathBuf, message: String },
    #[error("writing checkpoint {path}: {message}")]
    Write { path: PathBuf, message: String },
    #[error("checkpoint {path}: cannot infer the architecture: {message}")]
    Infer { path: PathBuf, message: String },
    #[error("checkpoint {path}: inferred config is invalid: {source}")]
    Config {
        path: PathBuf,
        source: ModelConfigError,
    },
    #[error("{0}")]
    Mismatch(KeyMismatch),
    #[error("checkpoint {path}: cannot resample {key} from {found:?} to {expected:?}: {message}")]
    Resample {
        path: PathBuf,
        key: String,
        expected: Vec<i64>,
        found: Vec<i64>,
        message: String,
    },
}

/// Every difference between a checkpoint's keys and the model's.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct KeyMismatch {
    pub path: PathBuf,
    pub missing: Vec<String>,
    pub unexpected: Vec<String>,
    pub mis_shaped: Vec<ShapeMismatch>,
}

impl fmt::Display for KeyMismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "checkpoint {} does not match the model: {} missing, {} unexpected, {} mis-shaped key(s)",
            self.path.display(),
            self.missing.len(),
            self.unexpected.len(),
            self.mis_shaped.len()
        )?;
        for k in &self.missing {
            write!(f, "\n  missing:     {k}")?;
        }
        for k in &self.unexpected {
            write!(f, "\n  unexpected:  {k}")?;
        }
        for m in &self.mis_shaped {
            write!(
                f,
                "\n  mis-shaped:  {} expected {:?}, found {:?}",
                m.key, m.expected, m.found
            )?;
        }
        Ok(())
    }
}

/// A state dict read from disk: key (prefix stripped) → float32 tensor.
pub struct StateDict {
    pub path: PathBuf,
    pub tensors: BTreeMap<String, Tensor>,
}

impl StateDict {
    /// Read a safetensors file; strips `mine_policy.`; converts f16/bf16/f64 to f32.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, CheckpointError> {
        let path = path.as_ref().to_path_buf();
        let list = Tensor::read_safetensors(&path).map_err(|e| CheckpointError::Read {
            path: path.clone(),
            message: e.to_string(),
        })?;
        let mut tensors = BTreeMap::new();
        for (k, t) in list {
            let k = k
                .strip_prefix(LIGHTNING_PREFIX)
                .map(str::to_string)
                .unwrap_or(k);
            let t = if t.kind() == Kind::Float || t.kind() == Kind::Bool || t.kind() == Kind::Int64
            {
                t
            } else {
                t.to_kind(Kind::Float)
            };
            tensors.insert(k, t);
        }
        Ok(Self { path, tensors })
    }
}

/// Read the architecture from the weights, starting from `base` for what weights cannot tell
/// (backbones, image size, `timesteps`): [`export::model_config::infer_config`] on the
/// file's key → shape map.
pub fn infer_config(base: &ModelConfig, sd: &StateDict) -> Result<ModelConfig, CheckpointError> {
    let shapes: BTreeMap<String, Vec<usize>> = sd
        .tensors
        .iter()
        .map(|(k, t)| (k.clone(), t.size().iter().map(|&d| d as usize).collect()))
        .collect();
    export::model_config::infer_config(base, &shapes, &sd.path).map_err(|e| match e {
        ModelConfigError::Infer { path, message } => CheckpointError::Infer { path, message },
        source => CheckpointError::Config {
            path: sd.path.clone(),
            source,
        },
    })
}

/// Compare a state dict with the VarStore: names and shapes.
pub fn check(vs: &nn::VarStore, sd: &StateDict) -> Result<(), KeyMismatch> {
    let vars = vs.variables();
    let mut m = KeyMismatch {
        path: sd.path.clone(),
        missing: vec![],
        unexpected: vec![],
        mis_shaped: vec![],
    };
    let mut names: Vec<&String> = vars.keys().collect();
    names.sort();
    for name in names {
        match sd.tensors.get(name) {
            None => m.missing.push(name.clone()),
            Some(t) if t.size() != vars[name].size() => m.mis_shaped.push(ShapeMismatch {
                key: name.clone(),
                expected: vars[name].size(),
                found: t.size(),
            }),
            Some(_) => {}
        }
    }
    m.unexpected = sd
        .tensors
        .keys()
        .filter(|k| !vars.contains_key(*k))
        .cloned()
        .collect();
    if m.missing.is_empty() && m.unexpected.is_empty() && m.mis_shaped.is_empty() {
        Ok(())
    } else {
        Err(m)
    }
}

/// Copy a matching state dict into the VarStore; on any mismatch nothing is copied.
pub fn load_into(vs: &mut nn::VarStore, sd: &StateDict) -> Result<(), CheckpointError> {
    check(vs, sd).map_err(CheckpointError::Mismatch)?;
    let vars = vs.variables();
    tch::no_grad(|| {
        for (name, var) in &vars {
            let mut var = var.shallow_clone();
            var.copy_(&sd.tensors[name].to_device(var.device()).to_kind(var.kind()));
        }
    });
    Ok(())
}

/// One tensor that [`resample_patches`] changed: its key and the shapes before and after.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Resampled {
    pub key: String,
    pub from: Vec<i64>,
    pub to: Vec<i64>,
}

/// Adapts a ViT checkpoint to a model with a finer patch grid over the same frame, in place,
/// so a run at a new patch size can start from one at the old (`il --init … --resample-patches`):
///
/// * `*.patch_embed.proj.weight` `(D, C, P, P)` → `(D, C, p, p)` with `P = k·p`: each `k × k`
///   block of the kernel is summed. A new token then sees its `p`-pixel patch exactly as the
///   old one saw the `P`-pixel patch of the frame magnified `k` times (FlexiViT's rule for a
///   kernel resize, in its exact form for an integer factor).
/// * `*.pos_embed` `(1, 1 + G², D)` → `(1, 1 + g², D)`: the cls row kept, the `G × G` grid
///   bilinearly resized to `g × g` (align-corners off, as timm's `resample_abs_pos_embed`).
///
/// Only keys the model has with another shape are touched; any other mis-shaped key is left
/// for [`load_into`] to report. A kernel or grid that does not resample (not square, not an
/// integer factor, not a finer grid) is an error naming the key and both shapes.
pub fn resample_patches(
    vs: &nn::VarStore,
    sd: &mut StateDict,
) -> Result<Vec<Resampled>, CheckpointError> {
    let mut done = Vec::new();
    for (name, var) in vs.variables() {
        let Some(t) = sd.tensors.get(&name) else {
            continue;
        };
        let (from, to) = (t.size(), var.size());
        if from == to {
            continue;
        }
        let fail = |message: &str| CheckpointError::Resample {
            path: sd.path.clone(),
            key: name.clone(),
            expected: to.clone(),
            found: from.clone(),
            message: message.into(),
        };
        let new = if name.ends_with("patch_embed.proj.weight") {
            if from.len() != 4 || to.len() != 4 || from[..2] != to[..2] {
                return Err(fail("expected (D, C, P, P) kernels with the same D and C"));
            }
            let (big, small) = (from[2], to[2]);
            if from[3] != big || to[3] != small || small == 0 || big % small != 0 || big == small {
                return Err(fail(
                    "expected square kernels, the file's patch an integer multiple (>1) of the model's",
                ));
            }
            let k = big / small;
            t.reshape([from[0], from[1], small, k, small, k])
                .sum_dim_intlist([3i64, 5].as_slice(), false, Kind::Float)
        } else if name.ends_with("pos_embed") {
            let grid = |n: i64| {
                let g = ((n - 1) as f64).sqrt().round() as i64;
                (n >= 2 && g * g == n - 1).then_some(g)
            };
            if from.len() != 3 || to.len() != 3 || from[0] != 1 || to[0] != 1 || from[2] != to[2] {
                return Err(fail(
                    "expected (1, 1 + grid², D) position embeddings with the same D",
                ));
            }
            let (Some(g0), Some(g1)) = (grid(from[1]), grid(to[1])) else {
                return Err(fail("expected a cls row and a square grid"));
            };
            let d = from[2];
            let cls = t.narrow(1, 0, 1);
            let body = t
                .narrow(1, 1, g0 * g0)
                .reshape([1, g0, g0, d])
                .permute([0, 3, 1, 2])
                .upsample_bilinear2d([g1, g1], false, None, None)
                .permute([0, 2, 3, 1])
                .reshape([1, g1 * g1, d]);
            Tensor::cat(&[cls, body], 1)
        } else {
            continue;
        };
        done.push(Resampled {
            key: name.clone(),
            from,
            to: new.size(),
        });
        sd.tensors.insert(name, new);
    }
    Ok(done)
}

/// Write every variable as float32 safetensors with its reference name (temp file + rename).
pub fn save(vs: &nn::VarStore, path: impl AsRef<Path>) -> Result<(), CheckpointError> {
    let path = path.as_ref();
    let mut vars: Vec<(String, Tensor)> = vs
        .variables()
        .into_iter()
        .map(|(k, t)| (k, t.to_kind(Kind::Float).contiguous()))
        .collect();
    vars.sort_by(|a, b| a.0.cmp(&b.0));
    write_tensors(&vars, path)
}

/// Writes named tensors as safetensors to `path` through a hidden temp file and a rename.
fn write_tensors(vars: &[(String, Tensor)], path: &Path) -> Result<(), CheckpointError> {
    let werr = |message: String| CheckpointError::Write {
        path: path.into(),
        message,
    };
    let file_name = path
        .file_name()
        .ok_or_else(|| werr("not a file path".into()))?
        .to_string_lossy()
        .into_owned();
    let tmp = path.with_file_name(format!(".{file_name}.tmp"));
    Tensor::write_safetensors(vars, &tmp).map_err(|e| werr(e.to_string()))?;
    std::fs::rename(&tmp, path).map_err(|e| werr(e.to_string()))
}

/// Write a state dict with every float tensor as float16 (integer and bool tensors as they
/// are), same names, temp file + rename: the shipped policy's format (half the bytes; `export`
/// and [`StateDict::read`] widen it back to float32). A value beyond f16's range is an error
/// naming the key, not an infinity in the file.
pub fn write_half(sd: &StateDict, path: impl AsRef<Path>) -> Result<(), CheckpointError> {
    let path = path.as_ref();
    let werr = |message: String| CheckpointError::Write {
        path: path.into(),
        message,
    };
    let mut vars = Vec::with_capacity(sd.tensors.len());
    for (k, t) in &sd.tensors {
        let t = if t.kind() == Kind::Float {
            let max = t.abs().max().double_value(&[]);
            if !max.is_finite() || max > 65504.0 {
                return Err(werr(format!(
                    "{k}: largest magnitude {max} does not fit float16 (65504)"
                )));
            }
            t.to_kind(Kind::Half).contiguous()
        } else {
            t.shallow_clone()
        };
        vars.push((k.clone(), t));
    }
    write_tensors(&vars, path)
}

/// Fill every variable with the fixtures' deterministic rule `r2fix-v1`.
pub fn fill_r2fix(vs: &nn::VarStore) {
    tch::no_grad(|| {
        for (name, var) in vs.variables() {
            let shape: Vec<usize> = var.size().iter().map(|&d| d as usize).collect();
            let data = export::r2fix::tensor(&name, &shape);
            let src = Tensor::from_slice(&data).view(var.size().as_slice());
            let mut var = var;
            var.copy_(&src.to_device(var.device()));
        }
    });
}
