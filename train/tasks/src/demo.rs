//! Demonstrations: the expert's trajectories, stored for imitation learning.
//!
//! A demonstration set is a directory:
//!
//! * `demos.json`: the [`DemoManifest`]: format, frame size, counts, the shard list, where the
//!   tasks came from and how the expert ran.
//! * `shard-NNNNN.safetensors`: whole episodes, up to about [`DemoConfig::shard_frames`]
//!   frames a shard. Each shard is written to a temp file and renamed, so a shard that exists
//!   is complete. The manifest is rewritten after every shard.
//!
//! Tensors of a shard (N frames, E episodes, G goal views, K segments, S the frame size):
//!
//! | name | dtype | shape | what |
//! |---|---|---|---|
//! | `frames` | u8 | (N, S, S, 3) | what the agent saw before acting |
//! | `label_buttons`, `label_camera` | i32, u8 | (N) | the expert's action: VPT button and camera classes (the BC target) |
//! | `exec_buttons`, `exec_camera` | i32, u8 | (N) | what was executed (differs on perturbed steps); the next step's previous action |
//! | `perturbed` | u8 | (N) | 1 on perturbation steps |
//! | `reward` | f32 | (N) | the task's reward for the step |
//! | `aux` | f32 | (N, 7) | the target in the agent's own frame, from the id buffer: visible (0/1), centroid (y, x), box (x0, y0, x1, y1), all in [0, 1] (ROCKET-2's `aux_vis` layout and normalisation); zeros when not visible |
//! | `episodes` | i64 | (E, 6) | start, length, task id, obj_id, success (0/1), family index |
//! | `goal_images`, `goal_masks` | u8 | (G, S, S, 3), (G, S, S) | goal views and their 0/1 target masks |
//! | `segments` | i64 | (K, 5) | start, length, goal view index, obj_id, kind (0: the task's own goal view; 1: backward-relabelled) |
//! | `scene` | u64 | (N, (S/8)²) | only in sets with `config.scene`: per 8×8-pixel cell of each frame (row-major), the bit set of the [`scene_class`]es its id-buffer pixels show, every object of the frame and not just the target (the dense labels of `il --scene-weight`) |
//!
//! **Segments** are what training samples from: a run of frames with one goal. Each episode
//! gives one with the task's goal view O_g and mask M_g, rendered from the task record
//! at the frame size. It also gives one *backward-relabelled* segment, as ROCKET-2 builds
//! its training pairs: the goal is a later frame of the same trajectory, where the target is
//! visible, masked on the target's pixels in that frame. The segment runs from the episode's
//! start to that frame.

use crate::scene::{mask_stats, target_pixel_id};
use crate::task::{Family, Task};
use safetensors::tensor::{Dtype, TensorView};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The format tag in `demos.json`.
pub const DEMO_FORMAT: &str = "rocket-demos-v1";
/// The manifest's file name.
pub const MANIFEST_FILE: &str = "demos.json";
/// Length of a per-frame aux target.
pub const AUX_DIM: usize = 7;
/// Side of a `scene` label cell, pixels.
pub const SCENE_CELL: usize = 8;
/// Scene classes: block types by their `Block` discriminant (1..=26; 0 is air, never drawn),
/// mobs at [`SCENE_MOB_BASE`] + their `MobKind::ALL` index, arrows at [`SCENE_ARROW`].
pub const SCENE_CLASSES: usize = 45;
pub const SCENE_MOB_BASE: u32 = 32;
pub const SCENE_ARROW: u32 = 44;
/// The scene classes the task synthesizer draws entities from (its blocks and every mob
/// kind), as a bit set: what `il`'s `scene_f1` is measured on.
pub const SCENE_OBJECTS: u64 = {
    let blocks = crate::synth::BLOCKS;
    let mut m = 0u64;
    let mut i = 0;
    while i < blocks.len() {
        m |= 1 << (blocks[i] as u32);
        i += 1;
    }
    m | (((1u64 << voxel_sim::mob::MobKind::ALL.len()) - 1) << SCENE_MOB_BASE)
};

/// Why a demonstration set could not be written or read. Names the file and what was wrong.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: {message}", path.display())]
    Format { path: PathBuf, message: String },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DemoError + '_ {
    move |source| DemoError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// How a set is written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemoConfig {
    /// Frame (and goal view) size, pixels, square.
    pub image_size: usize,
    /// A shard is closed once it holds at least this many frames.
    pub shard_frames: usize,
    /// Whether to add a backward-relabelled segment per episode.
    pub relabel: bool,
    /// Shortest relabelled segment, frames.
    pub min_relabel_len: usize,
    /// Whether shards carry the `scene` tensor (per-cell class sets; sets written before it
    /// existed have none).
    #[serde(default)]
    pub scene: bool,
}

impl Default for DemoConfig {
    fn default() -> Self {
        DemoConfig {
            image_size: 64,
            shard_frames: 16_384,
            relabel: true,
            min_relabel_len: 16,
            scene: false,
        }
    }
}

/// `demos.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemoManifest {
    pub format: String,
    pub config: DemoConfig,
    pub shards: Vec<ShardEntry>,
    pub frames: usize,
    pub episodes: usize,
    pub successes: usize,
    pub segments: usize,
    /// Free-form provenance: the task store, the expert's settings, the command line.
    pub source: BTreeMap<String, String>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShardEntry {
    pub file: String,
    pub frames: usize,
    pub episodes: usize,
    pub segments: usize,
}

/// One step of an episode being recorded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRecord {
    pub label: export::vpt::AgentAction,
    pub executed: export::vpt::AgentAction,
    pub perturbed: bool,
    pub reward: f32,
    pub aux: [f32; AUX_DIM],
}

/// An episode in memory until it is added to the writer.
#[derive(Clone, Debug, Default)]
pub struct EpisodeRecord {
    pub task_id: u64,
    pub obj_id: i64,
    pub family: usize,
    pub success: bool,
    /// The approach rule held at some step ([`crate::TaskStep::reached`]); not stored in the
    /// set, only tallied.
    pub reached: bool,
    /// `steps.len()` frames of S×S×3.
    pub frames: Vec<u8>,
    pub steps: Vec<StepRecord>,
    /// The task's goal view and mask at S×S.
    pub goal: (Vec<u8>, Vec<u8>),
    /// The relabelled goal: the frame index used and the target's mask in it.
    pub relabel: Option<(usize, Vec<u8>)>,
    /// `steps.len()` × (S/8)² [`scene_cells`] bit sets (empty: not recorded; a set with
    /// `config.scene` needs them).
    pub scene: Vec<u64>,
}

/// The scene class of an id-buffer pixel (see [`SCENE_CLASSES`]); `None` for sky.
pub fn scene_class(id: u32, mobs: &[voxel_sim::mob::Mob]) -> Option<u32> {
    use voxel_sim::render::PixelId;
    match PixelId::decode(id) {
        PixelId::Sky => None,
        PixelId::Block { block, .. } => Some(block as u32),
        PixelId::Entity(i) => mobs.get(i as usize).map(|m| {
            let k = voxel_sim::mob::MobKind::ALL
                .iter()
                .position(|&k| k == m.kind)
                .unwrap_or(0);
            SCENE_MOB_BASE + k as u32
        }),
        PixelId::Projectile(_) => Some(SCENE_ARROW),
    }
}

/// The number of [`SCENE_CELL`]-pixel cells of a `size`×`size` frame (whole cells only).
pub fn scene_cell_count(size: usize) -> usize {
    (size / SCENE_CELL) * (size / SCENE_CELL)
}

/// Per [`SCENE_CELL`]-pixel cell of a `size`×`size` id buffer (row-major cells), the bit set
/// of the scene classes its pixels show. `size` must be a multiple of the cell.
pub fn scene_cells(ids: &[u32], size: usize, mobs: &[voxel_sim::mob::Mob]) -> Vec<u64> {
    let g = size / SCENE_CELL;
    let mut cells = vec![0u64; scene_cell_count(size)];
    for (y, row) in ids.chunks_exact(size).enumerate().take(g * SCENE_CELL) {
        let base = (y / SCENE_CELL) * g;
        for (x, &id) in row.iter().enumerate().take(g * SCENE_CELL) {
            if let Some(c) = scene_class(id, mobs) {
                cells[base + x / SCENE_CELL] |= 1u64 << c;
            }
        }
    }
    cells
}

/// The aux target of one frame: the target's pixels in the agent's own id buffer.
pub fn aux_target(
    task: &Task,
    mobs: &[voxel_sim::mob::Mob],
    ids: &[u32],
    size: usize,
) -> [f32; AUX_DIM] {
    let Some(id) = target_pixel_id(&task.target, mobs) else {
        return [0.0; AUX_DIM];
    };
    aux_of_mask(mask_stats(ids, size, id), size, size)
}

/// The aux target of a mask's statistics in a `width × height` frame, in ROCKET-2's layout:
/// exist, point (y, x), box (x0, y0, x1, y1), all in [0, 1]; zeros when the mask is empty.
pub fn aux_of_mask(stats: Option<crate::MaskStats>, width: usize, height: usize) -> [f32; AUX_DIM] {
    match stats {
        Some(s) if s.pixels > 0 => {
            let (c, b) = s.normalised(width, height);
            [
                1.0,
                c[1] as f32,
                c[0] as f32,
                b[0] as f32,
                b[1] as f32,
                b[2] as f32,
                b[3] as f32,
            ]
        }
        _ => [0.0; AUX_DIM],
    }
}

/// The 0/1 mask of the target's pixels in an id buffer.
pub fn target_mask(task: &Task, mobs: &[voxel_sim::mob::Mob], ids: &[u32]) -> Vec<u8> {
    let id = target_pixel_id(&task.target, mobs);
    ids.iter().map(|&p| u8::from(Some(p) == id)).collect()
}

/// The family's index in [`Family::ALL`] order.
pub fn family_index(f: Family) -> usize {
    Family::ALL.iter().position(|&g| g == f).unwrap_or(0)
}

#[derive(Default)]
struct ShardBuf {
    frames: Vec<u8>,
    label_buttons: Vec<i32>,
    label_camera: Vec<u8>,
    exec_buttons: Vec<i32>,
    exec_camera: Vec<u8>,
    perturbed: Vec<u8>,
    reward: Vec<f32>,
    aux: Vec<f32>,
    scene: Vec<u64>,
    episodes: Vec<i64>,
    goal_images: Vec<u8>,
    goal_masks: Vec<u8>,
    segments: Vec<i64>,
}

impl ShardBuf {
    fn frames(&self) -> usize {
        self.label_camera.len()
    }
}

/// Plain old data as little-endian bytes (a safetensors tensor's payload).
pub fn bytes_of<T: Copy>(v: &[T]) -> &[u8] {
    // SAFETY: plain old data (integers and floats) viewed as bytes, little-endian on every
    // platform this builds for (safetensors is little-endian).
    unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<u8>(), std::mem::size_of_val(v)) }
}

/// Writes a demonstration set shard by shard.
pub struct DemoWriter {
    dir: PathBuf,
    manifest: DemoManifest,
    buf: ShardBuf,
}

impl DemoWriter {
    /// Starts a set in `dir` (created; refuses a directory that already holds a manifest).
    pub fn create(
        dir: &Path,
        config: DemoConfig,
        source: BTreeMap<String, String>,
    ) -> Result<Self, DemoError> {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let m = dir.join(MANIFEST_FILE);
        if m.exists() {
            return Err(DemoError::Format {
                path: m,
                message: "a demonstration set is already here; write to a new directory".into(),
            });
        }
        Ok(DemoWriter {
            dir: dir.to_path_buf(),
            manifest: DemoManifest {
                format: DEMO_FORMAT.into(),
                config,
                shards: Vec::new(),
                frames: 0,
                episodes: 0,
                successes: 0,
                segments: 0,
                source,
            },
            buf: ShardBuf::default(),
        })
    }

    /// The set's directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn manifest(&self) -> &DemoManifest {
        &self.manifest
    }

    /// Adds an episode; closes the shard once it is full.
    pub fn add(&mut self, ep: &EpisodeRecord) -> Result<(), DemoError> {
        let s = self.manifest.config.image_size;
        let n = ep.steps.len();
        if n == 0
            || ep.frames.len() != n * s * s * 3
            || ep.goal.0.len() != s * s * 3
            || ep.goal.1.len() != s * s
        {
            return Err(DemoError::Format {
                path: self.dir.clone(),
                message: format!(
                    "episode of task {}: {n} steps but {} frame bytes (expected {} at {s}×{s}), goal {} + {} bytes",
                    ep.task_id,
                    ep.frames.len(),
                    n * s * s * 3,
                    ep.goal.0.len(),
                    ep.goal.1.len()
                ),
            });
        }
        let cells = scene_cell_count(s);
        if self.manifest.config.scene && (s % SCENE_CELL != 0 || ep.scene.len() != n * cells) {
            return Err(DemoError::Format {
                path: self.dir.clone(),
                message: format!(
                    "episode of task {}: the set records scene labels, expected {n} × {cells} cells of {SCENE_CELL} px at {s}×{s}, got {}",
                    ep.task_id,
                    ep.scene.len()
                ),
            });
        }
        let b = &mut self.buf;
        let start = b.frames() as i64;
        b.frames.extend_from_slice(&ep.frames);
        if self.manifest.config.scene {
            b.scene.extend_from_slice(&ep.scene);
        }
        for st in &ep.steps {
            b.label_buttons.push(i32::from(st.label.buttons));
            b.label_camera.push(st.label.camera);
            b.exec_buttons.push(i32::from(st.executed.buttons));
            b.exec_camera.push(st.executed.camera);
            b.perturbed.push(u8::from(st.perturbed));
            b.reward.push(st.reward);
            b.aux.extend_from_slice(&st.aux);
        }
        b.episodes.extend_from_slice(&[
            start,
            n as i64,
            ep.task_id as i64,
            ep.obj_id,
            i64::from(ep.success),
            ep.family as i64,
        ]);
        let add_goal = |b: &mut ShardBuf, rgb: &[u8], mask: &[u8], len: usize, kind: i64| {
            let g = (b.goal_masks.len() / (s * s)) as i64;
            b.goal_images.extend_from_slice(rgb);
            b.goal_masks.extend_from_slice(mask);
            b.segments
                .extend_from_slice(&[start, len as i64, g, ep.obj_id, kind]);
        };
        add_goal(b, &ep.goal.0, &ep.goal.1, n, 0);
        let mut segments = 1;
        if let Some((t, mask)) = &ep.relabel {
            if self.manifest.config.relabel && *t < n && mask.len() == s * s {
                let rgb = ep.frames[t * s * s * 3..(t + 1) * s * s * 3].to_vec();
                add_goal(b, &rgb, mask, t + 1, 1);
                segments += 1;
            }
        }
        self.manifest.frames += n;
        self.manifest.episodes += 1;
        self.manifest.successes += usize::from(ep.success);
        self.manifest.segments += segments;
        if self.buf.frames() >= self.manifest.config.shard_frames {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), DemoError> {
        let b = std::mem::take(&mut self.buf);
        let n = b.frames();
        if n == 0 {
            return Ok(());
        }
        let s = self.manifest.config.image_size;
        let e = b.episodes.len() / 6;
        let g = b.goal_masks.len() / (s * s);
        let k = b.segments.len() / 5;
        let file = format!("shard-{:05}.safetensors", self.manifest.shards.len());
        let path = self.dir.join(&file);
        let fmt = |m: String| DemoError::Format {
            path: path.clone(),
            message: m,
        };
        let mut tensors: Vec<(&str, Dtype, Vec<usize>, &[u8])> = vec![
            ("frames", Dtype::U8, vec![n, s, s, 3], &b.frames),
            (
                "label_buttons",
                Dtype::I32,
                vec![n],
                bytes_of(&b.label_buttons),
            ),
            ("label_camera", Dtype::U8, vec![n], &b.label_camera),
            (
                "exec_buttons",
                Dtype::I32,
                vec![n],
                bytes_of(&b.exec_buttons),
            ),
            ("exec_camera", Dtype::U8, vec![n], &b.exec_camera),
            ("perturbed", Dtype::U8, vec![n], &b.perturbed),
            ("reward", Dtype::F32, vec![n], bytes_of(&b.reward)),
            ("aux", Dtype::F32, vec![n, AUX_DIM], bytes_of(&b.aux)),
            ("episodes", Dtype::I64, vec![e, 6], bytes_of(&b.episodes)),
            ("goal_images", Dtype::U8, vec![g, s, s, 3], &b.goal_images),
            ("goal_masks", Dtype::U8, vec![g, s, s], &b.goal_masks),
            ("segments", Dtype::I64, vec![k, 5], bytes_of(&b.segments)),
        ];
        if self.manifest.config.scene {
            let cells = scene_cell_count(s);
            tensors.push(("scene", Dtype::U64, vec![n, cells], bytes_of(&b.scene)));
        }
        let mut views = Vec::with_capacity(tensors.len());
        for (name, dtype, shape, data) in tensors {
            let v = TensorView::new(dtype, shape, data).map_err(|e| fmt(format!("{name}: {e}")))?;
            views.push((name, v));
        }
        let tmp = path.with_extension("safetensors.tmp");
        safetensors::serialize_to_file(views, None, &tmp).map_err(|e| fmt(e.to_string()))?;
        std::fs::rename(&tmp, &path).map_err(io(&path))?;
        self.manifest.shards.push(ShardEntry {
            file,
            frames: n,
            episodes: e,
            segments: k,
        });
        self.write_manifest()
    }

    fn write_manifest(&self) -> Result<(), DemoError> {
        let path = self.dir.join(MANIFEST_FILE);
        let tmp = path.with_extension("json.tmp");
        let text = serde_json::to_string_pretty(&self.manifest).expect("a manifest serializes");
        std::fs::write(&tmp, text + "\n").map_err(io(&tmp))?;
        std::fs::rename(&tmp, &path).map_err(io(&path))
    }

    /// Writes the last shard and the manifest.
    pub fn finish(mut self) -> Result<DemoManifest, DemoError> {
        self.flush()?;
        self.write_manifest()?;
        Ok(self.manifest)
    }
}

/// One shard, read into memory.
#[derive(Clone, Debug)]
pub struct Shard {
    pub image_size: usize,
    pub frames: Vec<u8>,
    pub label_buttons: Vec<i32>,
    pub label_camera: Vec<u8>,
    pub exec_buttons: Vec<i32>,
    pub exec_camera: Vec<u8>,
    pub perturbed: Vec<u8>,
    pub reward: Vec<f32>,
    pub aux: Vec<f32>,
    /// (N, (S/8)²) scene-cell bit sets; empty when the set has none (`config.scene` off).
    pub scene: Vec<u64>,
    /// (E, 6), see the module docs.
    pub episodes: Vec<[i64; 6]>,
    pub goal_images: Vec<u8>,
    pub goal_masks: Vec<u8>,
    /// (K, 5), see the module docs.
    pub segments: Vec<[i64; 5]>,
}

impl Shard {
    pub fn len(&self) -> usize {
        self.label_camera.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A safetensors payload back into plain old data (the inverse of [`bytes_of`]).
pub fn pod<T: Copy + Default>(bytes: &[u8]) -> Vec<T> {
    let n = bytes.len() / std::mem::size_of::<T>();
    let mut v = vec![T::default(); n];
    // SAFETY: `v` has room for exactly `bytes.len()` bytes of plain old data.
    unsafe {
        std::ptr::copy_nonoverlapping(
            bytes.as_ptr(),
            v.as_mut_ptr().cast::<u8>(),
            n * std::mem::size_of::<T>(),
        );
    }
    v
}

/// A demonstration set on disk: the manifest, and its shards read one at a time.
#[derive(Clone, Debug)]
pub struct DemoSet {
    pub dir: PathBuf,
    pub manifest: DemoManifest,
}

impl DemoSet {
    pub fn open(dir: &Path) -> Result<Self, DemoError> {
        let path = dir.join(MANIFEST_FILE);
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        let manifest: DemoManifest =
            serde_json::from_str(&text).map_err(|e| DemoError::Format {
                path: path.clone(),
                message: format!("not a demonstration manifest: {e}"),
            })?;
        if manifest.format != DEMO_FORMAT {
            return Err(DemoError::Format {
                path,
                message: format!("format `{}`, expected `{DEMO_FORMAT}`", manifest.format),
            });
        }
        Ok(DemoSet {
            dir: dir.to_path_buf(),
            manifest,
        })
    }

    /// Reads shard `i` and checks every tensor's dtype and shape against the manifest.
    pub fn shard(&self, i: usize) -> Result<Shard, DemoError> {
        self.load(i, true).map(|(s, _)| s)
    }

    /// Shard `i` without its frames in memory: everything else is read and checked as by
    /// [`DemoSet::shard`] (`frames` is left empty), and the frames are read from the file on
    /// demand through the returned [`FrameFile`]. A trainer streams from this: what it holds
    /// is ~45 bytes a frame (plus the goals) instead of S×S×3, and the page cache keeps what
    /// fits.
    pub fn shard_streamed(&self, i: usize) -> Result<(Shard, FrameFile), DemoError> {
        self.load(i, false)
    }

    fn load(&self, i: usize, with_frames: bool) -> Result<(Shard, FrameFile), DemoError> {
        let entry = self
            .manifest
            .shards
            .get(i)
            .ok_or_else(|| DemoError::Format {
                path: self.dir.join(MANIFEST_FILE),
                message: format!("no shard {i} (the set has {})", self.manifest.shards.len()),
            })?;
        let path = self.dir.join(&entry.file);
        let file = SafetensorsFile::open(&path)?;
        let s = self.manifest.config.image_size;
        let (n, e, k) = (entry.frames, entry.episodes, entry.segments);
        let g_len = file.shape("goal_masks").first().copied().unwrap_or(0);
        let t = |name: &str, dtype: Dtype, shape: &[usize]| file.read(name, dtype, shape);
        let episodes: Vec<i64> = pod(&t("episodes", Dtype::I64, &[e, 6])?);
        let segments: Vec<i64> = pod(&t("segments", Dtype::I64, &[k, 5])?);
        let frame_bytes = s * s * 3;
        let frames_at = file.range("frames", Dtype::U8, &[n, s, s, 3])?.0;
        let shard = Shard {
            image_size: s,
            frames: if with_frames {
                t("frames", Dtype::U8, &[n, s, s, 3])?
            } else {
                Vec::new()
            },
            label_buttons: pod(&t("label_buttons", Dtype::I32, &[n])?),
            label_camera: t("label_camera", Dtype::U8, &[n])?,
            exec_buttons: pod(&t("exec_buttons", Dtype::I32, &[n])?),
            exec_camera: t("exec_camera", Dtype::U8, &[n])?,
            perturbed: t("perturbed", Dtype::U8, &[n])?,
            reward: pod(&t("reward", Dtype::F32, &[n])?),
            aux: pod(&t("aux", Dtype::F32, &[n, AUX_DIM])?),
            scene: if self.manifest.config.scene {
                let cells = scene_cell_count(s);
                pod(&t("scene", Dtype::U64, &[n, cells])?)
            } else {
                Vec::new()
            },
            episodes: episodes
                .chunks_exact(6)
                .map(|c| c.try_into().expect("6"))
                .collect(),
            goal_images: t("goal_images", Dtype::U8, &[g_len, s, s, 3])?,
            goal_masks: t("goal_masks", Dtype::U8, &[g_len, s, s])?,
            segments: segments
                .chunks_exact(5)
                .map(|c| c.try_into().expect("5"))
                .collect(),
        };
        for seg in &shard.segments {
            let (start, len, goal) = (seg[0], seg[1], seg[2]);
            if start < 0
                || len < 1
                || (start + len) as usize > n
                || goal < 0
                || goal as usize >= g_len
            {
                return Err(DemoError::Format {
                    path,
                    message: format!(
                        "segment {seg:?} outside the shard's {n} frames / {g_len} goals"
                    ),
                });
            }
        }
        let frames = FrameFile {
            path,
            file: file.file,
            offset: frames_at,
            frame_bytes,
            frames: n,
        };
        Ok((shard, frames))
    }
}

/// A tensor's entry in a safetensors header: (dtype, shape, absolute byte range).
type TensorEntry = (String, Vec<usize>, (u64, u64));

/// A safetensors file's header, its tensors read by byte range (not the whole file).
struct SafetensorsFile {
    path: PathBuf,
    file: std::fs::File,
    /// name → its entry.
    tensors: BTreeMap<String, TensorEntry>,
}

impl SafetensorsFile {
    fn open(path: &Path) -> Result<Self, DemoError> {
        use std::os::unix::fs::FileExt;
        let bad = |message: String| DemoError::Format {
            path: path.to_path_buf(),
            message,
        };
        let file = std::fs::File::open(path).map_err(io(path))?;
        let len = file.metadata().map_err(io(path))?.len();
        let mut h8 = [0u8; 8];
        file.read_exact_at(&mut h8, 0)
            .map_err(|_| bad(format!("not a safetensors file: {len} bytes, no header")))?;
        let hlen = u64::from_le_bytes(h8);
        if hlen > len.saturating_sub(8) || hlen > 100_000_000 {
            return Err(bad(format!(
                "not a safetensors file: a {hlen}-byte header in a {len}-byte file"
            )));
        }
        let mut hb = vec![0u8; hlen as usize];
        file.read_exact_at(&mut hb, 8).map_err(io(path))?;
        let header: BTreeMap<String, serde_json::Value> = serde_json::from_slice(&hb)
            .map_err(|e| bad(format!("not a safetensors file: header: {e}")))?;
        let data = 8 + hlen;
        let mut tensors = BTreeMap::new();
        for (name, v) in header {
            if name == "__metadata__" {
                continue;
            }
            let dtype = v["dtype"].as_str().unwrap_or("").to_string();
            let shape: Option<Vec<usize>> = v["shape"]
                .as_array()
                .and_then(|a| a.iter().map(|x| x.as_u64().map(|x| x as usize)).collect());
            let offs: Option<Vec<u64>> = v["data_offsets"]
                .as_array()
                .and_then(|a| a.iter().map(|x| x.as_u64()).collect());
            let (Some(shape), Some([a, b])) =
                (shape, offs.as_deref().map(|o| [o[0], o[o.len() - 1]]))
            else {
                return Err(bad(format!(
                    "tensor `{name}`: no shape or data_offsets in the header"
                )));
            };
            if a > b || data + b > len {
                return Err(bad(format!(
                    "tensor `{name}`: bytes {a}..{b} past the end of the {len}-byte file (truncated?)"
                )));
            }
            tensors.insert(name, (dtype, shape, (data + a, data + b)));
        }
        Ok(SafetensorsFile {
            path: path.to_path_buf(),
            file,
            tensors,
        })
    }

    fn shape(&self, name: &str) -> Vec<usize> {
        self.tensors
            .get(name)
            .map(|t| t.1.clone())
            .unwrap_or_default()
    }

    /// The byte range of `name`, checked against the expected dtype and shape.
    fn range(&self, name: &str, dtype: Dtype, shape: &[usize]) -> Result<(u64, u64), DemoError> {
        let bad = |message: String| DemoError::Format {
            path: self.path.clone(),
            message,
        };
        let Some((d, sh, r)) = self.tensors.get(name) else {
            return Err(bad(format!("tensor `{name}`: not in the file")));
        };
        let want = format!("{dtype:?}");
        if *d != want || sh != shape {
            return Err(bad(format!(
                "tensor `{name}`: {d} {sh:?}, expected {want} {shape:?}"
            )));
        }
        let size = shape.iter().product::<usize>() * dtype.bitsize() / 8;
        if (r.1 - r.0) as usize != size {
            return Err(bad(format!(
                "tensor `{name}`: {} bytes, expected {size} for {want} {shape:?}",
                r.1 - r.0
            )));
        }
        Ok(*r)
    }

    fn read(&self, name: &str, dtype: Dtype, shape: &[usize]) -> Result<Vec<u8>, DemoError> {
        use std::os::unix::fs::FileExt;
        let (a, b) = self.range(name, dtype, shape)?;
        let mut v = vec![0u8; (b - a) as usize];
        self.file.read_exact_at(&mut v, a).map_err(io(&self.path))?;
        Ok(v)
    }
}

/// The frames of one shard on disk, read by range ([`DemoSet::shard_streamed`]).
#[derive(Debug)]
pub struct FrameFile {
    path: PathBuf,
    file: std::fs::File,
    offset: u64,
    frame_bytes: usize,
    frames: usize,
}

impl FrameFile {
    /// Frames `start .. start + out.len() / frame_bytes` into `out`.
    pub fn read(&self, start: usize, out: &mut [u8]) -> Result<(), DemoError> {
        use std::os::unix::fs::FileExt;
        let count = out.len() / self.frame_bytes;
        if out.len() % self.frame_bytes != 0 || start + count > self.frames {
            return Err(DemoError::Format {
                path: self.path.clone(),
                message: format!(
                    "frames {start}..{} of a shard of {} ({} bytes a frame, {} asked)",
                    start + count,
                    self.frames,
                    self.frame_bytes,
                    out.len()
                ),
            });
        }
        self.file
            .read_exact_at(out, self.offset + (start * self.frame_bytes) as u64)
            .map_err(io(&self.path))
    }

    pub fn len(&self) -> usize {
        self.frames
    }

    pub fn is_empty(&self) -> bool {
        self.frames == 0
    }
}

/// Runs the expert on `task` and records the episode at `size`×`size` (the env must render
/// at that size): frames, labels, executed actions, rewards, aux targets, the task's goal
/// view (rendered from the record) and the relabelled goal. The relabelled goal is the last
/// frame with at least `min_pixels` target pixels that leaves a segment of at least
/// `min_len` frames.
pub fn record_episode(
    env: &mut crate::TaskEnv,
    task: &Task,
    expert: &mut crate::expert::Expert,
    goals: &mut crate::GoalRenderer,
    min_len: usize,
) -> Result<EpisodeRecord, crate::TaskError> {
    let (w, h) = (env.obs().width, env.obs().height);
    let goal = goals.goal(task, w, h)?;
    record_episode_with::<crate::TaskError>(env, task, expert, &goal, min_len, &mut |_, _| Ok(None))
}

/// What a learner executes in place of the expert (DAgger): `Ok(None)` runs the expert's own
/// step (its perturbations included), `Ok(Some(a))` runs `a`, labelled with the expert's
/// action in the same state. Called after the expert has seen the state, before the step.
pub type Executor<'a, E> = dyn FnMut(&mut crate::TaskEnv, &crate::expert::ExpertAction) -> Result<Option<voxel_sim::Action>, E>
    + 'a;

/// [`record_episode`] with another policy in control (DAgger): every step the expert labels the
/// state and `exec` decides what is executed; a step it takes over is recorded as perturbed
/// (executed ≠ the expert's choice). The env is reset here; `exec` sees the episode from its
/// first frame. `goal` is the task's goal view at the env's frame size (rendered once by the
/// caller, which may also hand it to the learner).
pub fn record_episode_with<E: From<crate::TaskError>>(
    env: &mut crate::TaskEnv,
    task: &Task,
    expert: &mut crate::expert::Expert,
    goal: &crate::GoalView,
    min_len: usize,
    exec: &mut Executor<'_, E>,
) -> Result<EpisodeRecord, E> {
    let first = env.reset(task)?;
    let size = first.width;
    let mut frames = first.rgb.to_vec();
    // The latest frame that can be a relabelled goal: enough target pixels, and a segment of
    // at least `min_len` frames up to it.
    let mut relabel: Option<(usize, Vec<u8>)> = None;
    let mut steps = Vec::new();
    let mut scene = Vec::new();
    let (mut success, mut reached) = (false, false);
    expert.reset();
    const MIN_PIXELS: u32 = 6;
    while !env.done() {
        // The frame the agent sees now (the last one pushed) and its target statistics.
        let obs = env.obs();
        let ids = obs.ids.expect("TaskEnv draws ids");
        let mobs = &env.env().mobs;
        let aux = aux_target(task, mobs, ids, size);
        if size % SCENE_CELL == 0 {
            scene.extend(scene_cells(ids, size, mobs));
        }
        let t = steps.len();
        if aux[0] > 0.0 && t + 1 >= min_len {
            let mask = target_mask(task, mobs, ids);
            let px = mask.iter().map(|&m| u32::from(m)).sum::<u32>();
            if px >= MIN_PIXELS {
                relabel = Some((t, mask));
            }
        }
        let mut a = expert.act(env);
        if let Some(x) = exec(env, &a)? {
            a.executed = x;
            a.perturbed = true;
        }
        let (_, step) = env.step(&a.executed);
        success |= step.success;
        reached |= step.reached;
        steps.push(StepRecord {
            label: crate::expert::classes(&a.label),
            executed: crate::expert::classes(&a.executed),
            perturbed: a.perturbed,
            reward: step.reward,
            aux,
        });
        if !env.done() {
            frames.extend_from_slice(env.obs().rgb);
        }
    }
    Ok(EpisodeRecord {
        task_id: task.id,
        obj_id: task.obj_id,
        family: family_index(task.family),
        success,
        reached,
        frames,
        steps,
        goal: (goal.rgb.clone(), goal.mask.clone()),
        relabel,
        scene,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use voxel_sim::render::{block_id, entity_id, projectile_id};
    use voxel_sim::Block;

    #[test]
    fn scene_cells_set_each_cells_classes_from_the_id_buffer() {
        // A 16×16 id buffer: 2×2 cells of 8 px, sky except what is drawn below.
        let mut ids = vec![0u32; 16 * 16];
        ids[3 * 16 + 2] = block_id(Block::Chest, 1, 2, 3); // cell (0, 0)
        ids[3 * 16 + 5] = block_id(Block::Stone, 9, 9, 9); // cell (0, 0)
        ids[2 * 16 + 8] = block_id(Block::Lava, 0, 0, 0); // cell (0, 1): x = 8 starts it
        ids[15 * 16 + 15] = entity_id(0); // cell (1, 1): mobs[0]
        ids[9 * 16] = projectile_id(0); // cell (1, 0)
        let mob = voxel_sim::mob::Mob::new(voxel_sim::mob::MobKind::Pig, [0.5, 64.0, 0.5]);
        let cells = scene_cells(&ids, 16, std::slice::from_ref(&mob));
        let pig = SCENE_MOB_BASE + 2; // MobKind::ALL[2]
        assert_eq!(
            cells,
            [
                (1 << Block::Chest as u32) | (1 << Block::Stone as u32),
                1 << Block::Lava as u32,
                1 << SCENE_ARROW,
                1 << pig,
            ]
        );
        assert!(SCENE_OBJECTS & (1 << Block::Chest as u32) != 0);
        assert!(SCENE_OBJECTS & (1 << pig) != 0);
        assert_eq!(SCENE_OBJECTS & (1 << Block::Stone as u32), 0);
        assert_eq!(SCENE_OBJECTS >> SCENE_CLASSES, 0);
        // An entity index past the mob list (a stale id) has no class, not a panic.
        assert_eq!(scene_class(entity_id(5), &[]), None);
    }
}
