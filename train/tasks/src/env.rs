//! [`TaskEnv`]: a [`PixelEnv`] that replays a task's record and scores it with the task's
//! binary outcome reward.
//!
//! `reset(&task)` rebuilds the situation exactly: the world from the seed, the blocks
//! `/setblock` placed and the mobs `/summon`ed in record order (uids 1, 2, …, checked),
//! the inventory, the selected slot and the start pose, then renders the first frame.
//! The same task gives bit-identical frames under the same actions.
//!
//! Success (reward 1, the episode ends as terminated), from the step's simulator events:
//!
//! | family | success |
//! |---|---|
//! | approach | the agent's eye within [`APPROACH_DISTANCE`] of the target's box and at least one target pixel in its own frame (the room's rule: near and in view) |
//! | break | `MineBlock` at the target's position |
//! | interact | `InteractBlock` at the target's position (`use` opened it) |
//! | melee_hunt | `KillEntity` of the target's uid, by melee |
//! | archery | `KillEntity` of the target's uid, by one of the agent's arrows |
//!
//! Anything else gives 0: breaking, using or killing another entity (counted in
//! [`TaskStep::wrong_target`]) does not end the episode. The agent's death ends it as
//! terminated with 0; the time limit ends it as truncated.

use crate::scene::{block_outside_world, place_blocks, target_pixel_id, GoalRenderer, GoalView};
use crate::task::{Entity, Family, Target, Task};
use crate::TaskError;
use voxel_sim::item::Stack;
use voxel_sim::physics::Aabb;
use voxel_sim::pixel_env::{Obs, ObsConfig, PixelEnv};
use voxel_sim::{Action, Env, EnvConfig, Event, Info, KillCause};

/// The approach radius: from the agent's eye to the nearest point of the target's box.
pub const APPROACH_DISTANCE: f64 = 2.5;

/// One step of a task episode.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskStep {
    /// 1 on the success step, else 0.
    pub reward: f32,
    pub success: bool,
    /// Success or the agent's death.
    pub terminated: bool,
    /// The time limit was reached.
    pub truncated: bool,
    /// The agent broke, used or killed an entity of the task that is not the target.
    pub wrong_target: bool,
    /// The approach rule holds after this step, whatever the family: the agent's eye within
    /// [`APPROACH_DISTANCE`] of the target's box and the target in its frame. For approach it
    /// is the success; for the other families it says the agent got to the target, so an
    /// evaluation can tell a failed approach from a failed last metre (attack, use, hit).
    pub reached: bool,
    pub info: Info,
}

/// A task-aware env (see the module docs).
#[derive(Debug)]
pub struct TaskEnv {
    pe: PixelEnv,
    task: Option<Task>,
    done: bool,
}

impl TaskEnv {
    /// An env rendering `obs.width × obs.height` frames (the id buffer is always drawn:
    /// the approach rule reads it).
    pub fn new(obs: ObsConfig) -> Self {
        let obs = ObsConfig { ids: true, ..obs };
        let config = EnvConfig {
            spawn_radius: 0.0,
            ..EnvConfig::default()
        };
        TaskEnv {
            pe: PixelEnv::new(0, config, obs),
            task: None,
            done: false,
        }
    }

    /// Rebuilds `task` (see the module docs) and returns the first frame O₁.
    pub fn reset(&mut self, task: &Task) -> Result<Obs<'_>, TaskError> {
        task.validate()
            .map_err(|(field, expected)| TaskError::Invalid {
                task: task.id,
                field,
                expected,
            })?;
        self.pe.env.config.max_steps = task.time_limit;
        self.pe.env.config.gen = task.world.gen(task.seed).kind;
        self.pe.reset_with(task.seed, |env| setup(env, task))?;
        self.task = Some(task.clone());
        self.done = false;
        Ok(self.pe.obs())
    }

    pub fn task(&self) -> Option<&Task> {
        self.task.as_ref()
    }

    /// The simulator, for privileged readers (experts, tests).
    pub fn env(&self) -> &Env {
        &self.pe.env
    }

    /// The simulator, for privileged controllers (teleports); the frame is redrawn on the
    /// next step.
    pub fn env_mut(&mut self) -> &mut Env {
        &mut self.pe.env
    }

    pub fn obs(&self) -> Obs<'_> {
        self.pe.obs()
    }

    /// Whether the episode has ended (success, death or the time limit).
    pub fn done(&self) -> bool {
        self.done
    }

    /// The current task's goal view at `width × height`.
    pub fn goal(
        &self,
        renderer: &mut GoalRenderer,
        width: usize,
        height: usize,
    ) -> Result<GoalView, TaskError> {
        let task = self.task.as_ref().ok_or(TaskError::NoTask)?;
        renderer.goal(task, width, height)
    }

    /// Steps the simulator and scores the step. Panics before the first `reset`.
    pub fn step(&mut self, a: &Action) -> (Obs<'_>, TaskStep) {
        let task = self.task.as_ref().expect("TaskEnv::step before reset");
        let r = self.pe.step(a).1;
        let ids = self.pe.obs().ids.expect("ids are always drawn");
        let reached = approached(task, &self.pe.env, ids);
        let (success, wrong_target) = outcome(task, &r.info.events, reached);
        let step = TaskStep {
            reward: success as u8 as f32,
            success,
            terminated: success || r.terminated,
            truncated: r.truncated && !success && !r.terminated,
            wrong_target,
            reached,
            info: r.info,
        };
        self.done = step.terminated || step.truncated;
        (self.pe.obs(), step)
    }
}

/// Builds the task's scene in an emptied env.
fn setup(env: &mut Env, task: &Task) -> Result<(), TaskError> {
    let invalid = |field, expected: String| TaskError::Invalid {
        task: task.id,
        field,
        expected,
    };
    // The blocks as synthesis and the goal renderer place them; the mobs by `/summon`, so
    // the env hands out (and we check) their uids.
    place_blocks(&mut env.world, &task.entities).map_err(|pos| block_outside_world(task, pos))?;
    for e in &task.entities {
        match *e {
            Entity::Block { .. } => {}
            Entity::Mob { mob, pos, yaw, uid } => {
                if !voxel_sim::commands::valid_position(pos) || !yaw.is_finite() {
                    return Err(invalid(
                        "entities.pos",
                        format!("a finite position within the world border (got {pos:?})"),
                    ));
                }
                let got = env.summon(mob, pos);
                if got != uid {
                    return Err(invalid(
                        "entities.uid",
                        format!("{got}, the uid /summon gave (got {uid})"),
                    ));
                }
                env.mob_mut(got).expect("just summoned").body.yaw = yaw;
            }
        }
    }
    for s in &task.inventory {
        let slot = env
            .player
            .inventory
            .slots
            .get_mut(s.slot as usize)
            .ok_or_else(|| invalid("inventory.slot", format!("0–35 (got {})", s.slot)))?;
        if s.count == 0 || s.count > s.item.max_stack() {
            return Err(invalid(
                "inventory.count",
                format!(
                    "1..={} for {}",
                    s.item.max_stack(),
                    crate::names::item_name(s.item)
                ),
            ));
        }
        *slot = Some(Stack {
            item: s.item,
            count: s.count,
            damage: 0,
        });
    }
    env.player.inventory.selected = task.selected as usize;
    let p = task.start;
    if !env.teleport(p.pos[0], p.pos[1], p.pos[2], p.yaw, p.pitch) {
        return Err(invalid(
            "start.pos",
            "a finite position within the world border".into(),
        ));
    }
    Ok(())
}

/// `(success, wrong_target)` of one step; `reached` is the approach rule after it.
fn outcome(task: &Task, events: &[Event], reached: bool) -> (bool, bool) {
    let mut success = false;
    let mut wrong = false;
    let is_target_block =
        |pos: [i32; 3]| matches!(task.target, Target::Block { pos: p, .. } if p == pos);
    let is_task_block = |pos: [i32; 3]| {
        task.entities
            .iter()
            .any(|e| matches!(e, Entity::Block { pos: p, .. } if *p == pos))
    };
    let is_task_mob = |uid: u32| {
        task.entities
            .iter()
            .any(|e| matches!(e, Entity::Mob { uid: u, .. } if *u == uid))
    };
    let target_uid = match task.target {
        Target::Mob { uid, .. } => Some(uid),
        Target::Block { .. } => None,
    };
    for e in events {
        match (*e, task.family) {
            (Event::MineBlock { pos, .. }, f) => {
                if f == Family::Break && is_target_block(pos) {
                    success = true;
                } else if is_task_block(pos) {
                    wrong = true;
                }
            }
            (Event::InteractBlock { pos, .. }, f) => {
                if f == Family::Interact && is_target_block(pos) {
                    success = true;
                } else if is_task_block(pos) {
                    wrong = true;
                }
            }
            (Event::KillEntity { uid, by, .. }, f) => {
                let right_way = matches!(
                    (f, by),
                    (Family::MeleeHunt, KillCause::Melee) | (Family::Archery, KillCause::Arrow)
                );
                if right_way && Some(uid) == target_uid {
                    success = true;
                } else if is_task_mob(uid) {
                    wrong = true;
                }
            }
            _ => {}
        }
    }
    if task.family == Family::Approach {
        success |= reached;
    }
    (success, wrong)
}

/// The target's box now: `None` once a target block is gone (broken) or a target mob is
/// (killed, despawned).
fn target_bounds(task: &Task, env: &Env) -> Option<Aabb> {
    match task.target {
        Target::Block { block, pos } => {
            if env.world.get_loaded(pos[0], pos[1], pos[2]) != Some(block) {
                return None;
            }
            let (min, max) = block.bounds_at(pos[0], pos[1], pos[2]);
            Some(Aabb { min, max })
        }
        Target::Mob { uid, .. } => env.mob(uid).map(|m| m.body.aabb()),
    }
}

/// The squared distance from the agent's eye to the nearest point of `bounds`.
fn eye_distance2(env: &Env, bounds: &Aabb) -> f64 {
    let eye = env.player.eye();
    (0..3)
        .map(|i| (eye[i] - eye[i].clamp(bounds.min[i], bounds.max[i])).powi(2))
        .sum()
}

impl TaskEnv {
    /// Privileged: the distance in blocks from the agent's eye to the nearest point of the
    /// target's box (the approach rule's distance); `None` before the first reset and once
    /// the target is gone. The RL rollout's optional progress reward reads it.
    pub fn target_distance(&self) -> Option<f64> {
        let task = self.task.as_ref()?;
        let b = target_bounds(task, &self.pe.env)?;
        Some(eye_distance2(&self.pe.env, &b).sqrt())
    }

    /// Privileged: the target's pixels in the agent's current frame (0 without an id buffer,
    /// before the first reset, and once the target is gone). The expert's search and
    /// `eval`'s per-episode "seen" count read it.
    pub fn target_pixels(&self) -> usize {
        let (Some(task), Some(ids)) = (self.task.as_ref(), self.pe.obs().ids) else {
            return 0;
        };
        match target_pixel_id(&task.target, &self.pe.env.mobs) {
            Some(id) => ids.iter().filter(|&&p| p == id).count(),
            None => 0,
        }
    }
}

/// The approach rule: near the target's box and the target in the agent's frame.
fn approached(task: &Task, env: &Env, ids: &[u32]) -> bool {
    let Some(bounds) = target_bounds(task, env) else {
        return false;
    };
    if eye_distance2(env, &bounds) > APPROACH_DISTANCE * APPROACH_DISTANCE {
        return false;
    }
    let Some(id) = target_pixel_id(&task.target, &env.mobs) else {
        return false;
    };
    ids.contains(&id)
}
