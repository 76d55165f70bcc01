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
//! * `--scene-weight W` (ours; 0 by default: off) adds a dense, *unconditioned* perception
//!   target that only a simulator gives: a linear head on the view ViT's own patch features
//!   of every frame predicts which scene classes (`rocket_tasks::demo::scene_class`: block
//!   types, mob kinds, arrows) show in that patch, multi-label, from the id buffer of the
//!   frame (the demonstrations' `scene` tensor). Every object of the frame is labelled, not
//!   just the target: ~36 × 45 labels a frame. BCE with logits, summed over the patches, the
//!   classes and time, averaged over the batch. Its head is training-only too (the same
//!   `RUN/patch_head.safetensors`, key `aux_scene_head`). Its metric `scene_f1` is the F1
//!   at logit 0 over the (patch, class) pairs of the task-object classes
//!   (`rocket_tasks::demo::SCENE_OBJECTS`).
//! * `--stage perception` trains the patch and/or scene losses alone, on the perception path only (view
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
/// The training-only aux heads' file in a run directory (patch and scene heads).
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
    /// The per-patch scene-class term (`--scene-weight`); 0: no scene head.
    pub scene: f64,
    /// The factor on the BC terms of the steps whose button label presses attack or use
    /// (`--act-weight`, ours); 1: every step alike, as ROCKET-2.
    pub act: f64,
}

impl Default for LossWeights {
    fn default() -> Self {
        LossWeights {
            bc: BC_WEIGHT,
            exist: EXIST_WEIGHT,
            point: POINT_WEIGHT,
            bbox: BBOX_WEIGHT,
            patch: 0.0,
            scene: 0.0,
            act: 1.0,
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
    /// Perception pre-training: the patch and/or scene losses alone, on the perception path
    /// of each frame (the view ViT alone when only the scene loss is on).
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
    /// With --init from a run at a coarser patch size over the same frame (16 → 8 pixels):
    /// resample its ViT patch kernels and position embeddings to this model's grid
    /// (`checkpoint::resample_patches`) instead of refusing the mis-shaped keys.
    #[arg(long, requires = "init")]
    #[serde(default)]
    pub resample_patches: bool,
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
    /// Multiplies the visibility loss's weight alone, on top of `--aux-scale`: the term
    /// through which `--goal-negatives` teaches the goal, without also weighting the
    /// centroid and box more.
    #[arg(long, default_value_t = 1.0)]
    #[serde(default = "one")]
    pub vis_scale: f64,
    /// Weight of the dense per-patch target loss (a training-only head on the resampler's
    /// patch tokens, labels from the aux box; see the module docs). 0 turns it off.
    #[arg(long, default_value_t = 0.0)]
    #[serde(default)]
    pub patch_weight: f64,
    /// Weight of the dense per-patch scene-class loss (a training-only head on the view
    /// ViT's patch features, labels from the frames' id buffers: the demonstrations' `scene`
    /// tensor; see the module docs). 0 turns it off.
    #[arg(long, default_value_t = 0.0)]
    #[serde(default)]
    pub scene_weight: f64,
    /// Multiplies the BC loss of the steps whose expert label presses attack or use: the
    /// family's action at the target (break, interact, the hunts, archery), a small share of
    /// the labels, after the walk. 1 weighs every step alike (ROCKET-2).
    #[arg(long, default_value_t = 1.0)]
    #[serde(default = "one")]
    pub act_weight: f64,
    /// Goal dropout: the share of training windows shown the unconditioned goal (zero goal
    /// image and mask, obj_id −1; ROCKET-2's frames outside every segment), so that
    /// classifier-free guidance (`eval --cfg-scale`, `edge-run --cfg-scale`) has a trained
    /// second pass to subtract. 0: off. Validation windows keep their goals.
    #[arg(long, default_value_t = 0.0)]
    #[serde(default)]
    pub goal_dropout: f64,
    /// Goal negatives: the share of training windows shown the goal of a window from
    /// another task (the object its mask marks, one of that task's entities, is not in
    /// this window's scene), with
    /// "not in view" as their visibility target on every step and no BC loss. A loss only a
    /// policy that reads its goal can meet (docs/TRAINING.md §4, item 12); its weight is the
    /// visibility loss's (`--aux-scale` and `--vis-scale` scale it). The logged training BC
    /// is then over fewer windows (it stays a mean over all of them); validation's is not.
    /// 0: off. Validation windows keep their goals, and validation reports `neg_vis_p`
    /// either way.
    #[arg(long, default_value_t = 0.0)]
    #[serde(default)]
    pub goal_negatives: f64,
    /// `policy`: imitation, the whole model. `perception`: the patch and/or scene losses
    /// alone on the perception path (needs --patch-weight or --scene-weight above 0);
    /// `il --init` from such a run.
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
            resample_patches: false,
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
            vis_scale: 1.0,
            patch_weight: 0.0,
            scene_weight: 0.0,
            act_weight: 1.0,
            goal_dropout: 0.0,
            goal_negatives: 0.0,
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
    /// The BC NLL summed over the chunk's steps, mean over windows; with `--act-weight` the
    /// attack / use steps count that many times here too.
    pub bc: f64,
    pub exist: f64,
    pub point: f64,
    pub bbox: f64,
    /// The per-patch target loss (0 without a patch head).
    pub patch: f64,
    /// (frames where the highest patch logit is a target patch, visible frames counted).
    pub patch_hit: (f64, f64),
    /// The scene-class loss (0 without a scene head).
    pub scene: f64,
    /// (true positives, false positives, false negatives) on the task-object classes.
    pub scene_counts: (f64, f64, f64),
    /// (sum of the predicted visibility, frames) over the frames whose target is visible.
    pub vis_p: (f64, f64),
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

/// Per-patch scene-class targets (…, N, C) f32 from scene-cell bit sets (…, cells) i64
/// (`rocket_tasks::demo::scene_cells`, row-major cells of `SCENE_CELL` pixels): a class is
/// on in a patch when any cell the patch covers shows it. `grid` patches a side; the cell
/// grid must be a multiple of it.
pub fn scene_targets(scene: &Tensor, grid: i64) -> Tensor {
    use rocket_tasks::demo::SCENE_CLASSES;
    let c = SCENE_CLASSES as i64;
    let pow: Vec<i64> = (0..c).map(|k| 1i64 << k).collect();
    let pow = Tensor::from_slice(&pow).to_device(scene.device());
    let mut lead = scene.size();
    let cells = lead.pop().expect("a cell dimension");
    let gc = (cells as f64).sqrt().round() as i64;
    let f = gc / grid;
    let on = scene
        .unsqueeze(-1)
        .bitwise_and_tensor(&pow)
        .ne(0)
        .to_kind(Kind::Float); // (…, cells, C)
    let mut shape = lead.clone();
    shape.extend_from_slice(&[grid, f, grid, f, c]);
    let k = lead.len() as i64;
    let pooled = on.reshape(shape.as_slice()).amax([k + 1, k + 3], false);
    let mut out = lead;
    out.extend_from_slice(&[grid * grid, c]);
    pooled.reshape(out.as_slice())
}

/// The scene loss of scene logits (B, T, N, C) against [`scene_targets`] of the batch
/// (summed over patches, classes and time, averaged over the batch), and (tp, fp, fn) at
/// logit 0 on the task-object classes.
fn scene_loss(logits: &Tensor, b: &Batch) -> Result<(Tensor, (f64, f64, f64))> {
    use rocket_tasks::demo::{SCENE_CLASSES, SCENE_OBJECTS};
    let Some(scene) = &b.scene else {
        bail!("the scene loss needs demonstrations with scene labels");
    };
    let logits = logits.to_kind(Kind::Float);
    let grid = (logits.size()[2] as f64).sqrt().round() as i64;
    let target = scene_targets(scene, grid);
    let loss = logits
        .binary_cross_entropy_with_logits::<Tensor>(&target, None, None, tch::Reduction::None)
        .sum_dim_intlist([-1, -2].as_slice(), false, Kind::Float);
    let loss = (loss * &b.valid).sum(Kind::Float) / b.valid.size()[0] as f64;
    let objects: Vec<f32> = (0..SCENE_CLASSES)
        .map(|k| ((SCENE_OBJECTS >> k) & 1) as f32)
        .collect();
    let mask = Tensor::from_slice(&objects).to_device(logits.device())
        * b.valid.unsqueeze(-1).unsqueeze(-1);
    let pred = logits.gt(0.0).to_kind(Kind::Float);
    let sum = |t: Tensor| (t * &mask).sum(Kind::Float).double_value(&[]);
    let tp = sum(&pred * &target);
    let fp = sum(&pred * (1.0 - &target));
    let fn_ = sum((1.0 - &pred) * &target);
    Ok((loss, (tp, fp, fn_)))
}

/// F1 of (tp, fp, fn) counts; 0 when there is nothing to count.
pub fn f1(c: (f64, f64, f64)) -> f64 {
    let d = 2.0 * c.0 + c.1 + c.2;
    if d > 0.0 {
        2.0 * c.0 / d
    } else {
        0.0
    }
}

/// The weighted loss of a chunk (see the module docs); `patch_logits` (B, T, N) are the
/// patch head's outputs when [`LossWeights::patch`] is on, `scene_logits` (B, T, N, C) the
/// scene head's when [`LossWeights::scene`] is.
pub fn chunk_loss(
    out: &PolicyOutput,
    patch_logits: Option<&Tensor>,
    scene_logits: Option<&Tensor>,
    b: &Batch,
    w: &LossWeights,
) -> Result<ChunkLoss> {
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
    // Per-step BC weight: `w.act` on the steps whose label presses attack or use, else 1.
    // Goal negatives (`Batch::negative_goals`) have no BC term: `bc_keep` is 0 there.
    let step_w = valid * &b.bc_keep * (&b.label_act * (w.act - 1.0) + 1.0);
    let cam_mask = b.label_camera.ne(NULL_CAMERA).to_kind(Kind::Float) * &step_w;
    let bc = -((&lb * &step_w).sum(Kind::Float) + (&lc * &cam_mask).sum(Kind::Float)) / nb;
    let aux = out.aux_vis.to_kind(Kind::Float);
    let vis = b.aux.select(-1, 0);
    let exist = aux
        .select(-1, 0)
        .binary_cross_entropy_with_logits::<Tensor>(&vis, None, None, tch::Reduction::None);
    let exist = (exist * valid).sum(Kind::Float) / nb;
    let seen = &vis * valid;
    let vis_p = (
        (aux.select(-1, 0).sigmoid() * &seen)
            .sum(Kind::Float)
            .double_value(&[]),
        seen.sum(Kind::Float).double_value(&[]),
    );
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
    let (mut scene_v, mut scene_counts) = (0.0, (0.0, 0.0, 0.0));
    if let Some(logits) = scene_logits {
        let (scene, counts) = scene_loss(logits, b)?;
        total += &scene * w.scene;
        scene_v = scene.double_value(&[]);
        scene_counts = counts;
    }
    let acc = |logp: &Tensor, label: &Tensor, mask: &Tensor| -> (f64, f64) {
        let hit = logp.argmax(-1, false).eq_tensor(label).to_kind(Kind::Float) * mask;
        (
            hit.sum(Kind::Float).double_value(&[]),
            mask.sum(Kind::Float).double_value(&[]),
        )
    };
    Ok(ChunkLoss {
        bc: bc.double_value(&[]),
        exist: exist.double_value(&[]),
        point: point.double_value(&[]),
        bbox: bbox.double_value(&[]),
        patch: patch_v,
        patch_hit,
        scene: scene_v,
        scene_counts,
        vis_p,
        buttons: acc(&out.buttons_logp, &b.label_buttons, &(valid * &b.bc_keep)),
        camera: acc(&out.camera_logp, &b.label_camera, &cam_mask),
        total,
    })
}

/// The training-only aux heads (see the module docs), in their own store.
pub struct AuxHeads {
    /// hiddim → 1 on the resampler's patch tokens (`--patch-weight`).
    pub patch: Option<nn::Linear>,
    /// view ViT width → scene classes on the view ViT's patch features (`--scene-weight`).
    pub scene: Option<nn::Linear>,
}

impl AuxHeads {
    /// No heads.
    pub fn none() -> Self {
        AuxHeads {
            patch: None,
            scene: None,
        }
    }

    /// The heads whose weights in `w` are on, in `vs`.
    pub fn new(vs: &nn::VarStore, cfg: &ModelConfig, w: &LossWeights) -> Self {
        AuxHeads {
            patch: (w.patch > 0.0).then(|| patch_head(vs, cfg.hiddim())),
            scene: (w.scene > 0.0).then(|| scene_head(vs, cfg.file.view_backbone.embed_dim)),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.patch.is_none() && self.scene.is_none()
    }
}

/// Forward one chunk with the carried memory; with a patch head, also its logits (B, T, N),
/// with a scene head its logits (B, T, N, C).
pub fn forward_chunk(
    model: &Rocket2,
    patch_head: Option<&nn::Linear>,
    scene_head: Option<&nn::Linear>,
    b: &Batch,
    state: &mut PolicyState,
) -> (PolicyOutput, Option<Tensor>, Option<Tensor>) {
    use tch::nn::Module;
    let cross = model.encode_goal(&b.goal_image, &b.goal_mask);
    let input = PolicyInput {
        image: &b.image,
        obj_id: &b.obj_id,
        prev_buttons: &b.prev_buttons,
        prev_camera: &b.prev_camera,
    };
    if patch_head.is_none() && scene_head.is_none() {
        return (model.forward(&input, &cross, state), None, None);
    }
    let (out, patches, feats) = model.forward_with_patches(&input, &cross, state);
    let patch = patch_head.map(|h| h.forward(&patches).squeeze_dim(-1));
    let scene = scene_head.map(|h| scene_logits(h, &feats, &b.image));
    (out, patch, scene)
}

/// The scene head on view features (B·T, N, D) of frames (B, T, …) → (B, T, N, C).
fn scene_logits(head: &nn::Linear, feats: &Tensor, image: &Tensor) -> Tensor {
    use tch::nn::Module;
    let (b, t) = (image.size()[0], image.size()[1]);
    let n = feats.size()[1];
    head.forward(feats).view([b, t, n, -1])
}

/// The training-only scene head (view width → scene classes) under `aux_scene_head`.
pub fn scene_head(vs: &nn::VarStore, view_dim: usize) -> nn::Linear {
    nn::linear(
        vs.root() / "aux_scene_head",
        view_dim as i64,
        rocket_tasks::demo::SCENE_CLASSES as i64,
        Default::default(),
    )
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

/// Copies into `vs` the variables that `sd` holds with the same shape, leaving the others as
/// initialised (a head the earlier run did not have); an error if none matches.
fn load_present(vs: &nn::VarStore, sd: &checkpoint::StateDict) -> Result<()> {
    let mut n = 0;
    tch::no_grad(|| {
        for (name, var) in vs.variables() {
            if let Some(t) = sd.tensors.get(&name) {
                if t.size() == var.size() {
                    let mut var = var.shallow_clone();
                    var.copy_(&t.to_device(var.device()).to_kind(var.kind()));
                    n += 1;
                }
            }
        }
    });
    if n == 0 {
        bail!("none of this run's aux-head variables is in the file");
    }
    Ok(())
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
    /// The scene-class loss and its F1 on the task-object classes (0 without
    /// `--scene-weight`).
    #[serde(default)]
    pub scene: f64,
    #[serde(default)]
    pub scene_f1: f64,
    /// The mean predicted visibility (sigmoid of the visibility logit) over the frames
    /// whose target is in view.
    #[serde(default)]
    pub vis_p: f64,
    /// The frames `vis_p` is over.
    #[serde(default)]
    pub vis_frames: f64,
    /// Validation only: the same frames' mean predicted visibility when each window is
    /// shown the goal of a window from another task (`Batch::take_goals`), whose object is
    /// not in its world. A policy that reads its goal says "not in view" there: the gap to
    /// `vis_p` is how well it tells its own goal's object from another's.
    #[serde(default)]
    pub neg_vis_p: f64,
    /// The frames `neg_vis_p` is over: 0 when no validation window had another task's goal
    /// in its batch to be shown (then `neg_vis_p` is 0 and means nothing).
    #[serde(default)]
    pub neg_frames: f64,
    /// Training only: the windows made goal negatives (`--goal-negatives`) since the
    /// previous logged line.
    #[serde(default)]
    pub negatives: f64,
    pub button_acc: f64,
    pub camera_acc: f64,
    pub lr: f64,
    pub grad_norm: f64,
    pub frames_per_s: f64,
    pub frames_seen: u64,
}

/// Runs the batch through the model chunk by chunk; with `train`, accumulates gradients.
/// A head of `heads` counts only when its weight in `w` is on.
pub fn run_batch(
    model: &Rocket2,
    heads: &AuxHeads,
    cfg: &ModelConfig,
    b: &Batch,
    device: Device,
    train: bool,
    w: &LossWeights,
) -> Result<Metrics> {
    let t_len = b.valid.size()[1];
    let chunk = (cfg.file.timesteps as i64).min(t_len);
    let mut state =
        PolicyState::initial_kind(cfg, b.valid.size()[0] as usize, device, model.kind());
    let mut m = Metrics::default();
    let (mut bh, mut bn, mut ch, mut cn) = (0.0, 0.0, 0.0, 0.0);
    let (mut ph, mut pn) = (0.0, 0.0);
    let (mut vh, mut vn) = (0.0, 0.0);
    let mut sc = (0.0, 0.0, 0.0);
    // The heads whose weight is on.
    let patch_head = heads.patch.as_ref().filter(|_| w.patch > 0.0);
    let scene_head = heads.scene.as_ref().filter(|_| w.scene > 0.0);
    let mut t0 = 0;
    while t0 < t_len {
        let len = chunk.min(t_len - t0);
        let c = b.chunk(t0, len);
        let (out, patch_logits, scene_logits) =
            forward_chunk(model, patch_head, scene_head, &c, &mut state);
        let l = chunk_loss(&out, patch_logits.as_ref(), scene_logits.as_ref(), &c, w)?;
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
        m.scene += l.scene;
        sc.0 += l.scene_counts.0;
        sc.1 += l.scene_counts.1;
        sc.2 += l.scene_counts.2;
        vh += l.vis_p.0;
        vn += l.vis_p.1;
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
    m.vis_p = vh / vn.max(1.0);
    m.vis_frames = vn;
    m.scene_f1 = f1(sc);
    Ok(m)
}

/// A batch of `--stage perception`: every frame of every window through the perception path
/// alone. With a patch head: goal encoding, view tokens, the resampler's patch tokens, the
/// patch head; with only a scene head: the view ViT and the scene head, nothing else. Each
/// loss is summed over patches (and classes) and frames, averaged over the windows; with
/// `train`, accumulates gradients.
pub fn perception_batch(
    model: &Rocket2,
    heads: &AuxHeads,
    b: &Batch,
    train: bool,
    w: &LossWeights,
) -> Result<Metrics> {
    use tch::nn::Module;
    let mut m = Metrics::default();
    let mut total = Tensor::zeros([], (Kind::Float, b.valid.device()));
    let feats = match &heads.patch {
        Some(ph) => {
            let cross = model.encode_goal(&b.goal_image, &b.goal_mask);
            let (_, patches, feats) = model.view_tokens_patches_features(&b.image, &cross);
            let logits = ph.forward(&patches).squeeze_dim(-1);
            let (patch, (hit, seen)) = patch_loss(&logits, b);
            total += &patch * w.patch;
            m.patch = patch.double_value(&[]);
            m.patch_hit = hit / seen.max(1.0);
            feats
        }
        None => model.view_features(&b.image),
    };
    if let Some(sh) = &heads.scene {
        let (scene, counts) = scene_loss(&scene_logits(sh, &feats, &b.image), b)?;
        total += &scene * w.scene;
        m.scene = scene.double_value(&[]);
        m.scene_f1 = f1(counts);
    }
    if train {
        total.backward();
    }
    m.loss = total.double_value(&[]);
    Ok(m)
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

/// Keeps the lines of a JSONL log whose counter `key` (`step` in IL, `iteration` in RL) is at
/// most `last`, and drops the rest and any torn line (a kill mid-write), rewriting the file by
/// temp + rename: what a resumed run does with the lines it logged after its checkpoint. A
/// missing log is left missing.
pub(crate) fn truncate_log_after(path: &Path, key: &str, last: u64) -> Result<()> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let mut kept = String::with_capacity(text.len());
    for line in text.lines() {
        let at = serde_json::from_str::<serde_json::Value>(line)
            .ok()
            .and_then(|v| v.get(key).and_then(serde_json::Value::as_u64));
        if at.is_some_and(|s| s <= last) {
            kept.push_str(line);
            kept.push('\n');
        }
    }
    if kept.len() != text.len() {
        write_atomic(path, kept.as_bytes())?;
    }
    Ok(())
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
    if !(opts.vis_scale.is_finite() && opts.vis_scale >= 0.0) {
        bail!(
            "--vis-scale {}: expected a finite scale of at least 0",
            opts.vis_scale
        );
    }
    if !(opts.patch_weight.is_finite() && opts.patch_weight >= 0.0) {
        bail!(
            "--patch-weight {}: expected a finite weight of at least 0",
            opts.patch_weight
        );
    }
    if !(opts.scene_weight.is_finite() && opts.scene_weight >= 0.0) {
        bail!(
            "--scene-weight {}: expected a finite weight of at least 0",
            opts.scene_weight
        );
    }
    if opts.stage == Stage::Perception && opts.patch_weight <= 0.0 && opts.scene_weight <= 0.0 {
        bail!("--stage perception trains the patch and/or scene losses alone: give --patch-weight or --scene-weight above 0");
    }
    if !(opts.goal_dropout.is_finite() && (0.0..1.0).contains(&opts.goal_dropout)) {
        bail!(
            "--goal-dropout {}: expected a share of the windows, at least 0 and below 1",
            opts.goal_dropout
        );
    }
    if !(opts.goal_negatives.is_finite() && (0.0..1.0).contains(&opts.goal_negatives)) {
        bail!(
            "--goal-negatives {}: expected a share of the windows, at least 0 and below 1",
            opts.goal_negatives
        );
    }
    if opts.goal_negatives > 0.0 && opts.stage == Stage::Perception {
        bail!(
            "--goal-negatives: a policy-stage option (the perception stage has no visibility head)"
        );
    }
    if !(opts.act_weight.is_finite() && opts.act_weight >= 0.0) {
        bail!(
            "--act-weight {}: expected a finite factor of at least 0",
            opts.act_weight
        );
    }
    let aux = LossWeights::with_aux_scale(opts.aux_scale);
    let weights = LossWeights {
        exist: aux.exist * opts.vis_scale,
        patch: opts.patch_weight,
        scene: opts.scene_weight,
        act: opts.act_weight,
        ..aux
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
    if weights.scene > 0.0 {
        if let Some(d) = &demos.no_scene {
            bail!(
                "--scene-weight: --data {} has no scene labels (its demos.json has no `\"scene\": true`; record it again with the current `rocket-train expert`)",
                d.display()
            );
        }
        let (s, p) = (cfg.image_size(), cfg.file.view_backbone.patch_size);
        let cell = rocket_tasks::demo::SCENE_CELL;
        if s % cell != 0 || p % cell != 0 {
            bail!(
                "--scene-weight: --config {} has {s}-pixel frames and {p}-pixel patches; scene labels need both to be multiples of {cell}",
                opts.config
            );
        }
    }
    std::fs::create_dir_all(opts.out.join("plots"))
        .with_context(|| format!("creating {}", opts.out.display()))?;
    tch::manual_seed(opts.seed as i64);
    let mut vs = nn::VarStore::new(device);
    let model = Rocket2::new(&vs, &cfg);
    // The aux heads' own store, so the checkpoint keeps only the reference keys.
    let mut head_vs = nn::VarStore::new(device);
    let heads = AuxHeads::new(&head_vs, &cfg, &weights);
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
        if !heads.is_empty() {
            let hd = checkpoint::StateDict::read(&head_path).with_context(|| {
                format!(
                    "--resume with --patch-weight / --scene-weight: reading {}",
                    head_path.display()
                )
            })?;
            checkpoint::load_into(&mut head_vs, &hd)?;
        }
        opt.load(&opts.out.join("optimizer.safetensors"), &vs)?;
        let rng = Xoshiro256StarStar::from_state(st.rng)
            .with_context(|| format!("{}: the sampler state is all zeros", state_path.display()))?;
        // A run killed between checkpoints logged steps the checkpoint never saw; they are
        // trained again now, so their old lines go (else every curve doubles back).
        for log in ["metrics.jsonl", "val.jsonl"] {
            truncate_log_after(&opts.out.join(log), "step", st.step)?;
        }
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
            let mut sd = checkpoint::StateDict::read(&w)
                .with_context(|| format!("--init {}", init.display()))?;
            if opts.resample_patches {
                let done = checkpoint::resample_patches(&vs, &mut sd)
                    .with_context(|| format!("--init {} --resample-patches", init.display()))?;
                if done.is_empty() {
                    bail!(
                        "--init {} --resample-patches: no patch kernel or position embedding \
                         differs from {}'s",
                        init.display(),
                        opts.config
                    );
                }
                for r in &done {
                    eprintln!("--resample-patches: {} {:?} -> {:?}", r.key, r.from, r.to);
                }
            }
            checkpoint::load_into(&mut vs, &sd).with_context(|| {
                format!(
                    "--init {}: not a {} checkpoint",
                    init.display(),
                    opts.config
                )
            })?;
            // A run with aux heads (a perception stage) hands on those this run also has.
            let from = init.join(PATCH_HEAD_FILE);
            if !heads.is_empty() && init.is_dir() && from.exists() {
                let hd = checkpoint::StateDict::read(&from)
                    .with_context(|| format!("--init {}", init.display()))?;
                load_present(&head_vs, &hd)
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
    let mut window_negatives = 0usize;
    let mut history: Vec<Metrics> = plot::read_history(&opts.out.join("metrics.jsonl"));
    // One batch of the chosen stage (a perception stage always has its head: checked above).
    let batch_step = |b: &Batch, train: bool| match opts.stage {
        Stage::Perception => perception_batch(&model, &heads, b, train, &weights),
        Stage::Policy => run_batch(&model, &heads, &cfg, b, device, train, &weights),
    };
    while step < opts.steps {
        let mut b = demos.sample(&mut rng, opts.batch, opts.seq_len, device)?;
        if opts.goal_dropout > 0.0 {
            // Drawn after the windows, from the same stream: a resumed run draws alike.
            let drop: Vec<bool> = (0..b.goal_image.size()[0])
                .map(|_| rng.next_f64() < opts.goal_dropout)
                .collect();
            b.drop_goals(&drop);
        }
        if opts.goal_negatives > 0.0 {
            // Drawn after the windows (and any dropout), from the same stream.
            let neg: Vec<bool> = (0..b.goal_image.size()[0])
                .map(|_| rng.next_f64() < opts.goal_negatives)
                .collect();
            window_negatives += b.negative_goals(&neg);
        }
        opt.zero_grad();
        let mut m = batch_step(&b, true)?;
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
            m.negatives = window_negatives as f64;
            window = Instant::now();
            window_frames = 0;
            window_negatives = 0;
            append_jsonl(&opts.out.join("metrics.jsonl"), &m)?;
            bar.set_message(if opts.stage == Stage::Perception {
                format!(
                    "loss {:.4} patch {:.2} hit {:.2} scene {:.2} f1 {:.2} {:.0} frames/s",
                    m.loss, m.patch, m.patch_hit, m.scene, m.scene_f1, m.frames_per_s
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
            let (mut own, mut other) = ((0.0, 0.0), (0.0, 0.0));
            for vb in &val {
                let r = batch_step(vb, false)?;
                let k = 1.0 / val.len() as f64;
                v.loss += r.loss * k;
                v.bc += r.bc * k;
                v.exist += r.exist * k;
                v.point += r.point * k;
                v.bbox += r.bbox * k;
                v.patch += r.patch * k;
                v.patch_hit += r.patch_hit * k;
                v.scene += r.scene * k;
                v.scene_f1 += r.scene_f1 * k;
                own.0 += r.vis_p * r.vis_frames;
                own.1 += r.vis_frames;
                v.button_acc += r.button_acc * k;
                v.camera_acc += r.camera_acc * k;
                if opts.stage == Stage::Policy {
                    // The same windows, each shown another task's goal, targets kept; a
                    // window with no other task's goal in its batch is left out.
                    let mut nb = vb.chunk(0, vb.valid.size()[1]);
                    let src = nb.goal_sources(&vec![true; nb.goal_task.len()]);
                    nb.take_goals(&src);
                    let swapped: Vec<f32> = src
                        .iter()
                        .map(|s| f32::from(u8::from(s.is_some())))
                        .collect();
                    let swapped = Tensor::from_slice(&swapped)
                        .to_device(device)
                        .view([-1, 1, 1]);
                    nb.aux = &nb.aux * swapped.to_kind(nb.aux.kind()); // a new tensor: vb's stays
                    let r = batch_step(&nb, false)?;
                    other.0 += r.vis_p * r.vis_frames;
                    other.1 += r.vis_frames;
                }
            }
            // Pooled over the in-view frames of every batch, not a mean of batch means.
            v.vis_p = own.0 / own.1.max(1.0);
            v.vis_frames = own.1;
            v.neg_vis_p = other.0 / other.1.max(1.0);
            v.neg_frames = other.1;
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
            save_run(
                &opts.out,
                &vs,
                (!heads.is_empty()).then_some(&head_vs),
                &opt,
                &st,
            )?;
        }
        bar.set_position(step);
    }
    bar.finish_and_clear();
    Ok(last)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `--resume` after a kill between checkpoints: the log keeps the steps up to the
    /// checkpoint, in order, and loses the ones trained again and a torn last line.
    #[test]
    fn resuming_drops_the_log_lines_after_the_checkpoint_step() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("metrics.jsonl");
        let mut text = String::new();
        for step in [10u64, 20, 30, 40] {
            text.push_str(&format!(
                "{{\"step\":{step},\"loss\":{}}}\n",
                step as f64 / 10.0
            ));
        }
        text.push_str("{\"step\":50,\"lo");
        std::fs::write(&p, &text).unwrap();
        truncate_log_after(&p, "step", 20).unwrap();
        let steps: Vec<u64> = std::fs::read_to_string(&p)
            .unwrap()
            .lines()
            .map(|l| {
                serde_json::from_str::<serde_json::Value>(l).unwrap()["step"]
                    .as_u64()
                    .unwrap()
            })
            .collect();
        assert_eq!(steps, [10, 20]);
        // Nothing past the step: the file is left as it is; a missing log stays missing.
        let before = std::fs::read(&p).unwrap();
        truncate_log_after(&p, "step", 20).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), before);
        let missing = dir.path().join("val.jsonl");
        truncate_log_after(&missing, "step", 5).unwrap();
        assert!(!missing.exists());
        assert!(!dir.path().join("metrics.tmp").exists());
    }

    /// `--goal-dropout`: a dropped window gets the unconditioned goal (zero image and mask,
    /// obj_id −1) and "not in view" as its visibility target; a kept one is untouched, and
    /// every window keeps its frames and labels.
    #[test]
    fn dropped_windows_get_the_unconditioned_goal_and_no_target() {
        let (b, l, s) = (3i64, 2i64, 4i64);
        let ramp = |n: i64| Tensor::arange(n, (Kind::Int64, Device::Cpu));
        let mut batch = Batch {
            image: ramp(b * l * s * s * 3)
                .remainder(200)
                .to_kind(Kind::Uint8)
                .view([b, l, s, s, 3]),
            goal_image: (ramp(b * s * s * 3).remainder(250) + 1)
                .to_kind(Kind::Uint8)
                .view([b, s, s, 3]),
            goal_mask: Tensor::ones([b, s, s], (Kind::Uint8, Device::Cpu)),
            obj_id: Tensor::from_slice(&[2i64, 2, 5, 5, 0, 0]).view([b, l]),
            prev_buttons: Tensor::zeros([b, l, 19], (Kind::Int64, Device::Cpu)),
            prev_camera: Tensor::zeros([b, l, 2], (Kind::Float, Device::Cpu)),
            label_buttons: Tensor::from_slice(&[1i64, 2, 3, 4, 5, 6]).view([b, l]),
            label_camera: Tensor::from_slice(&[7i64, 8, 9, 10, 11, 12]).view([b, l]),
            label_act: Tensor::zeros([b, l], (Kind::Float, Device::Cpu)),
            aux: Tensor::ones([b, l, 7], (Kind::Float, Device::Cpu)) * 0.5
                + Tensor::from_slice(&[1f32, 0., 0., 0., 0., 0., 0.]) * 0.5,
            scene: None,
            valid: Tensor::ones([b, l], (Kind::Float, Device::Cpu)),
            bc_keep: Tensor::ones([b, 1], (Kind::Float, Device::Cpu)),
            goal_task: vec![10, 11, 12],
            steps: 6,
        };
        let before = (
            batch.image.copy(),
            batch.goal_image.copy(),
            batch.label_buttons.copy(),
            batch.aux.copy(),
        );
        batch.drop_goals(&[false, true, false]);
        let sum = |t: &Tensor| t.to_kind(Kind::Float).sum(Kind::Float).double_value(&[]);
        assert_eq!(sum(&batch.goal_image.get(1)), 0.0, "dropped goal image");
        assert_eq!(sum(&batch.goal_mask.get(1)), 0.0, "dropped goal mask");
        for k in [0, 2] {
            assert!(
                batch.goal_image.get(k).equal(&before.1.get(k)),
                "kept goal {k}"
            );
            assert_eq!(sum(&batch.goal_mask.get(k)), (s * s) as f64);
        }
        assert_eq!(
            Vec::<i64>::try_from(batch.obj_id.reshape([-1])).unwrap(),
            [2, 2, -1, -1, 0, 0]
        );
        // Visibility: 0 on the dropped window, 1 elsewhere; the other aux columns unchanged.
        let vis = Vec::<f32>::try_from(batch.aux.select(-1, 0).reshape([-1])).unwrap();
        assert_eq!(vis, [1.0, 1.0, 0.0, 0.0, 1.0, 1.0]);
        assert!(batch.aux.narrow(-1, 1, 6).equal(&before.3.narrow(-1, 1, 6)));
        assert!(batch.image.equal(&before.0) && batch.label_buttons.equal(&before.2));
        // Without a goal, a window is neither a goal negative nor another one's source.
        assert_eq!(batch.goal_task, [10, data::NO_GOAL, 12]);
        assert_eq!(
            batch.goal_sources(&[true, true, true]),
            [Some(2), None, Some(0)]
        );
    }

    /// `--goal-negatives`: a flagged window is shown the goal of the next window from
    /// another task (skipping windows of its own task), loses its BC term and gets "not in
    /// view" on every step; unflagged windows keep everything; a batch of one task has no
    /// negatives to give.
    #[test]
    fn goal_negatives_take_another_tasks_goal_and_drop_bc() {
        let (b, l) = (4i64, 2i64);
        let goal = |v: &[u8]| {
            Tensor::from_slice(v)
                .view([b, 1, 1, 1])
                .repeat([1, 1, 1, 3])
        };
        let mut batch = Batch {
            image: Tensor::zeros([b, l, 1, 1, 3], (Kind::Uint8, Device::Cpu)),
            goal_image: goal(&[10, 20, 30, 40]),
            goal_mask: Tensor::from_slice(&[1u8, 0, 1, 0]).view([b, 1, 1]),
            obj_id: Tensor::from_slice(&[3i64; 8]).view([b, l]),
            prev_buttons: Tensor::zeros([b, l, 19], (Kind::Int64, Device::Cpu)),
            prev_camera: Tensor::zeros([b, l, 2], (Kind::Float, Device::Cpu)),
            label_buttons: Tensor::from_slice(&[1i64, 2, 3, 4, 5, 6, 7, 8]).view([b, l]),
            label_camera: Tensor::full([b, l], 5, (Kind::Int64, Device::Cpu)),
            label_act: Tensor::zeros([b, l], (Kind::Float, Device::Cpu)),
            aux: Tensor::ones([b, l, 7], (Kind::Float, Device::Cpu)) * 0.5
                + Tensor::from_slice(&[0.5f32, 0., 0., 0., 0., 0., 0.]),
            scene: None,
            valid: Tensor::ones([b, l], (Kind::Float, Device::Cpu)),
            bc_keep: Tensor::ones([b, 1], (Kind::Float, Device::Cpu)),
            // Windows 0 and 1 are one task's (two segments of one episode).
            goal_task: vec![7, 7, 8, 9],
            steps: 8,
        };
        // Window 0 skips window 1 (its own task) for window 2; window 3 wraps to window 0.
        assert_eq!(
            batch.goal_sources(&[true, false, false, true]),
            [Some(2), None, None, Some(0)]
        );
        let labels = batch.label_buttons.copy();
        // The loss before: every window's BC counts.
        let bl =
            Tensor::zeros([b, l, 8641], (Kind::Float, Device::Cpu)).log_softmax(-1, Kind::Float);
        let cl =
            Tensor::zeros([b, l, 121], (Kind::Float, Device::Cpu)).log_softmax(-1, Kind::Float);
        let out = PolicyOutput {
            buttons_logp: bl,
            camera_logp: cl,
            vpred: Tensor::zeros([b, l], (Kind::Float, Device::Cpu)),
            aux_vis: Tensor::zeros([b, l, 7], (Kind::Float, Device::Cpu)),
            latent: Tensor::zeros([b, l, 1, 1], (Kind::Float, Device::Cpu)),
        };
        let w = LossWeights::default();
        let before = chunk_loss(&out, None, None, &batch, &w).unwrap();
        assert_eq!(batch.negative_goals(&[true, false, false, true]), 2);
        let px = |i: i64| batch.goal_image.int64_value(&[i, 0, 0, 0]);
        assert_eq!([px(0), px(1), px(2), px(3)], [30, 20, 30, 10]);
        assert_eq!(
            Vec::<u8>::try_from(batch.goal_mask.reshape([-1])).unwrap(),
            [1, 0, 1, 1]
        );
        assert_eq!(batch.goal_task, [8, 7, 8, 7]);
        let vis = Vec::<f32>::try_from(batch.aux.select(-1, 0).reshape([-1])).unwrap();
        assert_eq!(vis, [0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0]);
        assert_eq!(
            Vec::<f32>::try_from(batch.bc_keep.reshape([-1])).unwrap(),
            [0.0, 1.0, 1.0, 0.0]
        );
        assert!(batch.label_buttons.equal(&labels), "labels stay");
        assert_eq!(batch.obj_id.int64_value(&[0, 0]), 3, "the family stays");
        // Half the windows keep their BC term: uniform logits make every step's NLL equal.
        let after = chunk_loss(&out, None, None, &batch, &w).unwrap();
        assert!(
            (after.bc - before.bc / 2.0).abs() < 1e-6 * before.bc,
            "{} vs half of {}",
            after.bc,
            before.bc
        );
        assert_eq!(after.buttons.1, 4.0, "accuracy counts the kept steps only");
        // The visibility head's mean on the frames still in view: sigmoid(0).
        assert_eq!(after.vis_p, (2.0, 4.0));
        // One task only: nothing to swap in.
        let mut one = batch.chunk(0, l);
        one.goal_task = vec![5; 4];
        assert_eq!(one.goal_sources(&[true; 4]), [None; 4]);
        assert_eq!(one.negative_goals(&[true; 4]), 0);
    }

    /// `--act-weight`: the BC terms of the steps whose button label presses attack or use
    /// count `act` times, every other step once; the aux terms do not change.
    #[test]
    fn the_act_weight_scales_the_bc_loss_of_attack_and_use_steps_only() {
        use export::vpt::{env_to_agent, EnvAction, BUTTON_CLASSES, CAMERA_CLASSES};
        let class = |f: fn(&mut EnvAction)| {
            let mut e = EnvAction::noop();
            f(&mut e);
            i64::from(env_to_agent(&e).buttons)
        };
        let acts = data::act_classes();
        assert_eq!(acts.len(), BUTTON_CLASSES);
        let (fwd, attack, use_) = (
            class(|e| e.forward = true),
            class(|e| {
                e.forward = true;
                e.attack = true
            }),
            class(|e| e.use_ = true),
        );
        assert!(!acts[fwd as usize] && acts[attack as usize] && acts[use_ as usize]);
        assert!(!acts[class(|_| {}) as usize], "the null class");
        // One window of 4 steps (the last is padding): forward, attack, use, pad.
        let (b, l) = (1i64, 4i64);
        let mut rng = Xoshiro256StarStar::new(3);
        let mut rand =
            |n: usize| -> Vec<f32> { (0..n).map(|_| rng.next_f64() as f32 * 4.0).collect() };
        let bl = Tensor::from_slice(&rand(4 * BUTTON_CLASSES))
            .view([b, l, BUTTON_CLASSES as i64])
            .log_softmax(-1, Kind::Float);
        let cl = Tensor::from_slice(&rand(4 * CAMERA_CLASSES))
            .view([b, l, CAMERA_CLASSES as i64])
            .log_softmax(-1, Kind::Float);
        let out = PolicyOutput {
            buttons_logp: bl.shallow_clone(),
            camera_logp: cl.shallow_clone(),
            vpred: Tensor::zeros([b, l], (Kind::Float, Device::Cpu)),
            aux_vis: Tensor::from_slice(&rand(4 * 7)).view([b, l, 7]),
            latent: Tensor::zeros([b, l, 1, 1], (Kind::Float, Device::Cpu)),
        };
        let buttons = [fwd, attack, use_, 0];
        // Camera: a turn on step 0 and 1, the null class (masked) on step 2.
        let camera = [5i64, 17, 60, 60];
        let act: Vec<f32> = buttons
            .iter()
            .map(|&c| f32::from(u8::from(acts[c as usize])))
            .collect();
        let batch = Batch {
            image: Tensor::zeros([b, l, 1, 1, 3], (Kind::Uint8, Device::Cpu)),
            goal_image: Tensor::zeros([b, 1, 1, 3], (Kind::Uint8, Device::Cpu)),
            goal_mask: Tensor::zeros([b, 1, 1], (Kind::Uint8, Device::Cpu)),
            obj_id: Tensor::zeros([b, l], (Kind::Int64, Device::Cpu)),
            prev_buttons: Tensor::zeros([b, l, 19], (Kind::Int64, Device::Cpu)),
            prev_camera: Tensor::zeros([b, l, 2], (Kind::Float, Device::Cpu)),
            label_buttons: Tensor::from_slice(&buttons).view([b, l]),
            label_camera: Tensor::from_slice(&camera).view([b, l]),
            label_act: Tensor::from_slice(&act).view([b, l]),
            aux: Tensor::from_slice(&rand(4 * 7)).view([b, l, 7]),
            scene: None,
            valid: Tensor::from_slice(&[1f32, 1.0, 1.0, 0.0]).view([b, l]),
            bc_keep: Tensor::ones([b, 1], (Kind::Float, Device::Cpu)),
            goal_task: vec![0],
            steps: 3,
        };
        let at = |t: &Tensor, s: i64, c: i64| t.double_value(&[0, s, c]);
        // By hand: -log p of each real step's labels, camera where not null.
        let nll = |s: usize| {
            -at(&bl, s as i64, buttons[s])
                - if camera[s] != 60 {
                    at(&cl, s as i64, camera[s])
                } else {
                    0.0
                }
        };
        for act_w in [1.0, 5.0, 0.0] {
            let w = LossWeights {
                act: act_w,
                ..LossWeights::default()
            };
            let got = chunk_loss(&out, None, None, &batch, &w).unwrap();
            let want = nll(0) + act_w * (nll(1) + nll(2));
            assert!(
                (got.bc - want).abs() < 1e-4 * want.abs().max(1.0),
                "act {act_w}: {} vs {want}",
                got.bc
            );
            let base = chunk_loss(&out, None, None, &batch, &LossWeights::default()).unwrap();
            assert!((got.exist - base.exist).abs() < 1e-9 && (got.bbox - base.bbox).abs() < 1e-9);
        }
    }

    #[test]
    fn scene_targets_or_the_cells_of_each_patch() {
        use rocket_tasks::demo::SCENE_CLASSES;
        // 2 frames of a 12×12 cell grid (96 px), 6×6 patches of 2×2 cells; random bit sets.
        let mut rng = Xoshiro256StarStar::new(9);
        let cells: Vec<i64> = (0..2 * 144)
            .map(|_| (rng.next_u64() & ((1u64 << SCENE_CLASSES) - 1) & rng.next_u64()) as i64)
            .collect();
        let t = scene_targets(&Tensor::from_slice(&cells).view([1, 2, 144]), 6);
        assert_eq!(t.size(), [1, 2, 36, SCENE_CLASSES as i64]);
        let got: Vec<f32> = Vec::try_from(t.flatten(0, -1)).unwrap();
        for f in 0..2 {
            for py in 0..6 {
                for px in 0..6 {
                    let mut want = 0u64;
                    for (dy, dx) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                        want |= cells[f * 144 + (2 * py + dy) * 12 + 2 * px + dx] as u64;
                    }
                    for c in 0..SCENE_CLASSES {
                        let g = got[((f * 36) + py * 6 + px) * SCENE_CLASSES + c];
                        assert_eq!(
                            g,
                            ((want >> c) & 1) as f32,
                            "frame {f} patch ({py},{px}) class {c}"
                        );
                    }
                }
            }
        }
        // Patches of one cell: the bits themselves.
        let t = scene_targets(&Tensor::from_slice(&cells[..144]).view([144]), 12);
        let got: Vec<f32> = Vec::try_from(t.flatten(0, -1)).unwrap();
        for (i, &c) in cells[..144].iter().enumerate() {
            for k in 0..SCENE_CLASSES {
                assert_eq!(got[i * SCENE_CLASSES + k], ((c as u64 >> k) & 1) as f32);
            }
        }
        assert_eq!(f1((0.0, 0.0, 0.0)), 0.0);
        assert!((f1((3.0, 1.0, 2.0)) - 6.0 / 9.0).abs() < 1e-12);
    }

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
        m.remove("vis_scale");
        m.remove("goal_negatives");
        let o: IlOptions = serde_json::from_value(v).unwrap();
        assert_eq!(o.data, vec![PathBuf::from("old/demos")]);
        assert_eq!(
            (o.aux_scale, o.vis_scale, o.goal_negatives),
            (1.0, 1.0, 0.0)
        );
        assert_eq!(o.patch_weight, 0.0);
        assert_eq!((o.max_frames_per_set, o.init), (None, None));
    }
}
