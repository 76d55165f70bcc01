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
/// The weights of the four loss terms: ROCKET-2's by default ([`LossWeights::default`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LossWeights {
    pub bc: f64,
    pub exist: f64,
    pub point: f64,
    pub bbox: f64,
}

impl Default for LossWeights {
    fn default() -> Self {
        LossWeights {
            bc: BC_WEIGHT,
            exist: EXIST_WEIGHT,
            point: POINT_WEIGHT,
            bbox: BBOX_WEIGHT,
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
    /// (correct, counted) for the button and the camera heads.
    pub buttons: (f64, f64),
    pub camera: (f64, f64),
}

/// The weighted loss of a chunk (see the module docs).
pub fn chunk_loss(out: &PolicyOutput, b: &Batch, w: &LossWeights) -> ChunkLoss {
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
    let total = &bc * w.bc + &exist * w.exist + &point * w.point + &bbox * w.bbox;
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
        buttons: acc(&out.buttons_logp, &b.label_buttons, valid),
        camera: acc(&out.camera_logp, &b.label_camera, &cam_mask),
        total,
    }
}

/// Forward one chunk with the carried memory.
pub fn forward_chunk(model: &Rocket2, b: &Batch, state: &mut PolicyState) -> PolicyOutput {
    let cross = model.encode_goal(&b.goal_image, &b.goal_mask);
    model.forward(
        &PolicyInput {
            image: &b.image,
            obj_id: &b.obj_id,
            prev_buttons: &b.prev_buttons,
            prev_camera: &b.prev_camera,
        },
        &cross,
        state,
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
    pub button_acc: f64,
    pub camera_acc: f64,
    pub lr: f64,
    pub grad_norm: f64,
    pub frames_per_s: f64,
    pub frames_seen: u64,
}

/// Runs the batch through the model chunk by chunk; with `train`, accumulates gradients.
pub fn run_batch(
    model: &Rocket2,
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
    let mut t0 = 0;
    while t0 < t_len {
        let len = chunk.min(t_len - t0);
        let c = b.chunk(t0, len);
        let out = forward_chunk(model, &c, &mut state);
        let l = chunk_loss(&out, &c, w);
        if train {
            l.total.backward();
        }
        m.loss += l.total.double_value(&[]);
        m.bc += l.bc;
        m.exist += l.exist;
        m.point += l.point;
        m.bbox += l.bbox;
        bh += l.buttons.0;
        bn += l.buttons.1;
        ch += l.camera.0;
        cn += l.camera.1;
        detach(&mut state);
        t0 += len;
    }
    m.button_acc = bh / bn.max(1.0);
    m.camera_acc = ch / cn.max(1.0);
    m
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

/// Saves weights, optimizer and state (each file written then renamed).
pub fn save_run(out: &Path, vs: &nn::VarStore, opt: &AdamW, st: &TrainState) -> Result<()> {
    checkpoint::save(vs, out.join("checkpoint.safetensors"))?;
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
    let weights = LossWeights::with_aux_scale(opts.aux_scale);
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
    let mut opt = AdamW::new(&vs, opts.weight_decay);
    let state_path = opts.out.join("train_state.json");
    let (mut step, mut rng, mut frames_seen) = if resume {
        let text = std::fs::read_to_string(&state_path)
            .with_context(|| format!("--resume: reading {}", state_path.display()))?;
        let st: TrainState = serde_json::from_str(&text).with_context(|| {
            format!("--resume: {} is not a training state", state_path.display())
        })?;
        let sd = checkpoint::StateDict::read(opts.out.join("checkpoint.safetensors"))?;
        checkpoint::load_into(&mut vs, &sd)?;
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
    while step < opts.steps {
        let b = demos.sample(&mut rng, opts.batch, opts.seq_len, device)?;
        opt.zero_grad();
        let mut m = run_batch(&model, &cfg, &b, device, true, &weights);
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
            bar.set_message(format!(
                "loss {:.4} bc {:.2} acc {:.2}/{:.2} {:.0} frames/s",
                m.loss, m.bc, m.button_acc, m.camera_acc, m.frames_per_s
            ));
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
                let r = run_batch(&model, &cfg, vb, device, false, &weights);
                let k = 1.0 / val.len() as f64;
                v.loss += r.loss * k;
                v.bc += r.bc * k;
                v.exist += r.exist * k;
                v.point += r.point * k;
                v.bbox += r.bbox * k;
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
            save_run(&opts.out, &vs, &opt, &st)?;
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
        let o: IlOptions = serde_json::from_value(v).unwrap();
        assert_eq!(o.data, vec![PathBuf::from("old/demos")]);
        assert_eq!(o.aux_scale, 1.0);
        assert_eq!((o.max_frames_per_set, o.init), (None, None));
    }
}
