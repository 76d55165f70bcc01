//! `voxel-sim`: a fast, deterministic voxel world with Minecraft's player physics, mining rule
//! and the VPT action space, for training agents without a Minecraft server.
//!
//! Layout: [`block`] (types and properties) → [`world`] (chunked storage) ← [`worldgen`]
//! (terrain) → [`physics`] (AABB movement at 20 ticks/s) → [`player`] (pose, inventory,
//! mining) → [`env`](mod@env) (`Env`, `VecEnv`, commands); [`render`] draws RGB and instance ids
//! through [`env::Observer`].
//!
//! Determinism: all randomness comes from [`rng`], seeded from the environment seed; no
//! wall-clock, no thread-dependent state. Same seed and same actions give the same state.

pub mod action;
pub mod block;
pub mod commands;
pub mod env;
pub mod item;
pub mod mob;
pub mod model;
pub mod physics;
pub mod pixel_env;
pub mod player;
pub mod projectile;
pub mod render;
pub mod rng;
pub mod room;
pub mod texture;
pub mod workers;
pub mod world;
pub mod worldgen;

pub use action::Action;
pub use block::{Block, ToolKind};
pub use env::{DamageSource, Env, EnvConfig, Event, Info, KillCause, Pose, StepResult, VecEnv};
pub use item::{Inventory, Item, Tier};
pub use world::World;
pub use worldgen::{Biome, GenKind, WorldGen};
