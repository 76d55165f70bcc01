//! Imitation pre-training (`rocket-train il`): behaviour cloning on the scripted expert's
//! demonstrations with ROCKET-2's auxiliary heads, truncated backpropagation through time,
//! AdamW with warmup, gradient clipping, checkpoints that `export` reads, and `--resume`.
//!
//! **Losses**, as ROCKET-2's `train.py` weighs them:
//! `BehaviorCloneCallback(weight=objective_weight = 0.01)` and
//! `PointPredictionCallback(point_weight=0.1, bbox_weight=0.1, exist_weight=0.01)`.
//! * BC: the negative log-likelihood of the expert's button class and camera class. The
//!   camera term counts only where the camera class is not the null class 60, as MineStudio's
//!   `behavior_clone.py` masks it. Each is summed over time and averaged over the batch.
//! * Aux (ROCKET-2's `loss.py`, with these terms, is not in its public repository): BCE with
//!   logits on visibility, and squared error on the centroid (y, x) and the box (x0, y0, x1,
//!   y1), both in [0, 1] and counted only on frames where the target is visible. Each is
//!   summed over time and averaged over the batch.
//! * `--aux-scale K` multiplies the three aux weights by K (BC's stays): with the tiny
//!   presets' from-scratch view ViT the BC gradient dominates and the visibility loss stays
//!   near its prior (docs/TRAINING.md §3).
//! * `--patch-weight W` (ours, not ROCKET-2's; 0 by default: off) adds a dense, goal-
//!   conditioned perception target: a linear head on the resampler's output at each of the
//!   frame's N patch positions (after the patches attended to the goal's cross tokens)
//!   predicts whether the target lies in that patch. The label comes from the stored aux
//!   box: a patch is positive when the target is visible and its box overlaps the patch.
//!   BCE with logits, summed over the patches and over time, averaged over the batch. The
//!   head is training-only: it lives in its own store (`RUN/patch_head.safetensors`), so
//!   `checkpoint.safetensors` keeps exactly the reference keys and `export` is unchanged.
//! * `--stage perception` trains that patch loss alone, on the perception path only (view
//!   and mask ViTs, their token projections, the resampler, the patch head): no recurrent
//!   stack, no BC, so frames are cheap and batches can be large. Its run directory is an
//!   ordinary one, and `il --init` from it (stage `policy`, the default) starts imitation
//!   from the pre-trained perception, taking the patch head along when `--patch-weight`
//!   is on.
//!
//! **tBPTT:** a batch is B windows of `seq_len` steps, cut into chunks of the model's
//! `timesteps`. The memory is carried from chunk to chunk and detached in between. Gradients
//! add up over the chunks, then AdamW steps once.
//!
//! **State on disk** (`RUN/`): `checkpoint.safetensors` (reference key names, what `export
//! --weights` reads), `optimizer.safetensors` (AdamW moments, `m.<key>`/`v.<key>`),
//! `train_state.json` (step, the sampler's RNG, the options), `metrics.jsonl` (one line per
//! logged step), `val.jsonl`, and `plots/*.png` (redrawn as training runs).

pub mod adamw;
pub mod data;
pub mod plot;

use crate::checkpoint;
use crate::model::{PolicyInput, PolicyOutput, PolicyState, Rocket2};
use adamw::AdamW;
use anyhow::{bail, Context, Result};
use data::{Batch, Demos};
use export::model_config::ModelConfig;
use indicatif::{ProgressBar, ProgressStyle};
use rocket_rng::Xoshiro256StarStar;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tch::{nn, Device, Kind, Tensor};

/// ROCKET-2's loss weights (see the module docs).
pub const BC_WEIGHT: f64 = 0.01;
pub const EXIST_WEIGHT: f64 = 0.01;
pub const POINT_WEIGHT: f64 = 0.1;
pub const BBOX_WEIGHT: f64 = 0.1;
/// The training-only patch head's file in a run directory.
pub const PATCH_HEAD_FILE: &str = "patch_head.safetensors";
/// The weights of the loss terms: ROCKET-2's by default ([`LossWeights::default`]), with the
/// patch term (ours) off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LossWeights {
    pub bc: f64,
    pub exist: f64,
    pub point: f64,
    pub bbox: f64,
    /// The per-patch target term (`--patch-weight`); 0: no patch head.
    pub patch: f64,
}

impl Default for LossWeights {
    fn default() -> Self {
        LossWeights {
            bc: BC_WEIGHT,
            exist: EXIST_WEIGHT,
            point: POINT_WEIGHT,
            bbox: BBOX_WEIGHT,
            patch: 0.0,
        }
    }
}

impl LossWeights {
    /// ROCKET-2's weights with the three aux terms multiplied by `scale` (`--aux-scale`).
    pub fn with_aux_scale(scale: f64) -> Self {
        let d = Self::default();
        LossWeights {
            exist: d.exist * scale,
            point: d.point * scale,
            bbox: d.bbox * scale,
            ..d
        }
    }
}

/// What `il` trains.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    /// The policy: BC and every aux loss, through the whole model (tBPTT).
    #[default]
    Policy,
    /// Perception pre-training: the patch loss alone, on the perception path of each frame.
    Perception,
}

/// The camera class of "no camera move".
pub const NULL_CAMERA: i64 = export::vpt::NULL_CAMERA_CLASS as i64;

/// The training options: `rocket-train il`'s flags, saved in `train_state.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, clap::Args)]
pub struct IlOptions {
    /// Demonstration sets (from `rocket-train expert`, with or without `--policy`): repeat
    /// the flag to train on several (DAgger aggregates its rounds this way).
    #[arg(long, required = true)]
    #[serde(deserialize_with = "one_or_many")]
    pub data: Vec<PathBuf>,
    /// Use at most this many frames of each set: whole shards in order, stopping before the
    /// shard that would pass the cap (at least one).
    #[arg(long)]
    #[serde(default)]
    pub max_frames_per_set: Option<usize>,
    /// Start from these weights (a checkpoint or a run directory) with a fresh optimizer,
    /// instead of a fresh model (fine-tuning, DAgger rounds).
    #[arg(long)]
    #[serde(default)]
    pub init: Option<PathBuf>,
    /// Model preset or TOML file.
    #[arg(long, default_value = "rocket2-tiny")]
    pub config: String,
    /// Run directory: checkpoint, optimizer, state, metrics, plots.
    #[arg(long)]
    pub out: PathBuf,
    /// Total optimizer steps (with --resume: the total to reach).
    #[arg(long, default_value_t = 1000)]
    pub steps: u64,
    /// Windows per batch.
    #[arg(long, default_value_t = 16)]
    pub batch: usize,
    /// Steps per window (cut into chunks of the model's timesteps).
    #[arg(long, default_value_t = 32)]
    pub seq_len: usize,
    #[arg(long, default_value_t = 3e-4)]
    pub lr: f64,
    /// Linear warmup steps.
    #[arg(long, default_value_t = 200)]
    pub warmup: u64,
    #[arg(long, default_value_t = 0.001)]
    pub weight_decay: f64,
    /// Global gradient-norm clip.
    #[arg(long, default_value_t = 1.0)]
    pub clip: f64,
    /// Multiplies ROCKET-2's weights of the three aux losses (visibility, centroid, box),
    /// leaving BC's: above 1 makes the perception targets a larger share of the gradient.
    #[arg(long, default_value_t = 1.0)]
    #[serde(default = "one")]
    pub aux_scale: f64,
    /// Weight of the dense per-patch target loss (a training-only head on the resampler's
    /// patch tokens, labels from the aux box; see the module docs). 0 turns it off.
    #[arg(long, default_value_t = 0.0)]
    #[serde(default)]
    pub patch_weight: f64,
    /// `policy`: imitation, the whole model. `perception`: the patch loss alone on the
    /// perception path (needs --patch-weight above 0); `il --init` from such a run.
    #[arg(long, value_enum, default_value_t = Stage::Policy)]
    #[serde(default)]
    pub stage: Stage,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Log metrics every N steps.
    #[arg(long, default_value_t = 10)]
    pub log_every: u64,
    /// Validate (and redraw the plots) every N steps.
    #[arg(long, default_value_t = 200)]
    pub val_every: u64,
    #[arg(long, default_value_t = 200)]
    pub checkpoint_every: u64,
    /// Validation windows per evaluation.
    #[arg(long, default_value_t = 64)]
    pub val_windows: usize,
    /// cpu, cuda or cuda:N.
    #[arg(long, default_value = "cpu")]
    pub device: String,
    #[arg(long)]
    pub quiet: bool,
}

impl Default for IlOptions {
    fn default() -> Self {
        IlOptions {
            data: Vec::new(),
            max_frames_per_set: None,
            init: None,
            config: "rocket2-tiny".into(),
            out: PathBuf::new(),
            steps: 1000,
            batch: 16,
            seq_len: 32,
            lr: 3e-4,
            warmup: 200,
            weight_decay: 0.001,
            clip: 1.0,
            aux_scale: 1.0,
            patch_weight: 0.0,
            stage: Stage::Policy,
            seed: 0,
            log_every: 10,
            val_every: 200,
            checkpoint_every: 200,
            val_windows: 64,
            device: "cpu".into(),
            quiet: false,
        }
    }
}

fn one() -> f64 {
    1.0
}

/// `data` as a list, or as the one path of the runs written before several sets were allowed.
fn one_or_many<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<PathBuf>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum OneOrMany {
        One(PathBuf),
        Many(Vec<PathBuf>),
    }
    Ok(match OneOrMany::deserialize(d)? {
        OneOrMany::One(p) => vec![p],
        OneOrMany::Many(v) => v,
    })
}

/// `train_state.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    pub step: u64,
    pub rng: [u64; 4],
    pub options: IlOptions,
    pub frames_seen: u64,
}

/// The parsed `--device`.
pub fn parse_device(s: &str) -> Result<Device> {
    match s {
        "cpu" => Ok(Device::Cpu),
        "cuda" => {
            if !tch::Cuda::is_available() {
                bail!("--device cuda: this libtorch sees no CUDA device (the CPU build from scripts/setup.sh has none)");
            }
            Ok(Device::Cuda(0))
        }
        other => match other.strip_prefix("cuda:").and_then(|i| i.parse().ok()) {
            Some(i) if tch::Cuda::is_available() => Ok(Device::Cuda(i)),
            _ => bail!("--device {other}: expected cpu, cuda or cuda:N"),
        },
    }
}

/// Losses and accuracies of one chunk.
#[derive(Debug)]
pub struct ChunkLoss {
    pub total: Tensor,
    pub bc: f64,
    pub exist: f64,
    pub point: f64,
    pub bbox: f64,
    /// The per-patch target loss (0 without a patch head).
    pub patch: f64,
    /// (frames where the highest patch logit is a target patch, visible frames counted).
    pub patch_hit: (f64, f64),
    /// (correct, counted) for the button and the camera heads.
    pub buttons: (f64, f64),
    pub camera: (f64, f64),
}

/// Per-patch target labels from aux targets (…, 7): (…, grid²) f32, 1 where the target is
/// visible and its box `[x0, y0, x1, y1]` (in [0, 1], x1 and y1 exclusive) overlaps the
/// patch, in row-major patch order (the view ViT's token order).
pub fn patch_targets(aux: &Tensor, grid: i64) -> Tensor {
    // Box edges in patch units; a box edge on a patch edge does not reach into the next
    // patch (1e-4 of a patch absorbs the rounding of pixel / size).
    let e = 1e-4;
    let g = grid as f64;
    let vis = aux.select(-1, 0).ge(0.5).unsqueeze(-1);
    let x0 = aux.select(-1, 3).unsqueeze(-1) * g;
    let y0 = aux.select(-1, 4).unsqueeze(-1) * g;
    let x1 = aux.select(-1, 5).unsqueeze(-1) * g;
    let y1 = aux.select(-1, 6).unsqueeze(-1) * g;
    let idx = Tensor::arange(grid, (Kind::Float, aux.device()));
    // (…, grid) overlap of the box with each column / row of patches.
    let cols = x0
        .lt_tensor(&(&idx + (1.0 - e)))
        .logical_and(&x1.gt_tensor(&(&idx + e)));
    let rows = y0
        .lt_tensor(&(&idx + (1.0 - e)))
        .logical_and(&y1.gt_tensor(&(&idx + e)));
    let cells = rows
        .unsqueeze(-1)
        .logical_and(&cols.unsqueeze(-2))
        .flatten(-2, -1);
    cells.logical_and(&vis).to_kind(Kind::Float)
}

/// The patch loss of patch logits (B, T, N) against [`patch_targets`] of the batch's aux
/// (summed over patches and time, averaged over the batch), and (frames whose highest patch
/// logit is a target patch, frames that show the target).
fn patch_loss(logits: &Tensor, b: &Batch) -> (Tensor, (f64, f64)) {
    let logits = logits.to_kind(Kind::Float);
    let grid = (logits.size()[2] as f64).sqrt().round() as i64;
    let target = patch_targets(&b.aux, grid);
    let loss = logits
        .binary_cross_entropy_with_logits::<Tensor>(&target, None, None, tch::Reduction::None)
        .sum_dim_intlist(-1, false, Kind::Float);
    let loss = (loss * &b.valid).sum(Kind::Float) / b.valid.size()[0] as f64;
    let seen = b.aux.select(-1, 0) * &b.valid;
    let hit = target
        .gather(-1, &logits.argmax(-1, true), false)
        .squeeze_dim(-1)
        * &seen;
    (
        loss,
        (
            hit.sum(Kind::Float).double_value(&[]),
            seen.sum(Kind::Float).double_value(&[]),
        ),
    )
}

/// The weighted loss of a chunk (see the module docs); `patch_logits` (B, T, N) are the
/// patch head's outputs when [`LossWeights::patch`] is on.
pub fn chunk_loss(
    out: &PolicyOutput,
    patch_logits: Option<&Tensor>,
    b: &Batch,
    w: &LossWeights,
) -> ChunkLoss {
    let valid = &b.valid;
    let nb = valid.size()[0] as f64;
    let lb = out
        .buttons_logp
        .gather(-1, &b.label_buttons.unsqueeze(-1), false)
        .squeeze_dim(-1);
    let lc = out
        .camera_logp
        .gather(-1, &b.label_camera.unsqueeze(-1), false)
        .squeeze_dim(-1);
    let cam_mask = b.label_camera.ne(NULL_CAMERA).to_kind(Kind::Float) * valid;
    let bc = -((&lb * valid).sum(Kind::Float) + (&lc * &cam_mask).sum(Kind::Float)) / nb;
    let aux = out.aux_vis.to_kind(Kind::Float);
    let vis = b.aux.select(-1, 0);
    let exist = aux
        .select(-1, 0)
        .binary_cross_entropy_with_logits::<Tensor>(&vis, None, None, tch::Reduction::None);
    let exist = (exist * valid).sum(Kind::Float) / nb;
    let seen = &vis * valid;
    let sq = |a: i64, n: i64| -> Tensor {
        let d = aux.narrow(-1, a, n) - b.aux.narrow(-1, a, n);
        ((&d * &d).sum_dim_intlist(-1, false, Kind::Float) * &seen).sum(Kind::Float) / nb
    };
    let point = sq(1, 2);
    let bbox = sq(3, 4);
    let mut total = &bc * w.bc + &exist * w.exist + &point * w.point + &bbox * w.bbox;
    let (mut patch_v, mut patch_hit) = (0.0, (0.0, 0.0));
    if let Some(logits) = patch_logits {
        let (patch, hit) = patch_loss(logits, b);
        total += &patch * w.patch;
        patch_v = patch.double_value(&[]);
        patch_hit = hit;
    }
    let acc = |logp: &Tensor, label: &Tensor, mask: &Tensor| -> (f64, f64) {
        let hit = logp.argmax(-1, false).eq_tensor(label).to_kind(Kind::Float) * mask;
        (
            hit.sum(Kind::Float).double_value(&[]),
            mask.sum(Kind::Float).double_value(&[]),
        )
    };
    ChunkLoss {
        bc: bc.double_value(&[]),
        exist: exist.double_value(&[]),
        point: point.double_value(&[]),
        bbox: bbox.double_value(&[]),
        patch: patch_v,
        patch_hit,
        buttons: acc(&out.buttons_logp, &b.label_buttons, valid),
        camera: acc(&out.camera_logp, &b.label_camera, &cam_mask),
        total,
    }
}

/// Forward one chunk with the carried memory; with a patch head, also its logits (B, T, N).
pub fn forward_chunk(
    model: &Rocket2,
    patch_head: Option<&nn::Linear>,
    b: &Batch,
    state: &mut PolicyState,
) -> (PolicyOutput, Option<Tensor>) {
    use tch::nn::Module;
    let cross = model.encode_goal(&b.goal_image, &b.goal_mask);
    let input = PolicyInput {
        image: &b.image,
        obj_id: &b.obj_id,
        prev_buttons: &b.prev_buttons,
        prev_camera: &b.prev_camera,
    };
    match patch_head {
        None => (model.forward(&input, &cross, state), None),
        Some(head) => {
            let (out, patches) = model.forward_with_patches(&input, &cross, state);
            (out, Some(head.forward(&patches).squeeze_dim(-1)))
        }
    }
}

/// The training-only per-patch target head (hiddim → 1) under `aux_patch_head` of its own
/// store (see the module docs).
pub fn patch_head(vs: &nn::VarStore, hiddim: usize) -> nn::Linear {
    nn::linear(
        vs.root() / "aux_patch_head",
        hiddim as i64,
        1,
        Default::default(),
    )
}

/// Detach the memory between chunks (tBPTT).
pub fn detach(state: &mut PolicyState) {
    for s in &mut state.blocks {
        s.k = s.k.detach();
        s.v = s.v.detach();
        s.valid = s.valid.detach();
    }
}

/// Summed metrics over the chunks of a batch.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Metrics {
    pub step: u64,
    pub loss: f64,
    pub bc: f64,
    pub exist: f64,
    pub point: f64,
    pub bbox: f64,
    /// The per-patch target loss and the share of visible frames whose highest patch logit
    /// is a target patch (0 without `--patch-weight`).
    #[serde(default)]
    pub patch: f64,
    #[serde(default)]
    pub patch_hit: f64,
    pub button_acc: f64,
    pub camera_acc: f64,
    pub lr: f64,
    pub grad_norm: f64,
    pub frames_per_s: f64,
    pub frames_seen: u64,
}

/// Runs the batch through the model chunk by chunk; with `train`, accumulates gradients.
/// `patch_head` is needed when `w.patch` is on and ignored otherwise.
pub fn run_batch(
    model: &Rocket2,
    patch_head: Option<&nn::Linear>,
    cfg: &ModelConfig,
    b: &Batch,
    device: Device,
    train: bool,
    w: &LossWeights,
) -> Metrics {
    let t_len = b.valid.size()[1];
    let chunk = (cfg.file.timesteps as i64).min(t_len);
    let mut state =
        PolicyState::initial_kind(cfg, b.valid.size()[0] as usize, device, model.kind());
    let mut m = Metrics::default();
    let (mut bh, mut bn, mut ch, mut cn) = (0.0, 0.0, 0.0, 0.0);
    let (mut ph, mut pn) = (0.0, 0.0);
    let patch_head = patch_head.filter(|_| w.patch > 0.0);
    let mut t0 = 0;
    while t0 < t_len {
        let len = chunk.min(t_len - t0);
        let c = b.chunk(t0, len);
        let (out, patch_logits) = forward_chunk(model, patch_head, &c, &mut state);
        let l = chunk_loss(&out, patch_logits.as_ref(), &c, w);
        if train {
            l.total.backward();
        }
        m.loss += l.total.double_value(&[]);
        m.bc += l.bc;
        m.exist += l.exist;
        m.point += l.point;
        m.bbox += l.bbox;
        m.patch += l.patch;
        ph += l.patch_hit.0;
        pn += l.patch_hit.1;
        bh += l.buttons.0;
        bn += l.buttons.1;
        ch += l.camera.0;
        cn += l.camera.1;
        detach(&mut state);
        t0 += len;
    }
    m.button_acc = bh / bn.max(1.0);
    m.camera_acc = ch / cn.max(1.0);
    m.patch_hit = ph / pn.max(1.0);
    m
}

/// A batch of `--stage perception`: every frame of every window through the perception path
/// alone (goal encoding, view tokens, the resampler's patch tokens, the patch head), the
/// patch loss summed over patches and frames, averaged over the windows; with `train`,
/// accumulates gradients.
pub fn perception_batch(
    model: &Rocket2,
    patch_head: &nn::Linear,
    b: &Batch,
    train: bool,
    w: &LossWeights,
) -> Metrics {
    use tch::nn::Module;
    let cross = model.encode_goal(&b.goal_image, &b.goal_mask);
    let (_, patches) = model.view_tokens_and_patches(&b.image, &cross);
    let logits = patch_head.forward(&patches).squeeze_dim(-1);
    let (patch, (hit, seen)) = patch_loss(&logits, b);
    let total = &patch * w.patch;
    if train {
        total.backward();
    }
    Metrics {
        loss: total.double_value(&[]),
        patch: patch.double_value(&[]),
        patch_hit: hit / seen.max(1.0),
        ..Metrics::default()
    }
}

/// Appends one JSON line to `path` (created if missing).
pub(crate) fn append_jsonl(path: &Path, value: &impl Serialize) -> Result<()> {
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .with_context(|| format!("opening {}", path.display()))?;
    writeln!(f, "{}", serde_json::to_string(value)?)
        .with_context(|| format!("writing {}", path.display()))
}

/// Writes `bytes` to a temp file beside `path`, then renames it over `path`.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming into {}", path.display()))
}

/// Saves weights, the patch head's store if there is one, optimizer and state (each file
/// written then renamed; the state last).
pub fn save_run(
    out: &Path,
    vs: &nn::VarStore,
    head: Option<&nn::VarStore>,
    opt: &AdamW,
    st: &TrainState,
) -> Result<()> {
    checkpoint::save(vs, out.join("checkpoint.safetensors"))?;
    if let Some(head) = head {
        checkpoint::save(head, out.join(PATCH_HEAD_FILE))?;
    }
    opt.save(&out.join("optimizer.safetensors"))?;
    write_atomic(
        &out.join("train_state.json"),
        (serde_json::to_string_pretty(st)? + "\n").as_bytes(),
    )
}

/// `rocket-train il`. Returns the last logged metrics.
pub fn train(opts: &IlOptions, resume: bool) -> Result<Metrics> {
    if opts.data.is_empty() {
        bail!("--data: expected at least one demonstration set");
    }
    for d in &opts.data {
        data::check_data_dir(d)?;
    }
    if opts.max_frames_per_set == Some(0) {
        bail!("--max-frames-per-set must be at least 1");
    }
    if opts.batch == 0 || opts.seq_len == 0 || opts.steps == 0 {
        bail!("--batch, --seq-len and --steps must be at least 1");
    }
    if opts.log_every == 0 || opts.val_every == 0 || opts.checkpoint_every == 0 {
        bail!("--log-every, --val-every and --checkpoint-every must be at least 1");
    }
    if !(opts.lr.is_finite() && opts.lr > 0.0) {
        bail!("--lr {}: expected a positive learning rate", opts.lr);
    }
    if !(opts.aux_scale.is_finite() && opts.aux_scale >= 0.0) {
        bail!(
            "--aux-scale {}: expected a finite scale of at least 0",
            opts.aux_scale
        );
    }
    if !(opts.patch_weight.is_finite() && opts.patch_weight >= 0.0) {
        bail!(
            "--patch-weight {}: expected a finite weight of at least 0",
            opts.patch_weight
        );
    }
    if opts.stage == Stage::Perception && opts.patch_weight <= 0.0 {
        bail!("--stage perception trains the patch loss alone: give --patch-weight above 0");
    }
    let weights = LossWeights {
        patch: opts.patch_weight,
        ..LossWeights::with_aux_scale(opts.aux_scale)
    };
    let device = parse_device(&opts.device)?;
    let cfg = ModelConfig::preset_or_file(&opts.config)?;
    let demos = Demos::load_sets(&opts.data, opts.max_frames_per_set)?;
    if demos.image_size != cfg.image_size() {
        bail!(
            "--data {}: frames are {}×{} but --config {} takes {}×{}",
            opts.data[0].display(),
            demos.image_size,
            demos.image_size,
            opts.config,
            cfg.image_size(),
            cfg.image_size()
        );
    }
    std::fs::create_dir_all(opts.out.join("plots"))
        .with_context(|| format!("creating {}", opts.out.display()))?;
    tch::manual_seed(opts.seed as i64);
    let mut vs = nn::VarStore::new(device);
    let model = Rocket2::new(&vs, &cfg);
    // The patch head's own store, so the checkpoint keeps only the reference keys.
    let mut head_vs = nn::VarStore::new(device);
    let head = (weights.patch > 0.0).then(|| patch_head(&head_vs, cfg.hiddim()));
    let mut opt = AdamW::new_stores(&[&vs, &head_vs], opts.weight_decay)?;
    let head_path = opts.out.join(PATCH_HEAD_FILE);
    let state_path = opts.out.join("train_state.json");
    let (mut step, mut rng, mut frames_seen) = if resume {
        let text = std::fs::read_to_string(&state_path)
            .with_context(|| format!("--resume: reading {}", state_path.display()))?;
        let st: TrainState = serde_json::from_str(&text).with_context(|| {
            format!("--resume: {} is not a training state", state_path.display())
        })?;
        let sd = checkpoint::StateDict::read(opts.out.join("checkpoint.safetensors"))?;
        checkpoint::load_into(&mut vs, &sd)?;
        if head.is_some() {
            let hd = checkpoint::StateDict::read(&head_path).with_context(|| {
                format!(
                    "--resume with --patch-weight: reading {}",
                    head_path.display()
                )
            })?;
            checkpoint::load_into(&mut head_vs, &hd)?;
        }
        opt.load(&opts.out.join("optimizer.safetensors"), &vs)?;
        let rng = Xoshiro256StarStar::from_state(st.rng)
            .with_context(|| format!("{}: the sampler state is all zeros", state_path.display()))?;
        (st.step, rng, st.frames_seen)
    } else {
        if state_path.exists() {
            bail!(
                "{} already holds a run; pass --resume to continue it or choose a new --out",
                opts.out.display()
            );
        }
        if let Some(init) = &opts.init {
            let w = if init.is_dir() {
                init.join("checkpoint.safetensors")
            } else {
                init.clone()
            };
            let sd = checkpoint::StateDict::read(&w)
                .with_context(|| format!("--init {}", init.display()))?;
            checkpoint::load_into(&mut vs, &sd).with_context(|| {
                format!(
                    "--init {}: not a {} checkpoint",
                    init.display(),
                    opts.config
                )
            })?;
            // A run with a patch head (a perception stage) hands it on.
            let from = init.join(PATCH_HEAD_FILE);
            if head.is_some() && init.is_dir() && from.exists() {
                let hd = checkpoint::StateDict::read(&from)
                    .with_context(|| format!("--init {}", init.display()))?;
                checkpoint::load_into(&mut head_vs, &hd)
                    .with_context(|| format!("--init {}", from.display()))?;
            }
        }
        (0, Xoshiro256StarStar::new(opts.seed), 0)
    };
    let bar = if opts.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(opts.steps)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} il [{bar:30}] {pos}/{len} steps  eta {eta}  {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_position(step);
    let val = demos.val_batches(opts.val_windows, opts.batch, opts.seq_len, device)?;
    let mut last = Metrics::default();
    let mut window = Instant::now();
    let mut window_frames = 0u64;
    let mut history: Vec<Metrics> = plot::read_history(&opts.out.join("metrics.jsonl"));
    // One batch of the chosen stage (a perception stage always has its head: checked above).
    let batch_step = |b: &Batch, train: bool| match (opts.stage, head.as_ref()) {
        (Stage::Perception, Some(h)) => perception_batch(&model, h, b, train, &weights),
        _ => run_batch(&model, head.as_ref(), &cfg, b, device, train, &weights),
    };
    while step < opts.steps {
        let b = demos.sample(&mut rng, opts.batch, opts.seq_len, device)?;
        opt.zero_grad();
        let mut m = batch_step(&b, true);
        let lr = opts.lr * ((step + 1) as f64 / opts.warmup.max(1) as f64).min(1.0);
        m.grad_norm = opt.clip_grad_norm(opts.clip);
        opt.step(lr);
        step += 1;
        frames_seen += b.steps as u64;
        window_frames += b.steps as u64;
        m.step = step;
        m.lr = lr;
        m.frames_seen = frames_seen;
        if step % opts.log_every == 0 || step == opts.steps {
            m.frames_per_s = window_frames as f64 / window.elapsed().as_secs_f64();
            window = Instant::now();
            window_frames = 0;
            append_jsonl(&opts.out.join("metrics.jsonl"), &m)?;
            bar.set_message(if opts.stage == Stage::Perception {
                format!(
                    "loss {:.4} patch {:.2} hit {:.2} {:.0} frames/s",
                    m.loss, m.patch, m.patch_hit, m.frames_per_s
                )
            } else {
                format!(
                    "loss {:.4} bc {:.2} acc {:.2}/{:.2} {:.0} frames/s",
                    m.loss, m.bc, m.button_acc, m.camera_acc, m.frames_per_s
                )
            });
            history.push(m.clone());
            last = m;
        }
        if (step % opts.val_every == 0 || step == opts.steps) && !val.is_empty() {
            let _g = tch::no_grad_guard();
            let mut v = Metrics {
                step,
                ..Metrics::default()
            };
            for vb in &val {
                let r = batch_step(vb, false);
                let k = 1.0 / val.len() as f64;
                v.loss += r.loss * k;
                v.bc += r.bc * k;
                v.exist += r.exist * k;
                v.point += r.point * k;
                v.bbox += r.bbox * k;
                v.patch += r.patch * k;
                v.patch_hit += r.patch_hit * k;
                v.button_acc += r.button_acc * k;
                v.camera_acc += r.camera_acc * k;
            }
            append_jsonl(&opts.out.join("val.jsonl"), &v)?;
            let vals = plot::read_history(&opts.out.join("val.jsonl"));
            plot::training_plots(&opts.out.join("plots"), &history, &vals)?;
        }
        if step % opts.checkpoint_every == 0 || step == opts.steps {
            let st = TrainState {
                step,
                rng: rng.state(),
                options: opts.clone(),
                frames_seen,
            };
            save_run(&opts.out, &vs, head.as_ref().map(|_| &head_vs), &opt, &st)?;
        }
        bar.set_position(step);
    }
    bar.finish_and_clear();
    Ok(last)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aux_scale_multiplies_the_aux_weights_only() {
        assert_eq!(LossWeights::with_aux_scale(1.0), LossWeights::default());
        let w = LossWeights::with_aux_scale(10.0);
        assert_eq!(w.bc, BC_WEIGHT);
        assert!((w.exist - 10.0 * EXIST_WEIGHT).abs() < 1e-15);
        assert!((w.point - 10.0 * POINT_WEIGHT).abs() < 1e-15);
        assert!((w.bbox - 10.0 * BBOX_WEIGHT).abs() < 1e-15);
    }

    /// `patch_targets` against a naive reference in integer pixels: a patch is positive when
    /// the target is visible and the box's pixels `[x0, x1) × [y0, y1)` share one with it.
    #[test]
    fn patch_targets_match_a_naive_pixel_overlap() {
        let (size, patch) = (96i64, 16i64);
        let grid = size / patch;
        let mut rng = rocket_rng::Xoshiro256StarStar::new(7);
        let mut rows = Vec::new();
        let mut want = Vec::new();
        for i in 0..400 {
            let mut r = |n: i64| (rng.next_u64() % n as u64) as i64;
            let (x0, y0) = (r(size), r(size));
            // Boxes of 1 pixel up to the frame, many with edges on patch edges.
            let (x1, y1) = if i % 4 == 0 {
                ((x0 / patch + 1) * patch, (y0 / patch + 1) * patch)
            } else {
                (x0 + 1 + r(size - x0), y0 + 1 + r(size - y0))
            };
            let visible = i % 5 != 0;
            let f = |v: i64| v as f32 / size as f32;
            rows.extend_from_slice(&[visible as i32 as f32, 0.5, 0.5, f(x0), f(y0), f(x1), f(y1)]);
            for pr in 0..grid {
                for pc in 0..grid {
                    let hit = visible
                        && x0 < (pc + 1) * patch
                        && x1 > pc * patch
                        && y0 < (pr + 1) * patch
                        && y1 > pr * patch;
                    want.push(hit as i32 as f32);
                }
            }
        }
        let aux = Tensor::from_slice(&rows).view([400, 7]);
        let got = patch_targets(&aux, grid);
        assert_eq!(got.size(), vec![400, grid * grid]);
        let got: Vec<f32> = Vec::try_from(got.flatten(0, -1)).unwrap();
        assert_eq!(got, want);
        // Shapes with a time axis keep it: (B, T, 7) → (B, T, N).
        assert_eq!(
            patch_targets(&aux.view([20, 20, 7]), grid).size(),
            vec![20, 20, grid * grid]
        );
    }

    #[test]
    fn options_read_one_data_path_or_several() {
        let mut v = serde_json::to_value(IlOptions {
            data: vec!["a".into(), "b".into()],
            ..IlOptions::default()
        })
        .unwrap();
        let o: IlOptions = serde_json::from_value(v.clone()).unwrap();
        assert_eq!(o.data, vec![PathBuf::from("a"), PathBuf::from("b")]);
        // A run written before several sets were allowed: one path, no cap, no init.
        let m = v.as_object_mut().unwrap();
        m.insert("data".into(), "old/demos".into());
        m.remove("max_frames_per_set");
        m.remove("init");
        m.remove("aux_scale");
        m.remove("patch_weight");
        let o: IlOptions = serde_json::from_value(v).unwrap();
        assert_eq!(o.data, vec![PathBuf::from("old/demos")]);
        assert_eq!(o.aux_scale, 1.0);
        assert_eq!(o.patch_weight, 0.0);
        assert_eq!((o.max_frames_per_set, o.init), (None, None));
    }
}
