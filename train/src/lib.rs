//! Training with tch (libtorch). This is the only crate in the workspace that links libtorch;
//! `export` and `runtime` stay free of it (docs/ARCHITECTURE.md, dependency rules).
//!
//! libtorch comes from `scripts/setup.sh`, which installs the CPU half of the PyPI build into
//! `.deps/libtorch`; `.cargo/config.toml` points `LIBTORCH` there.
//!
//! * [`model`]: ROCKET-2 `CrossViewRocket` with reference parameter names.
//! * [`checkpoint`]: safetensors load/save with key/shape checking and inference.
//! * [`cli`]: the `rocket-train` subcommands (task synthesis and its gallery, from
//!   `rocket-tasks`).
//! * [`expert_cmd`]: `rocket-train expert`, the scripted expert's demonstrations.
//! * [`edge_policy`]: an exported policy driven step by step as `edge-run` does (eval,
//!   DAgger, room).
//! * [`eval`]: `rocket-train eval`, success per family × difficulty for any policy.
//! * [`il`]: `rocket-train il`, imitation pre-training (BC + aux heads, tBPTT, AdamW).
//! * [`rl`]: RL post-training building blocks (GAE, PPO terms, fragments, replay).
//! * [`room`]: the car's room as training episodes, its scripted expert (`rocket-train
//!   room-demos`), for the room-tuned policy.

pub mod checkpoint;
pub mod cli;
pub mod compare;
pub mod edge_policy;
pub mod eval;
pub mod expert_cmd;
pub mod il;
pub mod model;
pub mod rl;
pub mod room;

pub use tch;

use tch::Device;

/// The device to train on: the first CUDA device when libtorch sees one, else the CPU.
///
/// With the CPU-only libtorch from `scripts/setup.sh` this is always the CPU.
pub fn device() -> Device {
    Device::cuda_if_available()
}
