//! Training batches from a demonstration set (`rocket_tasks::demo`): windows of `seq_len`
//! steps cut from segments (a run of frames with one goal view), with the goal, the
//! interaction id, the previous executed action and the BC and aux targets.
//!
//! Episodes whose task id is a multiple of [`VAL_EVERY`] form the validation split; the
//! rest train. Windows start at a uniformly random offset of a uniformly random segment, and
//! a window longer than what is left of its segment is padded (`valid = 0`). The sampler is
//! a seeded xoshiro whose state is saved with the checkpoint, so a resumed run draws the same
//! batches as an uninterrupted one.
//!
//! **Streaming:** frames stay on disk. Each shard is opened with
//! [`DemoSet::shard_streamed`]: labels, aux targets, goals and segments are held (about 200
//! bytes a frame with the precomputed previous action, besides the goals), and a batch reads
//! its windows' frames from the shard files by byte range. The OS page cache keeps what fits
//! in memory, so a set larger than memory trains (slower, from disk) instead of failing to
//! load.

use anyhow::{bail, Context, Result};
use export::vpt::{agent_to_env, AgentAction, BUTTON_CLASSES, NUM_BINARY_KEYS};
use rocket_rng::Xoshiro256StarStar;
use rocket_tasks::demo::{scene_cell_count, DemoSet, FrameFile, Shard, AUX_DIM};
use tch::{Device, Kind, Tensor};

/// `Batch::goal_task` of a window without a goal (task ids are never negative).
pub const NO_GOAL: i64 = -1;

/// Every `VAL_EVERY`-th task (by id) is held out for validation.
pub const VAL_EVERY: i64 = 20;

/// Seeds the choice of validation windows (fixed, so every evaluation sees the same ones).
#[allow(clippy::unusual_byte_groupings)] // spells "seed of SA1"
const VAL_SEED: u64 = 0x5EED_0F_5A1;

/// One shard (frames on disk) with the previous executed action of every frame precomputed.
struct Loaded {
    shard: Shard,
    frames: FrameFile,
    prev_buttons: Vec<i64>,
    prev_camera: Vec<f32>,
}

/// A segment windows are cut from: its shard and its index there.
#[derive(Clone, Copy, Debug)]
struct Window {
    shard: usize,
    segment: usize,
    /// The task id of the segment's episode: what `Batch::goal_task` holds.
    task: i64,
}

/// The demonstrations, in memory, split into train and validation segments.
pub struct Demos {
    pub image_size: usize,
    shards: Vec<Loaded>,
    train: Vec<Window>,
    val: Vec<Window>,
    pub frames: usize,
    /// Scene cells a frame ((S/8)²) when every set carries the `scene` labels, else `None`
    /// (the first set without them is named in `no_scene`).
    pub scene_cells: Option<usize>,
    pub no_scene: Option<std::path::PathBuf>,
}

/// A batch: B windows of L steps.
pub struct Batch {
    /// (B, L, S, S, 3) u8.
    pub image: Tensor,
    /// (B, S, S, 3) u8 and (B, S, S) u8.
    pub goal_image: Tensor,
    pub goal_mask: Tensor,
    /// (B, L) i64.
    pub obj_id: Tensor,
    /// (B, L, 19) i64 and (B, L, 2) f32.
    pub prev_buttons: Tensor,
    pub prev_camera: Tensor,
    /// (B, L) i64 BC targets.
    pub label_buttons: Tensor,
    pub label_camera: Tensor,
    /// (B, L) f32: 1 where the button label presses attack or use (the family's action at
    /// the target: `--act-weight` scales these steps' BC loss), else 0.
    pub label_act: Tensor,
    /// (B, L, 7) f32 aux targets.
    pub aux: Tensor,
    /// (B, L, (S/8)²) i64 scene-cell class bit sets, when the data has them.
    pub scene: Option<Tensor>,
    /// (B, L) f32: 1 on real steps, 0 on padding.
    pub valid: Tensor,
    /// (B, 1) f32: 1 where the window's BC loss counts, 0 where it does not (a window shown
    /// another task's goal, [`Batch::negative_goals`]).
    pub bc_keep: Tensor,
    /// Per window, the task id its goal view comes from (the windows of one episode share
    /// it), or [`NO_GOAL`] once [`Batch::drop_goals`] took its goal.
    pub goal_task: Vec<i64>,
    /// Real steps in the batch.
    pub steps: usize,
}

impl Demos {
    /// Reads every shard of the set at `dir`.
    pub fn load(dir: &std::path::Path) -> Result<Demos> {
        Self::load_sets(&[dir.to_path_buf()], None)
    }

    /// Reads several sets (all at one frame size) as one; with `max_frames`, each set only
    /// up to that many frames in whole shards (always at least its first shard).
    pub fn load_sets(dirs: &[std::path::PathBuf], max_frames: Option<usize>) -> Result<Demos> {
        let sets = dirs
            .iter()
            .map(|d| DemoSet::open(d).map(|set| (d, set)))
            .collect::<Result<Vec<_>, _>>()?;
        let Some((first, s)) = sets
            .first()
            .map(|(d, set)| (*d, set.manifest.config.image_size))
        else {
            bail!("--data: expected at least one demonstration set");
        };
        for (dir, set) in &sets[1..] {
            let t = set.manifest.config.image_size;
            if t != s {
                bail!(
                    "--data {}: frames are {t}×{t} but --data {} has {s}×{s}",
                    dir.display(),
                    first.display()
                );
            }
        }
        let no_scene = sets
            .iter()
            .find(|(_, set)| !set.manifest.config.scene)
            .map(|(d, _)| d.to_path_buf());
        let scene_cells = no_scene.is_none().then(|| scene_cell_count(s));
        let mut shards = Vec::new();
        let (mut train, mut val) = (Vec::new(), Vec::new());
        let mut frames = 0;
        let mut picks = Vec::new();
        for (_, set) in &sets {
            let mut have = 0;
            for (k, e) in set.manifest.shards.iter().enumerate() {
                if k > 0 && max_frames.is_some_and(|m| have + e.frames > m) {
                    break;
                }
                have += e.frames;
                picks.push((set, k));
            }
        }
        for (set, k) in picks {
            let i = shards.len();
            let (shard, frame_file) = set.shard_streamed(k)?;
            let n = shard.len();
            frames += n;
            let mut prev_buttons = vec![0i64; n * NUM_BINARY_KEYS];
            let mut prev_camera = vec![0f32; n * 2];
            let mut task_of_frame = vec![0i64; n];
            for ep in &shard.episodes {
                let (start, len, task) = (ep[0] as usize, ep[1] as usize, ep[2]);
                for t in start..start + len {
                    task_of_frame[t] = task;
                    if t == start {
                        continue; // the previous action at an episode's start is a no-op
                    }
                    let a = AgentAction {
                        buttons: shard.exec_buttons[t - 1] as u16,
                        camera: shard.exec_camera[t - 1],
                    };
                    let env = agent_to_env(&a);
                    prev_buttons[t * NUM_BINARY_KEYS..(t + 1) * NUM_BINARY_KEYS]
                        .copy_from_slice(&env.binary_values());
                    prev_camera[t * 2..t * 2 + 2].copy_from_slice(&env.camera);
                }
            }
            for (k, seg) in shard.segments.iter().enumerate() {
                let w = Window {
                    shard: i,
                    segment: k,
                    task: task_of_frame[seg[0] as usize],
                };
                if w.task % VAL_EVERY == 0 {
                    val.push(w);
                } else {
                    train.push(w);
                }
            }
            shards.push(Loaded {
                shard,
                frames: frame_file,
                prev_buttons,
                prev_camera,
            });
        }
        if train.is_empty() {
            bail!(
                "{}: no training segments (the data has {} segments, all held out)",
                dirs.iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                val.len()
            );
        }
        Ok(Demos {
            image_size: s,
            shards,
            train,
            val,
            frames,
            scene_cells,
            no_scene,
        })
    }

    pub fn train_segments(&self) -> usize {
        self.train.len()
    }

    pub fn val_segments(&self) -> usize {
        self.val.len()
    }

    /// A training batch drawn with `rng`.
    pub fn sample(
        &self,
        rng: &mut Xoshiro256StarStar,
        batch: usize,
        seq_len: usize,
        device: Device,
    ) -> Result<Batch> {
        let picks: Vec<(Window, usize)> = (0..batch)
            .map(|_| {
                let w = self.train[rng.below(self.train.len() as u64) as usize];
                let len = self.shards[w.shard].shard.segments[w.segment][1] as usize;
                let off = rng.below(len.saturating_sub(seq_len) as u64 + 1) as usize;
                (w, off)
            })
            .collect();
        self.build(&picks, seq_len, device)
    }

    /// `count` validation windows, the same every evaluation: every validation segment is
    /// tiled into consecutive `seq_len` windows, and a fixed-seed shuffle picks `count` of
    /// them. Windows from anywhere in an episode, not only its start (where the expert is
    /// still turning to look for the target).
    pub fn val_batches(
        &self,
        count: usize,
        batch: usize,
        seq_len: usize,
        device: Device,
    ) -> Result<Vec<Batch>> {
        let mut all: Vec<(Window, usize)> = Vec::new();
        for &w in &self.val {
            let len = self.shards[w.shard].shard.segments[w.segment][1] as usize;
            all.extend((0..len.div_ceil(seq_len).max(1)).map(|k| (w, k * seq_len)));
        }
        let mut rng = Xoshiro256StarStar::new(VAL_SEED);
        for i in (1..all.len()).rev() {
            all.swap(i, rng.below(i as u64 + 1) as usize);
        }
        all.truncate(count);
        let picks = all;
        picks
            .chunks(batch)
            .map(|c| self.build(c, seq_len, device))
            .collect()
    }

    fn build(&self, picks: &[(Window, usize)], l: usize, device: Device) -> Result<Batch> {
        let s = self.image_size;
        let b = picks.len();
        let fr = s * s * 3;
        let mut image = vec![0u8; b * l * fr];
        let mut goal_image = vec![0u8; b * fr];
        let mut goal_mask = vec![0u8; b * s * s];
        let mut obj_id = vec![-1i64; b * l];
        let mut prev_buttons = vec![0i64; b * l * NUM_BINARY_KEYS];
        let mut prev_camera = vec![0f32; b * l * 2];
        let mut label_buttons = vec![0i64; b * l];
        let mut label_camera = vec![60i64; b * l];
        let mut label_act = vec![0f32; b * l];
        let acts = act_classes();
        let mut aux = vec![0f32; b * l * AUX_DIM];
        let mut valid = vec![0f32; b * l];
        let cells = self.scene_cells.unwrap_or(0);
        let mut scene = vec![0i64; b * l * cells];
        let mut steps = 0;
        let goal_task: Vec<i64> = picks.iter().map(|(w, _)| w.task).collect();
        for (i, &(w, off)) in picks.iter().enumerate() {
            let ld = &self.shards[w.shard];
            let sh = &ld.shard;
            let seg = sh.segments[w.segment];
            let (start, len, goal, obj) =
                (seg[0] as usize, seg[1] as usize, seg[2] as usize, seg[3]);
            goal_image[i * fr..(i + 1) * fr]
                .copy_from_slice(&sh.goal_images[goal * fr..(goal + 1) * fr]);
            goal_mask[i * s * s..(i + 1) * s * s]
                .copy_from_slice(&sh.goal_masks[goal * s * s..(goal + 1) * s * s]);
            let n = l.min(len - off);
            ld.frames
                .read(start + off, &mut image[i * l * fr..(i * l + n) * fr])
                .context("a training window")?;
            for t in 0..n {
                let f = start + off + t;
                let j = i * l + t;
                obj_id[j] = obj;
                prev_buttons[j * NUM_BINARY_KEYS..(j + 1) * NUM_BINARY_KEYS].copy_from_slice(
                    &ld.prev_buttons[f * NUM_BINARY_KEYS..(f + 1) * NUM_BINARY_KEYS],
                );
                prev_camera[j * 2..j * 2 + 2].copy_from_slice(&ld.prev_camera[f * 2..f * 2 + 2]);
                label_buttons[j] = i64::from(sh.label_buttons[f]);
                label_act[j] = f32::from(u8::from(
                    acts.get(sh.label_buttons[f] as usize)
                        .copied()
                        .unwrap_or(false),
                ));
                label_camera[j] = i64::from(sh.label_camera[f]);
                aux[j * AUX_DIM..(j + 1) * AUX_DIM]
                    .copy_from_slice(&sh.aux[f * AUX_DIM..(f + 1) * AUX_DIM]);
                for (d, &c) in scene[j * cells..(j + 1) * cells]
                    .iter_mut()
                    .zip(&sh.scene[f * cells..(f + 1) * cells])
                {
                    *d = c as i64; // classes < 64 - 1: bit 63 stays clear
                }
                valid[j] = 1.0;
            }
            steps += n;
        }
        let (bi, li, si) = (b as i64, l as i64, s as i64);
        let t = |v: Tensor, shape: &[i64]| v.view(shape).to_device(device);
        Ok(Batch {
            image: t(Tensor::from_slice(&image), &[bi, li, si, si, 3]),
            goal_image: t(Tensor::from_slice(&goal_image), &[bi, si, si, 3]),
            goal_mask: t(Tensor::from_slice(&goal_mask), &[bi, si, si]),
            obj_id: t(Tensor::from_slice(&obj_id), &[bi, li]),
            prev_buttons: t(
                Tensor::from_slice(&prev_buttons),
                &[bi, li, NUM_BINARY_KEYS as i64],
            ),
            prev_camera: t(Tensor::from_slice(&prev_camera), &[bi, li, 2]),
            label_buttons: t(Tensor::from_slice(&label_buttons), &[bi, li]),
            label_camera: t(Tensor::from_slice(&label_camera), &[bi, li]),
            label_act: t(Tensor::from_slice(&label_act), &[bi, li]),
            aux: t(Tensor::from_slice(&aux), &[bi, li, AUX_DIM as i64]),
            scene: self
                .scene_cells
                .map(|c| t(Tensor::from_slice(&scene), &[bi, li, c as i64])),
            valid: t(Tensor::from_slice(&valid), &[bi, li]).to_kind(Kind::Float),
            bc_keep: Tensor::ones([bi, 1], (Kind::Float, device)),
            goal_task,
            steps,
        })
    }
}

impl Batch {
    /// Steps `[t0, t0 + len)` of every window.
    /// Goal dropout (`il --goal-dropout`): the windows `drop` flags get the unconditioned
    /// goal, as ROCKET-2's data gives the frames outside every interaction segment (zero goal
    /// image and mask, obj_id −1: what classifier-free guidance's second pass is shown), and
    /// "target not in view" as their aux target (no goal, no target). Their BC labels stay:
    /// the policy learns to act without a goal, the marginal that guidance subtracts.
    pub fn drop_goals(&mut self, drop: &[bool]) {
        let b = self.goal_image.size()[0] as usize;
        assert_eq!(drop.len(), b, "drop_goals: one flag per window");
        let keep: Vec<f32> = drop.iter().map(|&d| if d { 0.0 } else { 1.0 }).collect();
        let dev = self.goal_image.device();
        let k = Tensor::from_slice(&keep).to_device(dev);
        let k_u8 = k.to_kind(Kind::Uint8);
        self.goal_image = &self.goal_image * k_u8.view([-1, 1, 1, 1]);
        self.goal_mask = &self.goal_mask * k_u8.view([-1, 1, 1]);
        let k_i = k.to_kind(Kind::Int64).view([-1, 1]);
        // obj_id where kept, −1 where dropped.
        self.obj_id = &self.obj_id * &k_i + (&k_i - 1);
        let vis = self.aux.select(-1, 0) * k.view([-1, 1]).to_kind(self.aux.kind());
        self.aux.select(-1, 0).copy_(&vis);
        // A dropped window has no goal: goal negatives neither take it nor give it.
        for (t, &d) in self.goal_task.iter_mut().zip(drop) {
            if d {
                *t = NO_GOAL;
            }
        }
    }

    /// For each window flagged in `flags`, the window whose goal it is to be shown instead:
    /// the next one, cyclically, whose goal comes from another task. Task targets are
    /// entities that task spawns, so another task's target is not in this window's scene,
    /// even when the two tasks share a synthesis site (its world and biome; a site holds
    /// `tasks_per_site` tasks, so between windows drawn from thousands of tasks that is rare).
    /// `None` where unflagged, for a window without a goal ([`Batch::drop_goals`]), or where
    /// no window of another task (with a goal) is in the batch.
    pub fn goal_sources(&self, flags: &[bool]) -> Vec<Option<usize>> {
        let b = self.goal_task.len();
        assert_eq!(flags.len(), b, "goal_sources: one flag per window");
        let task = &self.goal_task;
        (0..b)
            .map(|i| {
                (flags[i] && task[i] != NO_GOAL)
                    .then(|| {
                        (1..b)
                            .map(|k| (i + k) % b)
                            .find(|&j| task[j] != task[i] && task[j] != NO_GOAL)
                    })
                    .flatten()
            })
            .collect()
    }

    /// Shows window i the goal view and mask window `src[i]` had (`None`: its own). Every
    /// target stays as it was: what `il`'s validation measures with ([`Metrics::neg_vis_p`]:
    /// does the visibility head still say "in view" about another task's object?).
    ///
    /// [`Metrics::neg_vis_p`]: crate::il::Metrics::neg_vis_p
    pub fn take_goals(&mut self, src: &[Option<usize>]) {
        let b = self.goal_task.len();
        assert_eq!(src.len(), b, "take_goals: one source per window");
        let from: Vec<usize> = src
            .iter()
            .enumerate()
            .map(|(i, s)| s.unwrap_or(i))
            .collect();
        let idx: Vec<i64> = from.iter().map(|&j| j as i64).collect();
        let idx = Tensor::from_slice(&idx).to_device(self.goal_image.device());
        self.goal_image = self.goal_image.index_select(0, &idx);
        self.goal_mask = self.goal_mask.index_select(0, &idx);
        self.goal_task = from.iter().map(|&j| self.goal_task[j]).collect();
    }

    /// Goal negatives (`il --goal-negatives`): each window flagged in `flags` is shown the
    /// goal of a window from another task ([`Batch::goal_sources`]), so the object its mask
    /// marks is nowhere in the window's scene. Its visibility target becomes 0 on every step
    /// (so the centroid and box, which count only where visible, drop out, and with
    /// `--patch-weight` every patch target is "not here": a negative for the patch head
    /// too), and its BC loss is dropped: the expert's actions answer its own goal, not this
    /// one. Its interaction id stays (the family is the window's). Returns how many windows
    /// became negatives.
    pub fn negative_goals(&mut self, flags: &[bool]) -> usize {
        let src = self.goal_sources(flags);
        self.take_goals(&src);
        let keep: Vec<f32> = src
            .iter()
            .map(|s| if s.is_some() { 0.0 } else { 1.0 })
            .collect();
        let dev = self.goal_image.device();
        let k = Tensor::from_slice(&keep).to_device(dev).view([-1, 1]);
        let vis = self.aux.select(-1, 0) * k.to_kind(self.aux.kind());
        self.aux.select(-1, 0).copy_(&vis);
        self.bc_keep = &self.bc_keep * &k;
        src.iter().filter(|s| s.is_some()).count()
    }

    pub fn chunk(&self, t0: i64, len: i64) -> Batch {
        let n = |x: &Tensor| x.narrow(1, t0, len);
        let valid = n(&self.valid);
        let steps = valid.sum(Kind::Float).double_value(&[]) as usize;
        Batch {
            image: n(&self.image),
            goal_image: self.goal_image.shallow_clone(),
            goal_mask: self.goal_mask.shallow_clone(),
            obj_id: n(&self.obj_id),
            prev_buttons: n(&self.prev_buttons),
            prev_camera: n(&self.prev_camera),
            label_buttons: n(&self.label_buttons),
            label_camera: n(&self.label_camera),
            label_act: n(&self.label_act),
            aux: n(&self.aux),
            scene: self.scene.as_ref().map(n),
            valid,
            bc_keep: self.bc_keep.shallow_clone(),
            goal_task: self.goal_task.clone(),
            steps,
        }
    }
}

/// Per VPT button class: does it press attack or use? (The table behind `Batch::label_act`.)
pub fn act_classes() -> &'static [bool] {
    static TABLE: std::sync::OnceLock<Vec<bool>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        (0..BUTTON_CLASSES)
            .map(|c| {
                let e = agent_to_env(&AgentAction {
                    buttons: c as u16,
                    camera: 60,
                });
                e.attack || e.use_
            })
            .collect()
    })
}

/// A readable error for a missing set.
pub fn check_data_dir(dir: &std::path::Path) -> Result<()> {
    let m = dir.join(rocket_tasks::demo::MANIFEST_FILE);
    std::fs::metadata(&m).map(|_| ()).with_context(|| {
        format!(
            "--data {}: no {} (write one with `rocket-train expert`)",
            dir.display(),
            m.display()
        )
    })
}
