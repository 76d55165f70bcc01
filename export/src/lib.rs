//! ONNX export of the policy. No libtorch here (docs/ARCHITECTURE.md, dependency rules): the
//! exporter takes plain tensors (name, shape, `f32` data) and writes an ONNX `ModelProto`
//! whose initializer names are the checkpoint keys.
//!
//! It is also the *model contract* shared by `train` and `runtime`: [`model_config`] (typed
//! configs and the state-dict layout), [`vpt`] (the action space), [`r2fix`] (fixture
//! weights), [`graph`]/[`policy_onnx`] (the graphs) and [`package`] (manifest + files).

/// Where the reference fixtures are (for other crates' parity tests: feature `fixtures`).
#[cfg(feature = "fixtures")]
pub mod fixtures;
pub mod graph;
pub mod model_config;
pub mod onnx;
pub mod package;
pub mod policy_onnx;
pub mod r2fix;
pub mod vpt;
