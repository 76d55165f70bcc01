//! The process-wide ONNX Runtime environment, loaded from a shared library at run time.
//!
//! `ort` is built with `load-dynamic`, so nothing links libonnxruntime; we `dlopen` it here.
//! The path comes from `ORT_DYLIB_PATH` at run time if set, else from the value baked in at
//! compile time: cargo's `[env]` (`.cargo/config.toml`) reaches rustc and `cargo run`/`test`,
//! but not a binary started directly, e.g. on the car.
//!
//! `ort` allows one environment per process, ever, so [`environment`] builds it once and
//! hands out clones (it is an `Arc`).

use std::path::PathBuf;
use std::sync::{Mutex, PoisonError};

use ort::environment::Environment;
use ort::session::Session;

/// Where the ONNX Runtime library path came from, for error messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DylibSource {
    /// `ORT_DYLIB_PATH` in the environment of this process.
    RunTimeEnv,
    /// `ORT_DYLIB_PATH` when this crate was compiled.
    CompileTimeEnv,
}

impl std::fmt::Display for DylibSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            DylibSource::RunTimeEnv => "ORT_DYLIB_PATH",
            DylibSource::CompileTimeEnv => "ORT_DYLIB_PATH at compile time",
        })
    }
}

#[derive(Debug, thiserror::Error)]
pub enum OrtError {
    #[error(
        "no ONNX Runtime library: ORT_DYLIB_PATH is not set, now or at compile time \
         (run scripts/setup.sh, which installs .deps/onnxruntime)"
    )]
    NoDylibPath,
    #[error(
        "ONNX Runtime library {path} (from {source_of_path}) does not exist; \
         run scripts/setup.sh or point ORT_DYLIB_PATH at libonnxruntime.so"
    )]
    DylibMissing {
        path: PathBuf,
        source_of_path: DylibSource,
    },
    #[error("cannot load ONNX Runtime library {path} (from {source_of_path})")]
    DylibLoad {
        path: PathBuf,
        source_of_path: DylibSource,
        #[source]
        source: ort::LoadDynamicError,
    },
    #[error("cannot create the ONNX Runtime environment")]
    Environment(#[source] ort::Error),
    #[error("cannot create an ONNX Runtime session")]
    Session(#[source] ort::Error),
}

/// The library to load: `ORT_DYLIB_PATH` now, else `ORT_DYLIB_PATH` at compile time.
pub fn dylib_path() -> Option<(PathBuf, DylibSource)> {
    match std::env::var_os("ORT_DYLIB_PATH") {
        Some(p) if !p.is_empty() => Some((PathBuf::from(p), DylibSource::RunTimeEnv)),
        _ => option_env!("ORT_DYLIB_PATH").map(|p| (PathBuf::from(p), DylibSource::CompileTimeEnv)),
    }
}

static ENVIRONMENT: Mutex<Option<Environment>> = Mutex::new(None);
static THREADS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Intra-op threads of the process-wide thread pool, if set before the first
/// [`environment`] call (default: all cores).
///
/// Every session shares this one pool. With a pool per session, the vision session's idle
/// threads keep spinning while the step session runs right after it, and on a 2-core car
/// computer that costs the step ~20 % (measured: `cargo bench -p runtime --bench edge_step`).
pub fn set_threads(n: usize) {
    THREADS.store(n, std::sync::atomic::Ordering::Relaxed);
}

/// The process's ONNX Runtime environment, loading the library on first use.
///
/// A failed attempt is not cached, so a caller may fix the path and retry.
pub fn environment() -> Result<Environment, OrtError> {
    // Nothing below can leave the slot half-written, so a poisoned lock is still usable.
    let mut slot = ENVIRONMENT.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some(env) = slot.as_ref() {
        return Ok(env.clone());
    }
    let (path, source_of_path) = dylib_path().ok_or(OrtError::NoDylibPath)?;
    if !path.is_file() {
        return Err(OrtError::DylibMissing {
            path,
            source_of_path,
        });
    }
    let builder = ort::init_from(&path).map_err(|source| OrtError::DylibLoad {
        path,
        source_of_path,
        source,
    })?;
    let env = builder
        .with_name("runtime")
        .with_global_thread_pool({
            let n = match THREADS.load(std::sync::atomic::Ordering::Relaxed) {
                0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
                n => n,
            };
            ort::environment::GlobalThreadPoolOptions::default()
                .with_intra_threads(n)
                .map_err(OrtError::Environment)?
        })
        .build()
        .map_err(OrtError::Environment)?;
    *slot = Some(env.clone());
    Ok(env)
}

/// A CPU session for an ONNX model held in memory (the bytes are copied by ONNX Runtime).
pub fn session_from_memory(model: &[u8]) -> Result<Session, OrtError> {
    let env = environment()?;
    Session::builder(&env)
        .and_then(|mut b| b.commit_from_memory(model))
        .map_err(OrtError::Session)
}
