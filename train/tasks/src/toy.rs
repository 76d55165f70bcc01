//! Toy tasks for tests and smoke runs of the learners: *approach* a diamond block in the
//! superflat world. The block stands a few blocks ahead of the start, within a few degrees of
//! where the agent looks, so it is in view from the first frame; the goal view looks at it
//! from another side at eye level. Nothing else is in the world.

use crate::scene::GoalRenderer;
use crate::synth::look_at;
use crate::task::{
    Difficulty, Entity, Family, Goal, PoseRecord, SpawnAt, Target, Task, ViewKind, WorldKind,
};
use crate::TaskError;
use rocket_rng::Xoshiro256StarStar;
use voxel_sim::physics::EYE_HEIGHT;
use voxel_sim::{Biome, Block};

/// Where one stands in the superflat world (grass at y = 3).
pub const FLAT_FEET_Y: f64 = 4.0;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToyConfig {
    pub count: usize,
    pub seed: u64,
    /// Horizontal start-to-block distance range, blocks.
    pub distance: [f64; 2],
    /// Largest angle between the start heading and the block, degrees.
    pub max_angle: f64,
    pub time_limit: u32,
}

impl Default for ToyConfig {
    fn default() -> Self {
        ToyConfig {
            count: 32,
            seed: 0,
            distance: [4.0, 7.0],
            max_angle: 15.0,
            time_limit: 60,
        }
    }
}

/// The direction (x, z) of a yaw in the simulator's convention.
fn heading(yaw: f64) -> (f64, f64) {
    let r = yaw.to_radians();
    (-r.sin(), r.cos())
}

/// `cfg.count` toy approach tasks, ids 0, 1, …
pub fn toy_approach(cfg: &ToyConfig) -> Result<Vec<Task>, TaskError> {
    let mut rng = Xoshiro256StarStar::new(cfg.seed);
    let mut goals = GoalRenderer::new();
    let mut out = Vec::with_capacity(cfg.count);
    let p0 = [0.5, FLAT_FEET_Y, 0.5];
    for id in 0..cfg.count as u64 {
        let yaw = rng.next_f64() * 360.0 - 180.0;
        let off = (rng.next_f64() * 2.0 - 1.0) * cfg.max_angle;
        let d = cfg.distance[0] + rng.next_f64() * (cfg.distance[1] - cfg.distance[0]);
        let (dx, dz) = heading(yaw + off);
        let pos = [
            (p0[0] + d * dx).floor() as i32,
            FLAT_FEET_Y as i32,
            (p0[2] + d * dz).floor() as i32,
        ];
        let centre = [
            pos[0] as f64 + 0.5,
            pos[1] as f64 + 0.5,
            pos[2] as f64 + 0.5,
        ];
        // The goal camera: 3–5 blocks from the block on another side, at eye level.
        let gyaw = rng.next_f64() * 360.0 - 180.0;
        let gd = 3.0 + 2.0 * rng.next_f64();
        let (gx, gz) = heading(gyaw);
        let gfeet = [centre[0] - gd * gx, FLAT_FEET_Y, centre[2] - gd * gz];
        let (lyaw, lpitch) = look_at([gfeet[0], gfeet[1] + EYE_HEIGHT, gfeet[2]], centre);
        let block = Block::DiamondBlock;
        let mut task = Task {
            id,
            seed: cfg.seed,
            world: WorldKind::Flat,
            biome: Biome::Plains,
            family: Family::Approach,
            difficulty: Difficulty::Easy,
            obj_id: Family::Approach.obj_id(),
            p0,
            spawn_at: SpawnAt::P0,
            entities: vec![Entity::Block { block, pos }],
            goal: Goal {
                view: ViewKind::EyeLevel,
                pose: PoseRecord {
                    pos: gfeet,
                    yaw: lyaw,
                    pitch: lpitch,
                },
                pixels: 0,
                centroid: [0.0; 2],
                bbox: [0.0; 4],
            },
            target: Target::Block { block, pos },
            start: PoseRecord {
                pos: p0,
                yaw,
                pitch: 0.0,
            },
            inventory: Vec::new(),
            selected: 0,
            time_limit: cfg.time_limit,
            distance: ((centre[0] - p0[0]).powi(2) + (centre[2] - p0[2]).powi(2)).sqrt(),
        };
        // The goal record's mask statistics at the reference 640×360, as synthesis keeps them.
        let g = goals.goal(&task, crate::GOAL_REF_SIZE.0, crate::GOAL_REF_SIZE.1)?;
        if let Some(st) = g.stats {
            let (c, b) = st.normalised(g.width, g.height);
            (task.goal.pixels, task.goal.centroid, task.goal.bbox) = (st.pixels, c, b);
        }
        out.push(task);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TaskEnv;
    use voxel_sim::pixel_env::ObsConfig;
    use voxel_sim::Action;

    #[test]
    fn toy_tasks_are_flat_visible_and_solved_by_walking_forward() {
        let tasks = toy_approach(&ToyConfig {
            count: 12,
            seed: 3,
            ..ToyConfig::default()
        })
        .unwrap();
        let mut env = TaskEnv::new(ObsConfig {
            width: 64,
            height: 64,
            ids: true,
        });
        let mut solved = 0;
        for t in &tasks {
            assert!(t.validate().is_ok(), "{:?}", t.validate());
            assert!(
                t.goal.pixels > 100,
                "task {}: the goal view shows the block",
                t.id
            );
            env.reset(t).unwrap();
            assert_eq!(env.env().player.body.pos[1], FLAT_FEET_Y, "flat ground");
            let id = crate::scene::target_pixel_id(&t.target, &[]).unwrap();
            assert!(
                env.obs().ids.unwrap().contains(&id),
                "task {}: the block is in the first frame",
                t.id
            );
            // Walking straight ahead reaches it (the heading is within 15°).
            let mut a = Action::noop();
            a.forward = true;
            while !env.done() {
                solved += usize::from(env.step(&a).1.success);
            }
        }
        assert!(solved >= 10, "walking forward solved {solved}/12");
    }
}
