//! ONNX export of the policy. No libtorch here (see `/work/shared/STYLE.md`, rule 1): the
//! exporter takes plain tensors (name, shape, `f32` data) and writes an ONNX `ModelProto`
//! whose initializer names are the checkpoint keys.
//!
//! For now this holds [`onnx`], the protobuf types and a graph builder.

pub mod model_config;
pub mod onnx;
pub mod r2fix;
pub mod vpt;
