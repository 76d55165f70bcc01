//! An exported policy package: the three graphs plus `manifest.json` (config, preprocessing,
//! action space, memory layout, graph I/O, file hashes, precision). See `docs/ONNX.md`.

use crate::graph::{Precision, Weights};
use crate::model_config::{ModelConfig, ModelConfigFile};
use crate::onnx::Message;
use crate::policy_onnx::{self, RGB_MEAN, RGB_STD};
use crate::vpt;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub const MANIFEST_FILE: &str = "manifest.json";
pub const FORMAT: &str = "rocket-edge-policy";
pub const FORMAT_VERSION: u32 = 1;

#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("reading weights {path}: {message}")]
    ReadWeights { path: PathBuf, message: String },
    #[error("weights {path} do not match config `{config}`: {details}")]
    Mismatch {
        path: PathBuf,
        config: String,
        details: String,
    },
    // The io error is the `source`, printed by the error chain; not repeated here.
    #[error("writing {path}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("reading {path}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("manifest {path}: {message}")]
    Manifest { path: PathBuf, message: String },
}

/// One input or output of a graph.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TensorSpec {
    pub name: String,
    pub shape: Vec<i64>,
    pub dtype: String,
    pub meaning: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraphEntry {
    pub file: String,
    pub sha256: String,
    pub bytes: u64,
    pub inputs: Vec<TensorSpec>,
    pub outputs: Vec<TensorSpec>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Preprocessing {
    pub image_size: usize,
    pub image_layout: String,
    pub resize: String,
    pub rgb_mean: [f32; 3],
    pub rgb_std: [f32; 3],
    pub mask: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionSpace {
    pub button_classes: usize,
    pub camera_classes: usize,
    pub camera_bins: usize,
    pub camera_maxval_deg: f64,
    pub camera_mu: f64,
    pub camera_quantization: String,
    pub camera_class: String,
    pub null_camera_class: u8,
    pub inventory_button: u16,
    pub prev_action_binary_keys: Vec<String>,
    pub interaction_ids: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MemoryLayout {
    pub blocks: usize,
    pub maxlen_tokens: usize,
    pub tokens_per_step: usize,
    pub hiddim: usize,
    pub order: String,
    pub initial: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub format_version: u32,
    pub config: ModelConfigFile,
    pub precision: Precision,
    pub weights_source: String,
    pub preprocessing: Preprocessing,
    pub action_space: ActionSpace,
    pub memory: MemoryLayout,
    pub graphs: BTreeMap<String, GraphEntry>,
}

fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Write `bytes` to `path` via a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(|source| ExportError::Write {
        path: tmp.clone(),
        source,
    })?;
    std::fs::rename(&tmp, path).map_err(|source| ExportError::Write {
        path: path.into(),
        source,
    })
}

impl Weights {
    /// The fixtures' deterministic weights for `cfg` (rule `r2fix-v1`).
    pub fn r2fix(cfg: &ModelConfig) -> Self {
        let tensors = cfg
            .state_dict_spec()
            .into_iter()
            .map(|(k, s)| {
                let d = crate::r2fix::tensor(&k, &s);
                (k, (s, d))
            })
            .collect();
        Self { tensors }
    }

    /// A safetensors state dict (prefix `mine_policy.` stripped; f16/bf16/f64 converted).
    pub fn from_safetensors(path: &Path) -> Result<Self, ExportError> {
        let err = |message: String| ExportError::ReadWeights {
            path: path.into(),
            message,
        };
        let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
        let st = safetensors::SafeTensors::deserialize(&bytes)
            .map_err(|e| err(format!("not a safetensors file: {e}")))?;
        let mut tensors = BTreeMap::new();
        for (name, view) in st.tensors() {
            use safetensors::Dtype;
            let data = view.data();
            let vals: Vec<f32> = match view.dtype() {
                Dtype::F32 => data
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect(),
                Dtype::F16 => data
                    .chunks_exact(2)
                    .map(|c| half::f16::from_le_bytes([c[0], c[1]]).to_f32())
                    .collect(),
                Dtype::BF16 => data
                    .chunks_exact(2)
                    .map(|c| half::bf16::from_le_bytes([c[0], c[1]]).to_f32())
                    .collect(),
                Dtype::F64 => data
                    .chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().unwrap()) as f32)
                    .collect(),
                other => {
                    return Err(err(format!(
                        "tensor `{name}` has dtype {other:?}, expected a float type"
                    )))
                }
            };
            let key = name
                .strip_prefix("mine_policy.")
                .unwrap_or(&name)
                .to_string();
            tensors.insert(key, (view.shape().to_vec(), vals));
        }
        Ok(Self { tensors })
    }

    /// Key → shape of every tensor (what [`crate::model_config::infer_config`] reads).
    pub fn shapes(&self) -> BTreeMap<String, Vec<usize>> {
        self.tensors
            .iter()
            .map(|(k, (s, _))| (k.clone(), s.clone()))
            .collect()
    }

    /// Every key of `cfg` present with its shape, nothing extra; one error listing all.
    pub fn check(&self, cfg: &ModelConfig, path: &Path) -> Result<(), ExportError> {
        let spec: BTreeMap<String, Vec<usize>> = cfg.state_dict_spec().into_iter().collect();
        let mut lines = Vec::new();
        for (k, s) in &spec {
            match self.tensors.get(k) {
                None => lines.push(format!("missing: {k}")),
                Some((got, _)) if got != s => {
                    lines.push(format!("mis-shaped: {k} expected {s:?}, found {got:?}"))
                }
                _ => {}
            }
        }
        for k in self.tensors.keys().filter(|k| !spec.contains_key(*k)) {
            lines.push(format!("unexpected: {k}"));
        }
        if lines.is_empty() {
            Ok(())
        } else {
            Err(ExportError::Mismatch {
                path: path.into(),
                config: cfg.name().into(),
                details: format!("\n  {}", lines.join("\n  ")),
            })
        }
    }
}

fn spec(name: &str, shape: &[i64], dtype: &str, meaning: &str) -> TensorSpec {
    TensorSpec {
        name: name.into(),
        shape: shape.to_vec(),
        dtype: dtype.into(),
        meaning: meaning.into(),
    }
}

/// The documented I/O of each graph (also checked against the ONNX files by the runtime).
pub fn graph_io(cfg: &ModelConfig) -> BTreeMap<&'static str, (Vec<TensorSpec>, Vec<TensorSpec>)> {
    let s = cfg.image_size() as i64;
    let np = cfg.num_patches() as i64;
    let h = cfg.hiddim() as i64;
    let m = cfg.maxlen() as i64;
    let mut io = BTreeMap::new();
    io.insert(
        "vision",
        (
            vec![spec(
                "image",
                &[1, s, s, 3],
                "uint8",
                "camera frame, RGB, HWC, resized to S×S",
            )],
            vec![spec(
                "obs_tokens",
                &[1, np, h],
                "float32",
                "view-ViT patch tokens after updim_obs",
            )],
        ),
    );
    io.insert(
        "goal",
        (
            vec![
                spec(
                    "goal_image",
                    &[1, s, s, 3],
                    "uint8",
                    "goal view, RGB, HWC, resized to S×S",
                ),
                spec(
                    "goal_mask",
                    &[1, s, s],
                    "uint8",
                    "target object mask on the goal view, 0/1",
                ),
            ],
            vec![spec(
                "cross_tokens",
                &[1, np, h],
                "float32",
                "goal tokens after updim_cross; once per episode",
            )],
        ),
    );
    let mut inputs = vec![
        spec(
            "obs_tokens",
            &[1, np, h],
            "float32",
            "output of vision.onnx for this step",
        ),
        spec(
            "cross_tokens",
            &[1, np, h],
            "float32",
            "output of goal.onnx for this episode",
        ),
        spec(
            "obj_id",
            &[1],
            "int64",
            "interaction: -1 none, 0 approach/hunt..., see action_space.interaction_ids",
        ),
    ];
    if cfg.use_prev_action() {
        inputs.push(spec("prev_buttons", &[1, 19], "int64", "previous env action buttons, 0/1, in action_space.prev_action_binary_keys order; zeros at episode start"));
        inputs.push(spec(
            "prev_camera",
            &[1, 2],
            "float32",
            "previous env camera [pitch, yaw] in degrees; zeros at episode start",
        ));
    }
    let mut outputs = vec![
        spec(
            "buttons_logp",
            &[1, 8641],
            "float32",
            "log-probabilities of the 8641 factored button classes",
        ),
        spec(
            "camera_logp",
            &[1, 121],
            "float32",
            "log-probabilities of the 121 camera classes",
        ),
        spec("vpred", &[1], "float32", "value (normalized space)"),
        spec(
            "aux_vis",
            &[1, 7],
            "float32",
            "raw [exist logit, point (y, x), bbox (x0, y0, x1, y1)], normalized coordinates",
        ),
    ];
    for i in 0..cfg.num_layers() {
        let (ins, outs) = policy_onnx::memory_names(i);
        inputs.push(spec(
            &ins[0],
            &[1, m, h],
            "float32",
            "block memory K, oldest slot first",
        ));
        inputs.push(spec(
            &ins[1],
            &[1, m, h],
            "float32",
            "block memory V, oldest slot first",
        ));
        inputs.push(spec(
            &ins[2],
            &[1, m],
            "bool",
            "validity of each memory slot",
        ));
        outputs.push(spec(
            &outs[0],
            &[1, m, h],
            "float32",
            "memory K for the next step",
        ));
        outputs.push(spec(
            &outs[1],
            &[1, m, h],
            "float32",
            "memory V for the next step",
        ));
        outputs.push(spec(
            &outs[2],
            &[1, m],
            "bool",
            "memory validity for the next step",
        ));
    }
    io.insert("step", (inputs, outputs));
    io
}

/// Export `cfg` with `weights` into `out_dir` (created if needed); returns the manifest.
pub fn export_policy(
    cfg: &ModelConfig,
    weights: &Weights,
    precision: Precision,
    out_dir: &Path,
    weights_source: &str,
) -> Result<Manifest, ExportError> {
    std::fs::create_dir_all(out_dir).map_err(|source| ExportError::Write {
        path: out_dir.into(),
        source,
    })?;
    let io = graph_io(cfg);
    let mut graphs = BTreeMap::new();
    type Build = fn(&ModelConfig, &Weights, Precision) -> (crate::onnx::ModelProto, Vec<String>);
    let builders: [(&str, Build); 3] = [
        ("vision", policy_onnx::vision_graph),
        ("goal", policy_onnx::goal_graph),
        ("step", policy_onnx::step_graph),
    ];
    for (name, build) in builders {
        let (model, _keys) = build(cfg, weights, precision);
        let bytes = model.encode_to_vec();
        drop(model);
        let file = format!("{name}.onnx");
        write_atomic(&out_dir.join(&file), &bytes)?;
        let (inputs, outputs) = io[name].clone();
        graphs.insert(
            name.to_string(),
            GraphEntry {
                file,
                sha256: sha256_hex(&bytes),
                bytes: bytes.len() as u64,
                inputs,
                outputs,
            },
        );
    }
    let manifest = Manifest {
        format: FORMAT.into(),
        format_version: FORMAT_VERSION,
        config: cfg.file.clone(),
        precision,
        weights_source: weights_source.into(),
        preprocessing: Preprocessing {
            image_size: cfg.image_size(),
            image_layout: "uint8 RGB, (1, S, S, 3) HWC".into(),
            resize: "bilinear, half-pixel centres (cv2.INTER_LINEAR), from the camera frame to S×S".into(),
            rgb_mean: RGB_MEAN,
            rgb_std: RGB_STD,
            mask: "uint8 0/1 at S×S, not normalized (resize the mask like the image, then threshold > 0)".into(),
        },
        action_space: ActionSpace {
            button_classes: vpt::BUTTON_CLASSES,
            camera_classes: vpt::CAMERA_CLASSES,
            camera_bins: vpt::CAMERA_BINS,
            camera_maxval_deg: vpt::CAMERA_MAXVAL,
            camera_mu: vpt::CAMERA_MU,
            camera_quantization: "mu_law".into(),
            camera_class: "pitch_bin * 11 + yaw_bin".into(),
            null_camera_class: vpt::NULL_CAMERA_CLASS,
            inventory_button: vpt::INVENTORY_BUTTON,
            prev_action_binary_keys: vpt::BINARY_KEYS.iter().map(|b| b.key().to_string()).collect(),
            interaction_ids: "obj_id = -1 none; interaction rows are obj_id + 1 (ROCKET-2 launch.py SEGMENT_MAPPING: hunt 0, mine 2, use/interact 3, craft 4, switch 5, approach 6, none -1)".into(),
        },
        memory: MemoryLayout {
            blocks: cfg.num_layers(),
            maxlen_tokens: cfg.maxlen(),
            tokens_per_step: cfg.tokens_per_step(),
            hiddim: cfg.hiddim(),
            order: "oldest slot first; each step shifts the window by tokens_per_step".into(),
            initial: "K = V = 0, valid = false at episode start".into(),
        },
        graphs,
    };
    let json = serde_json::to_vec_pretty(&manifest).expect("manifest serializes");
    write_atomic(&out_dir.join(MANIFEST_FILE), &json)?;
    Ok(manifest)
}

impl Manifest {
    /// Read and check `dir/manifest.json`: format, config validity, graph files present with
    /// matching sha256.
    pub fn load(dir: &Path) -> Result<(Self, ModelConfig), ExportError> {
        let path = dir.join(MANIFEST_FILE);
        let merr = |message: String| ExportError::Manifest {
            path: path.clone(),
            message,
        };
        let text = std::fs::read(&path).map_err(|source| ExportError::Read {
            path: path.clone(),
            source,
        })?;
        let m: Manifest =
            serde_json::from_slice(&text).map_err(|e| merr(format!("invalid JSON: {e}")))?;
        if m.format != FORMAT || m.format_version != FORMAT_VERSION {
            return Err(merr(format!(
                "format `{}` v{}, expected `{FORMAT}` v{FORMAT_VERSION}",
                m.format, m.format_version
            )));
        }
        let cfg =
            ModelConfig::validate(m.config.clone(), &path).map_err(|e| merr(e.to_string()))?;
        for name in ["vision", "goal", "step"] {
            let g = m
                .graphs
                .get(name)
                .ok_or_else(|| merr(format!("no `graphs.{name}` entry")))?;
            let file = dir.join(&g.file);
            let bytes = std::fs::read(&file).map_err(|source| ExportError::Read {
                path: file.clone(),
                source,
            })?;
            let got = sha256_hex(&bytes);
            if got != g.sha256 {
                return Err(merr(format!(
                    "{} has sha256 {got}, the manifest says {}",
                    file.display(),
                    g.sha256
                )));
            }
        }
        Ok((m, cfg))
    }
}
