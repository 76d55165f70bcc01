//! On-car inference with ONNX Runtime. No libtorch here (see `/work/shared/STYLE.md`, rule 1):
//! the policy arrives as an ONNX file written by `export`.
//!
//! For now this holds [`ort_env`], which loads libonnxruntime at run time and opens sessions.

pub mod action_map;
pub mod camera;
pub mod edge;
pub mod ort_env;
pub mod policy;
pub mod preprocess;
pub mod record;

pub use ort_env::{environment, session_from_memory, OrtError};
