//! On-car inference with ONNX Runtime. No libtorch here (see `/work/shared/STYLE.md`, rule 1):
//! the policy arrives as an ONNX file written by `export`.
//!
//! For now this holds [`ort_env`], which loads libonnxruntime at run time and opens sessions.

pub mod ort_env;

pub use ort_env::{environment, session_from_memory, OrtError};
