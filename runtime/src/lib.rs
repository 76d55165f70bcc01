//! On-car inference with ONNX Runtime. No libtorch here (docs/ARCHITECTURE.md, "Crates and
//! dependency direction"): the policy arrives as ONNX graphs written by `export`.
//!
//! * [`ort_env`]: loads libonnxruntime at run time and opens sessions.
//! * [`policy`]: the exported graphs with their preallocated, bound inputs and outputs.
//! * [`clock`]: the time source the loop and the cameras read (real, or virtual in tests).
//! * [`camera`]: frame sources (`dir`, `mcap`, `mock` with the default `mock-camera` feature,
//!   `v4l2`).
//! * [`preprocess`]: the reference's resize and goal-mask handling.
//! * [`action_map`]: VPT env actions → robot-car plans, DMLab and Unreal actions (pure).
//! * [`record`]: the MCAP run record and its replay.
//! * [`edge`]: the `edge-run` loop (capture → policy → action map → car), and running a plan.

pub mod action_map;
pub mod camera;
pub mod clock;
pub mod edge;
pub mod ort_env;
pub mod policy;
pub mod preprocess;
pub mod record;

pub use ort_env::{environment, session_from_memory, OrtError};
