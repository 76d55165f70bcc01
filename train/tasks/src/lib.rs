//! `rocket-tasks`: cross-view task synthesis for ROCKET-3-style RL post-training on the voxel
//! simulator, with no ML dependency.
//!
//! A task is ⟨O₁, O_g, M_g, E⟩: a start observation, a goal view from another viewpoint, the
//! target's exact mask in it (from the simulator's instance ids, not SAM2) and an
//! interaction family. Only the record is stored ([`Task`], one line of `tasks.jsonl`,
//! under 1 KB); images are re-rendered from it on demand at any size ([`GoalRenderer`]),
//! and [`TaskEnv`] replays it with the binary outcome reward.
//!
//! Layout: [`task`] (the record) ← [`synth`] (the procedure) → [`store`] (`tasks.jsonl` +
//! `manifest.json`); [`scene`] (building a record's scene, masks) is shared by synthesis,
//! [`GoalRenderer`] and [`env`] ([`TaskEnv`]); [`projection`] is the paper's pixel formula;
//! [`cheat`] is the privileged controller that proves every family solvable; [`gallery`]
//! draws contact sheets; [`vpt`] converts between the simulator's action and the VPT one. docs/TASKS.md has the rules and defaults.

pub mod cheat;
pub mod demo;
pub mod env;
pub mod expert;
pub mod font;
pub mod gallery;
pub mod names;
pub mod projection;
pub mod report;
pub mod scene;
pub mod store;
pub mod synth;
pub mod task;
pub mod toy;
pub mod vpt;

pub use env::{TaskEnv, TaskStep, APPROACH_DISTANCE};
pub use scene::{GoalRenderer, GoalView, MaskStats, GOAL_REF_SIZE};
pub use store::{StoreError, TaskStore};
pub use synth::{synthesize, Rejections, SynthConfig, SynthError, Synthesizer};
pub use task::{Difficulty, Entity, Family, Target, Task, WorldKind};

/// A task record that cannot be rebuilt, or a bad request.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TaskError {
    #[error("task {task}: `{field}` must be {expected}")]
    Invalid {
        task: u64,
        field: &'static str,
        expected: String,
    },
    #[error("image size {width}×{height}: both must be at least 1")]
    Size { width: usize, height: usize },
    #[error("no task: call TaskEnv::reset first")]
    NoTask,
}
