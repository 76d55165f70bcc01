//! Building a task's scene and reading its target out of an id buffer: one code path for
//! synthesis (which checks visibility), the on-demand goal render and [`crate::TaskEnv`], so
//! what was checked is what is replayed.

use crate::task::{Entity, Target, Task};
use crate::TaskError;
use voxel_sim::mob::Mob;
use voxel_sim::render::{block_id, entity_id, Camera, Renderer};
use voxel_sim::{Block, World};

/// The goal view's reference size (the MineRL frame, for people and for the pixel floor).
pub const GOAL_REF_SIZE: (usize, usize) = (640, 360);

/// Sets the task's blocks in `world`; returns the cells and what they held before, in
/// order, for [`undo_blocks`]. Fails when a block cannot be set (outside the world's height).
pub fn place_blocks(
    world: &mut World,
    entities: &[Entity],
) -> Result<Vec<([i32; 3], Block)>, [i32; 3]> {
    let mut undo = Vec::new();
    for e in entities {
        if let Entity::Block { block, pos } = *e {
            let old = world.get(pos[0], pos[1], pos[2]);
            if !world.set(pos[0], pos[1], pos[2], block) {
                undo_blocks(world, &undo);
                return Err(pos);
            }
            undo.push((pos, old));
        }
    }
    Ok(undo)
}

/// The error for a task whose block [`place_blocks`] could not set.
pub fn block_outside_world(task: &Task, pos: [i32; 3]) -> TaskError {
    TaskError::Invalid {
        task: task.id,
        field: "entities.pos",
        expected: format!("a block inside the world's height (got {pos:?})"),
    }
}

/// Restores what [`place_blocks`] changed (last first, so repeated cells end as they began).
pub fn undo_blocks(world: &mut World, undo: &[([i32; 3], Block)]) {
    for &(p, b) in undo.iter().rev() {
        world.set(p[0], p[1], p[2], b);
    }
}

/// The task's mobs as the env spawns them: record order, full health, the recorded yaw.
pub fn spawn_mobs(entities: &[Entity]) -> Vec<Mob> {
    entities
        .iter()
        .filter_map(|e| match *e {
            Entity::Mob { mob, pos, yaw, uid } => {
                let mut m = Mob::new(mob, pos);
                m.uid = uid;
                m.body.yaw = yaw;
                Some(m)
            }
            Entity::Block { .. } => None,
        })
        .collect()
}

/// The pixel id the target has in a frame drawn with `mobs` (`None`: a mob target that is
/// not among them, e.g. killed).
pub fn target_pixel_id(target: &Target, mobs: &[Mob]) -> Option<u32> {
    match *target {
        Target::Block { block, pos } => Some(block_id(block, pos[0], pos[1], pos[2])),
        Target::Mob { uid, .. } => mobs.iter().position(|m| m.uid == uid).map(entity_id),
    }
}

/// The pixel id of each entity in a frame drawn with `mobs` (`None` for a mob not there).
pub fn entity_pixel_ids(entities: &[Entity], mobs: &[Mob]) -> Vec<Option<u32>> {
    entities
        .iter()
        .map(|e| target_pixel_id(&e.target(), mobs))
        .collect()
}

/// Where a mask lies in its frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaskStats {
    pub pixels: u32,
    /// Mean of the pixel centres `[x, y]`, in pixels.
    pub centroid: [f64; 2],
    /// `[x0, y0, x1, y1]`, pixel edges (x1, y1 exclusive).
    pub bbox: [f64; 4],
}

impl MaskStats {
    /// Centroid and box divided by the frame size.
    pub fn normalised(&self, width: usize, height: usize) -> ([f64; 2], [f64; 4]) {
        let (w, h) = (width as f64, height as f64);
        (
            [self.centroid[0] / w, self.centroid[1] / h],
            [
                self.bbox[0] / w,
                self.bbox[1] / h,
                self.bbox[2] / w,
                self.bbox[3] / h,
            ],
        )
    }
}

/// Accumulates the mask of one id.
#[derive(Clone, Copy, Debug)]
struct Acc {
    n: u64,
    sx: f64,
    sy: f64,
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

impl Acc {
    const EMPTY: Acc = Acc {
        n: 0,
        sx: 0.0,
        sy: 0.0,
        x0: usize::MAX,
        y0: usize::MAX,
        x1: 0,
        y1: 0,
    };
    fn add(&mut self, x: usize, y: usize) {
        self.n += 1;
        self.sx += x as f64 + 0.5;
        self.sy += y as f64 + 0.5;
        self.x0 = self.x0.min(x);
        self.y0 = self.y0.min(y);
        self.x1 = self.x1.max(x + 1);
        self.y1 = self.y1.max(y + 1);
    }
    fn stats(&self) -> Option<MaskStats> {
        (self.n > 0).then(|| MaskStats {
            pixels: self.n as u32,
            centroid: [self.sx / self.n as f64, self.sy / self.n as f64],
            bbox: [
                self.x0 as f64,
                self.y0 as f64,
                self.x1 as f64,
                self.y1 as f64,
            ],
        })
    }
}

/// The mask statistics of each id in `wanted` (one pass over the frame).
pub fn mask_stats_many(
    ids: &[u32],
    width: usize,
    wanted: &[Option<u32>],
) -> Vec<Option<MaskStats>> {
    let mut acc = vec![Acc::EMPTY; wanted.len()];
    for (i, &id) in ids.iter().enumerate() {
        if id == 0 {
            continue;
        }
        if let Some(k) = wanted.iter().position(|w| *w == Some(id)) {
            acc[k].add(i % width, i / width);
        }
    }
    acc.iter().map(Acc::stats).collect()
}

/// The mask statistics of one id.
pub fn mask_stats(ids: &[u32], width: usize, id: u32) -> Option<MaskStats> {
    mask_stats_many(ids, width, &[Some(id)])[0]
}

/// A rendered goal view: RGB, the exact target mask (1 on the target's pixels, else 0), the
/// id buffer and the mask's statistics at this size.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalView {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
    pub mask: Vec<u8>,
    pub ids: Vec<u32>,
    /// `None` when the target shows no pixel at this size (a tiny target at a tiny size).
    pub stats: Option<MaskStats>,
}

/// Renders goal views (and other views of a task's scene) on demand, deterministically, at
/// any size, keeping one renderer per size so that tasks of the same world share the chunk
/// meshes.
#[derive(Debug, Default)]
pub struct GoalRenderer {
    renderers: Vec<Renderer>,
}

impl GoalRenderer {
    pub fn new() -> Self {
        Self::default()
    }

    fn renderer(&mut self, width: usize, height: usize) -> &mut Renderer {
        let i = match self
            .renderers
            .iter()
            .position(|r| r.camera.width == width && r.camera.height == height)
        {
            Some(i) => i,
            None => {
                self.renderers
                    .push(Renderer::new(Camera::minerl(width, height)));
                self.renderers.len() - 1
            }
        };
        &mut self.renderers[i]
    }

    /// The goal view O_g with its mask M_g at `width × height` ([`Camera::minerl`]).
    pub fn goal(
        &mut self,
        task: &Task,
        width: usize,
        height: usize,
    ) -> Result<GoalView, TaskError> {
        self.view(task, &task.goal.pose.view(), width, height)
    }

    /// The task's scene as it is at reset (blocks placed, mobs at their spawn) seen from
    /// `view`; the mask is the target's.
    pub fn view(
        &mut self,
        task: &Task,
        view: &voxel_sim::render::View,
        width: usize,
        height: usize,
    ) -> Result<GoalView, TaskError> {
        if width == 0 || height == 0 {
            return Err(TaskError::Size { width, height });
        }
        let mut world = World::new(task.world.gen(task.seed));
        place_blocks(&mut world, &task.entities).map_err(|pos| block_outside_world(task, pos))?;
        let mobs = spawn_mobs(&task.entities);
        let n = width * height;
        let (mut rgb, mut ids) = (vec![0u8; 3 * n], vec![0u32; n]);
        self.renderer(width, height)
            .render(&world, view, &mobs, &mut rgb, &mut ids);
        let id = target_pixel_id(&task.target, &mobs).ok_or(TaskError::Invalid {
            task: task.id,
            field: "target",
            expected: "one of the task's entities".into(),
        })?;
        let mask: Vec<u8> = ids.iter().map(|&v| (v == id) as u8).collect();
        let stats = mask_stats(&ids, width, id);
        Ok(GoalView {
            width,
            height,
            rgb,
            mask,
            ids,
            stats,
        })
    }
}
