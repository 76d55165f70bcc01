//! The exported ROCKET-2 policy on ONNX Runtime, split the way candle and tract split a model
//! from its run state:
//!
//! * [`EdgeModel`]: the three sessions (vision, goal, step), the manifest and the config.
//!   Immutable once loaded, `Send + Sync`, shareable behind an `Arc`.
//! * [`EpisodeState`]: everything one episode owns. The goal tokens, the input and output
//!   tensors, the bindings, and the recurrent memory. The memory sits in two preallocated
//!   buffer sets that swap roles every step: the step graph reads one and writes the other.
//!   The step cost does not grow with the episode, and the hot path allocates nothing on the
//!   Rust side.
//!
//! ```text
//!  frame (S×S RGB) ─▶ [image] vision.onnx [obs_tokens] ─┐
//!  goal + mask ─▶ goal.onnx [cross_tokens] (per episode) ├▶ step.onnx ─▶ logp, value, aux
//!  obj_id, prev action ─────────────────────────────────┘      │ ▲
//!                            mem[parity] (K, V, valid) ────────┘ └── mem[1 − parity]
//! ```
//!
//! `model.step(&mut state)` runs one step of one episode. Classifier-free guidance runs two
//! states on the same sessions: the goal one, and one begun with
//! [`EdgeModel::begin_unconditioned`]. The vision output is computed once and copied with
//! [`EpisodeState::copy_vision_from`]. The log-probabilities are mixed with
//! [`export::vpt::cfg_mix`].
//!
//! Every input and output of a state is bound once to an owned ORT tensor (`IoBinding`). A
//! step writes its inputs into those tensors in place and runs the bindings through the C API
//! (`RunWithBinding`). That is what keeps the step free of Rust heap allocations: the safe
//! `run_binding` collects its outputs into a `Vec`, and it needs `&mut Session`, which would
//! make the model unshareable. ONNX Runtime's own arena is warm after the first steps.

use crate::ort_env::{environment, OrtError};
use export::model_config::ModelConfig;
use export::package::{ExportError, Manifest, TensorSpec};
use export::policy_onnx::memory_names;
use export::vpt::{BUTTON_CLASSES, CAMERA_CLASSES, NUM_BINARY_KEYS};
use ort::memory::Allocator;
use ort::session::{IoBinding, Session};
use ort::value::{Tensor, TensorElementType};
use ort::AsPointer;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Why the policy could not be loaded or run.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    #[error(transparent)]
    Manifest(#[from] ExportError),
    #[error(transparent)]
    Ort(#[from] OrtError),
    #[error("{graph}: {message}")]
    Graph { graph: PathBuf, message: String },
    #[error("onnx runtime: {0}")]
    Run(String),
    #[error("{what}: expected {expected} values, got {got}")]
    Input {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error(
        "this episode state was made by another model (state of model #{state}, model #{model}); \
         make states with the model that runs them"
    )]
    ForeignState { state: u64, model: u64 },
    #[error(
        "--ep {provider}: the ONNX Runtime library in use ({library}) has no {ort_name} \
         (it offers: {available}); install a build with it (onnxruntime-gpu for cuda and \
         tensorrt) and point ORT_DYLIB_PATH at its libonnxruntime.so, or run with --ep cpu"
    )]
    ProviderMissing {
        provider: Provider,
        ort_name: &'static str,
        library: String,
        available: String,
    },
}

/// Where ONNX Runtime runs the graphs (`--ep`). `Cuda` and `TensorRt` need an ONNX Runtime
/// built with them (the `onnxruntime-gpu` wheel's library, or a Jetson build); with a
/// CPU-only library, loading a model fails with [`PolicyError::ProviderMissing`] instead of
/// falling back silently. Nodes a provider cannot take run on the CPU provider, as ONNX
/// Runtime places them. The bound tensors live in host memory either way (ONNX Runtime copies
/// them to and from the device).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Provider {
    #[default]
    Cpu,
    Cuda,
    /// TensorRT, with CUDA registered behind it for the nodes TensorRT does not take.
    #[value(name = "tensorrt")]
    TensorRt,
}

impl std::fmt::Display for Provider {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Provider::Cpu => "cpu",
            Provider::Cuda => "cuda",
            Provider::TensorRt => "tensorrt",
        })
    }
}

impl Provider {
    /// ONNX Runtime's name of the provider this one needs.
    pub fn ort_name(self) -> &'static str {
        use ort::ep::ExecutionProvider;
        match self {
            Provider::Cpu => ort::ep::CPU::NAME,
            Provider::Cuda => ort::ep::CUDA::NAME,
            Provider::TensorRt => ort::ep::TensorRT::NAME,
        }
    }

    /// The providers to register on a session, in priority order (none for the CPU: it is
    /// ONNX Runtime's default and always last).
    fn dispatch(self) -> Vec<ort::ep::ExecutionProviderDispatch> {
        match self {
            Provider::Cpu => Vec::new(),
            Provider::Cuda => vec![ort::ep::CUDA::default().build().error_on_failure()],
            Provider::TensorRt => vec![
                ort::ep::TensorRT::default().build().error_on_failure(),
                ort::ep::CUDA::default().build().error_on_failure(),
            ],
        }
    }

    /// Errors unless the loaded ONNX Runtime library has this provider (and, for TensorRT,
    /// CUDA behind it).
    fn check_available(self) -> Result<(), PolicyError> {
        let available = available_providers()?;
        let need: &[Provider] = match self {
            Provider::Cpu => &[],
            Provider::Cuda => &[Provider::Cuda],
            Provider::TensorRt => &[Provider::TensorRt, Provider::Cuda],
        };
        for &p in need {
            if !available.iter().any(|a| a == p.ort_name()) {
                let library = crate::ort_env::dylib_path()
                    .map(|(path, _)| path.display().to_string())
                    .unwrap_or_else(|| "unknown".into());
                return Err(PolicyError::ProviderMissing {
                    provider: self,
                    ort_name: p.ort_name(),
                    library,
                    available: available.join(", "),
                });
            }
        }
        Ok(())
    }
}

/// The execution providers the loaded ONNX Runtime library was built with
/// (`GetAvailableProviders`), e.g. `["CPUExecutionProvider"]`.
pub fn available_providers() -> Result<Vec<String>, PolicyError> {
    environment()?;
    let mut list: *mut *mut std::ffi::c_char = std::ptr::null_mut();
    let mut n: std::ffi::c_int = 0;
    // SAFETY: the API fills `list` with `n` NUL-terminated strings that we copy and release
    // with the matching call; a non-null status is an error we read and release.
    unsafe {
        let api = ort::api();
        check_status((api.GetAvailableProviders)(&mut list, &mut n))?;
        if list.is_null() {
            return Ok(Vec::new());
        }
        let names = (0..n as usize)
            .map(|i| {
                std::ffi::CStr::from_ptr(*list.add(i))
                    .to_string_lossy()
                    .into_owned()
            })
            .collect();
        let _ = (api.ReleaseAvailableProviders)(list, n);
        Ok(names)
    }
}

fn ort_err(graph: &Path) -> impl Fn(ort::Error) -> PolicyError + '_ {
    move |e| PolicyError::Graph {
        graph: graph.into(),
        message: e.to_string(),
    }
}

/// Head outputs of one step (views into the bound output tensors).
pub struct StepOutput<'a> {
    pub buttons_logp: &'a [f32],
    pub camera_logp: &'a [f32],
    pub vpred: f32,
    pub aux_vis: &'a [f32],
}

/// Classifier-free guidance (`edge-run --cfg-scale`, `rocket-train eval --cfg-scale`): a
/// second episode on the same model begun with the unconditioned goal (zero goal image and
/// mask, obj_id −1, the reference's `cfg_wrapper.py`), fed the conditioned episode's vision
/// output and previous action, its log-probabilities mixed as `(1 + k)·cond − k·uncond`
/// (`vpt::cfg_mix`, not re-normalized, like the reference).
pub struct Guidance {
    scale: f32,
    uncond: EpisodeState,
    buttons_logp: Vec<f32>,
    camera_logp: Vec<f32>,
}

impl Guidance {
    /// Guidance at scale `k`, its unconditioned state allocated (begin it with
    /// [`Guidance::begin`]).
    pub fn new(model: &EdgeModel, k: f32) -> Result<Self, PolicyError> {
        Ok(Guidance {
            scale: k,
            uncond: model.new_state()?,
            buttons_logp: vec![0.0; BUTTON_CLASSES],
            camera_logp: vec![0.0; CAMERA_CLASSES],
        })
    }

    /// Starts the unconditioned episode (at every episode start of the conditioned one).
    pub fn begin(&mut self, model: &EdgeModel) -> Result<(), PolicyError> {
        model.begin_unconditioned(&mut self.uncond)
    }

    /// After `model.vision` on `cond`: the unconditioned episode sees the same frame and
    /// previous action (the vision graph runs once).
    pub fn follow(
        &mut self,
        cond: &EpisodeState,
        buttons: &[i64; NUM_BINARY_KEYS],
        camera: [f32; 2],
    ) -> Result<(), PolicyError> {
        self.uncond.set_prev_action(buttons, camera);
        self.uncond.copy_vision_from(cond)
    }

    /// Steps the unconditioned episode and mixes its log-probabilities with the conditioned
    /// step's `out`: (buttons, camera).
    pub fn mix(
        &mut self,
        model: &EdgeModel,
        out: &StepOutput<'_>,
    ) -> Result<(&[f32], &[f32]), PolicyError> {
        let u = model.step(&mut self.uncond)?;
        export::vpt::cfg_mix(
            out.buttons_logp,
            u.buttons_logp,
            self.scale,
            &mut self.buttons_logp,
        );
        export::vpt::cfg_mix(
            out.camera_logp,
            u.camera_logp,
            self.scale,
            &mut self.camera_logp,
        );
        Ok((&self.buttons_logp, &self.camera_logp))
    }
}

struct MemBlock {
    k: Tensor<f32>,
    v: Tensor<f32>,
    valid: Tensor<bool>,
}

/// The loaded policy: sessions, manifest, config. Immutable; share it behind an `Arc`.
pub struct EdgeModel {
    pub manifest: Manifest,
    pub cfg: ModelConfig,
    id: u64,
    dir: PathBuf,
    vision: Session,
    goal: Session,
    step: Session,
}

/// One episode's state on an [`EdgeModel`]: goal tokens, memory, inputs, outputs, bindings.
pub struct EpisodeState {
    model: u64,
    image: Tensor<u8>,
    obs_tokens: Tensor<f32>,
    cross_tokens: Tensor<f32>,
    goal_image: Tensor<u8>,
    goal_mask: Tensor<u8>,
    obj_id: Tensor<i64>,
    prev_buttons: Option<Tensor<i64>>,
    prev_camera: Option<Tensor<f32>>,
    mem: [Vec<MemBlock>; 2],
    buttons_logp: Tensor<f32>,
    camera_logp: Tensor<f32>,
    vpred: Tensor<f32>,
    aux_vis: Tensor<f32>,
    vision_binding: IoBinding,
    goal_binding: IoBinding,
    step_bindings: [IoBinding; 2],
    parity: usize,
    steps: u64,
}

static NEXT_MODEL_ID: AtomicU64 = AtomicU64::new(1);

fn elem_name(t: TensorElementType) -> &'static str {
    match t {
        TensorElementType::Float32 => "float32",
        TensorElementType::Uint8 => "uint8",
        TensorElementType::Int64 => "int64",
        TensorElementType::Bool => "bool",
        _ => "other",
    }
}

/// The session's declared inputs/outputs must equal the manifest's (names, shapes, dtypes).
fn check_io(
    session: &Session,
    file: &Path,
    inputs: &[TensorSpec],
    outputs: &[TensorSpec],
) -> Result<(), PolicyError> {
    let check = |kind: &str,
                 outlets: &[ort::value::Outlet],
                 specs: &[TensorSpec]|
     -> Result<(), PolicyError> {
        let err = |message: String| PolicyError::Graph {
            graph: file.into(),
            message,
        };
        if outlets.len() != specs.len() {
            return Err(err(format!(
                "the graph has {} {kind}s ({}), the manifest lists {} ({}): manifest and graph do not match",
                outlets.len(),
                outlets.iter().map(|o| o.name()).collect::<Vec<_>>().join(", "),
                specs.len(),
                specs.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(", ")
            )));
        }
        for (o, s) in outlets.iter().zip(specs) {
            let ty = o.dtype();
            let shape: Vec<i64> = ty
                .tensor_shape()
                .map(|s| s.iter().copied().collect())
                .unwrap_or_default();
            let dtype = ty.tensor_type().map(elem_name).unwrap_or("not a tensor");
            if o.name() != s.name || shape != s.shape || dtype != s.dtype {
                return Err(err(format!(
                    "{kind} `{}` {:?} {dtype} in the graph, the manifest says `{}` {:?} {}: manifest and graph do not match",
                    o.name(),
                    shape,
                    s.name,
                    s.shape,
                    s.dtype
                )));
            }
        }
        Ok(())
    };
    check("input", session.inputs(), inputs)?;
    check("output", session.outputs(), outputs)
}

/// Run `binding` on `session` through the C API. ONNX Runtime's `Run` is thread-safe on one
/// session (its documented contract), so a shared `&Session` is enough.
fn run(session: &Session, binding: &IoBinding) -> Result<(), PolicyError> {
    // SAFETY: both pointers come from live objects; every bound value is owned by the
    // `EpisodeState` that owns the binding and outlives the call. A non-null status is an error
    // we read and release.
    unsafe {
        let api = ort::api();
        check_status((api.RunWithBinding)(
            session.ptr().cast_mut(),
            std::ptr::null(),
            binding.ptr(),
        ))
    }
}

/// `Err` with its message for a non-null C API status (released here), `Ok` for null.
///
/// # Safety
/// `status` must be what a C API call just returned, not yet released.
unsafe fn check_status(status: ort::sys::OrtStatusPtr) -> Result<(), PolicyError> {
    if status.0.is_null() {
        return Ok(());
    }
    let api = ort::api();
    let msg = std::ffi::CStr::from_ptr((api.GetErrorMessage)(status.0))
        .to_string_lossy()
        .into_owned();
    (api.ReleaseStatus)(status.0);
    Err(PolicyError::Run(msg))
}

impl EdgeModel {
    /// Load `dir` (manifest + graphs, hashes checked). `threads` sizes the process-wide ONNX
    /// Runtime thread pool if this is the first model loaded (see [`crate::ort_env::set_threads`]).
    pub fn load(dir: &Path, threads: usize) -> Result<Self, PolicyError> {
        Self::load_on(dir, threads, Provider::Cpu)
    }

    /// [`EdgeModel::load`] on execution provider `provider`: an error naming the provider
    /// and the library if the loaded ONNX Runtime does not have it, or if registering it
    /// fails (no device, missing CUDA libraries).
    pub fn load_on(dir: &Path, threads: usize, provider: Provider) -> Result<Self, PolicyError> {
        Self::load_with(dir, threads, provider, None)
    }

    /// [`EdgeModel::load_on`], with ONNX Runtime's per-node profiler on when `profile` is
    /// given: each graph writes a Chrome-trace JSON whose name starts with
    /// `{profile}-{graph}` once [`EdgeModel::end_profiling`] is called (`examples/ort_profile.rs`).
    pub fn load_with(
        dir: &Path,
        threads: usize,
        provider: Provider,
        profile: Option<&Path>,
    ) -> Result<Self, PolicyError> {
        let (manifest, cfg) = Manifest::load(dir)?;
        crate::ort_env::set_threads(threads);
        let env = environment()?;
        provider.check_available()?;
        let open = |name: &str| -> Result<Session, PolicyError> {
            let g = &manifest.graphs[name];
            let file = dir.join(&g.file);
            let gerr = |message: String| PolicyError::Graph {
                graph: file.clone(),
                message,
            };
            let builder = Session::builder(&env).map_err(|e| gerr(e.to_string()))?;
            let mut builder = builder
                .with_intra_threads(threads)
                .map_err(|e| gerr(e.to_string()))?
                .with_execution_providers(provider.dispatch())
                .map_err(|e| gerr(format!("registering --ep {provider}: {e}")))?;
            if let Some(prefix) = profile {
                let mut p = prefix.as_os_str().to_owned();
                p.push(format!("-{name}"));
                builder = builder
                    .with_profiling(PathBuf::from(p))
                    .map_err(|e| gerr(format!("enabling the profiler: {e}")))?;
            }
            let session = builder
                .commit_from_file(&file)
                .map_err(|e| gerr(e.to_string()))?;
            check_io(&session, &file, &g.inputs, &g.outputs)?;
            Ok(session)
        };
        let vision = open("vision")?;
        let goal = open("goal")?;
        let step = open("step")?;
        Ok(Self {
            manifest,
            cfg,
            id: NEXT_MODEL_ID.fetch_add(1, Ordering::Relaxed),
            dir: dir.to_path_buf(),
            vision,
            goal,
            step,
        })
    }

    /// Stops the profiler of every graph (see [`EdgeModel::load_with`]) and returns the trace
    /// files ONNX Runtime wrote, as (graph, path): vision, goal, step.
    pub fn end_profiling(&mut self) -> Result<Vec<(&'static str, PathBuf)>, PolicyError> {
        let mut out = Vec::new();
        for (name, s) in [
            ("vision", &mut self.vision),
            ("goal", &mut self.goal),
            ("step", &mut self.step),
        ] {
            let file = s
                .end_profiling()
                .map_err(|e| PolicyError::Run(e.to_string()))?;
            out.push((name, PathBuf::from(file)));
        }
        Ok(out)
    }

    /// A fresh episode state for this model: every tensor allocated and bound, the memory
    /// empty, no goal yet (begin one with [`EdgeModel::begin_episode`] or
    /// [`EdgeModel::begin_unconditioned`]).
    pub fn new_state(&self) -> Result<EpisodeState, PolicyError> {
        let cfg = &self.cfg;
        let alloc = Allocator::default();
        let s = cfg.image_size();
        let (np, h, m) = (cfg.num_patches(), cfg.hiddim(), cfg.maxlen());
        let file = self.dir.join(&self.manifest.graphs["step"].file);
        let e = ort_err(&file);
        let mk_f = |shape: Vec<usize>| Tensor::<f32>::new(&alloc, shape);
        let mut mem: [Vec<MemBlock>; 2] = [Vec::new(), Vec::new()];
        for buf in mem.iter_mut() {
            for _ in 0..cfg.num_layers() {
                buf.push(MemBlock {
                    k: mk_f(vec![1, m, h]).map_err(&e)?,
                    v: mk_f(vec![1, m, h]).map_err(&e)?,
                    valid: Tensor::<bool>::new(&alloc, vec![1, m]).map_err(&e)?,
                });
            }
        }
        let prev = cfg.use_prev_action();
        let mut st = EpisodeState {
            model: self.id,
            image: Tensor::<u8>::new(&alloc, vec![1, s, s, 3]).map_err(&e)?,
            obs_tokens: mk_f(vec![1, np, h]).map_err(&e)?,
            cross_tokens: mk_f(vec![1, np, h]).map_err(&e)?,
            goal_image: Tensor::<u8>::new(&alloc, vec![1, s, s, 3]).map_err(&e)?,
            goal_mask: Tensor::<u8>::new(&alloc, vec![1, s, s]).map_err(&e)?,
            obj_id: Tensor::<i64>::new(&alloc, vec![1usize]).map_err(&e)?,
            prev_buttons: match prev {
                true => Some(Tensor::<i64>::new(&alloc, vec![1, NUM_BINARY_KEYS]).map_err(&e)?),
                false => None,
            },
            prev_camera: match prev {
                true => Some(mk_f(vec![1, 2]).map_err(&e)?),
                false => None,
            },
            buttons_logp: mk_f(vec![1, BUTTON_CLASSES]).map_err(&e)?,
            camera_logp: mk_f(vec![1, CAMERA_CLASSES]).map_err(&e)?,
            vpred: mk_f(vec![1]).map_err(&e)?,
            aux_vis: mk_f(vec![1, 7]).map_err(&e)?,
            vision_binding: self.vision.create_binding().map_err(&e)?,
            goal_binding: self.goal.create_binding().map_err(&e)?,
            step_bindings: [
                self.step.create_binding().map_err(&e)?,
                self.step.create_binding().map_err(&e)?,
            ],
            mem,
            parity: 0,
            steps: 0,
        };
        st.bind().map_err(&e)?;
        st.clear_memory();
        Ok(st)
    }

    fn check(&self, st: &EpisodeState) -> Result<(), PolicyError> {
        if st.model == self.id {
            Ok(())
        } else {
            Err(PolicyError::ForeignState {
                state: st.model,
                model: self.id,
            })
        }
    }

    /// Start an episode: encode the goal (S×S RGB HWC and S×S 0/1 mask), set the interaction
    /// id, clear the memory and the previous action.
    pub fn begin_episode(
        &self,
        st: &mut EpisodeState,
        goal_rgb: &[u8],
        goal_mask: &[u8],
        obj_id: i64,
    ) -> Result<(), PolicyError> {
        self.check(st)?;
        let s = self.cfg.image_size();
        for (what, got, expected) in [
            ("goal image", goal_rgb.len(), s * s * 3),
            ("goal mask", goal_mask.len(), s * s),
        ] {
            if got != expected {
                return Err(PolicyError::Input {
                    what,
                    expected,
                    got,
                });
            }
        }
        st.goal_image_mut().copy_from_slice(goal_rgb);
        st.goal_mask_mut().copy_from_slice(goal_mask);
        run(&self.goal, &st.goal_binding)?;
        st.obj_id.try_extract_tensor_mut::<i64>().expect("i64").1[0] = obj_id;
        st.clear_memory();
        Ok(())
    }

    /// Start the unconditioned episode of classifier-free guidance, as the reference's
    /// `cfg_wrapper.py` does: zero goal image and mask, `obj_id = -1`.
    pub fn begin_unconditioned(&self, st: &mut EpisodeState) -> Result<(), PolicyError> {
        self.check(st)?;
        st.goal_image_mut().fill(0);
        st.goal_mask_mut().fill(0);
        run(&self.goal, &st.goal_binding)?;
        st.obj_id.try_extract_tensor_mut::<i64>().expect("i64").1[0] = -1;
        st.clear_memory();
        Ok(())
    }

    /// Vision on a preprocessed S×S RGB frame (HWC u8), into `st`'s observation tokens.
    pub fn vision(&self, st: &mut EpisodeState, frame_rgb: &[u8]) -> Result<(), PolicyError> {
        self.check(st)?;
        let buf = st.image.try_extract_tensor_mut::<u8>().expect("u8").1;
        if frame_rgb.len() != buf.len() {
            return Err(PolicyError::Input {
                what: "frame",
                expected: buf.len(),
                got: frame_rgb.len(),
            });
        }
        buf.copy_from_slice(frame_rgb);
        run(&self.vision, &st.vision_binding)
    }

    /// The recurrent step on `st`'s last vision output.
    pub fn step<'s>(&self, st: &'s mut EpisodeState) -> Result<StepOutput<'s>, PolicyError> {
        self.check(st)?;
        if self.cfg.file.memoryless {
            st.forget();
        }
        run(&self.step, &st.step_bindings[st.parity])?;
        st.parity ^= 1;
        st.steps += 1;
        Ok(st.output())
    }
}

impl EpisodeState {
    fn bind(&mut self) -> Result<(), ort::Error> {
        self.vision_binding.bind_input("image", &self.image)?;
        self.vision_binding
            .bind_output("obs_tokens", &mut self.obs_tokens)?;
        self.goal_binding
            .bind_input("goal_image", &self.goal_image)?;
        self.goal_binding.bind_input("goal_mask", &self.goal_mask)?;
        self.goal_binding
            .bind_output("cross_tokens", &mut self.cross_tokens)?;
        for parity in 0..2 {
            let b = &mut self.step_bindings[parity];
            b.bind_input("obs_tokens", &self.obs_tokens)?;
            b.bind_input("cross_tokens", &self.cross_tokens)?;
            b.bind_input("obj_id", &self.obj_id)?;
            if let (Some(pb), Some(pc)) = (&self.prev_buttons, &self.prev_camera) {
                b.bind_input("prev_buttons", pb)?;
                b.bind_input("prev_camera", pc)?;
            }
            b.bind_output("buttons_logp", &mut self.buttons_logp)?;
            b.bind_output("camera_logp", &mut self.camera_logp)?;
            b.bind_output("vpred", &mut self.vpred)?;
            b.bind_output("aux_vis", &mut self.aux_vis)?;
            let (read, write) = self.mem.split_at_mut(1);
            let (src, dst) = if parity == 0 {
                (&mut read[0], &mut write[0])
            } else {
                (&mut write[0], &mut read[0])
            };
            for (i, (s, d)) in src.iter_mut().zip(dst.iter_mut()).enumerate() {
                let (ins, outs) = memory_names(i);
                b.bind_input(ins[0].as_str(), &s.k)?;
                b.bind_input(ins[1].as_str(), &s.v)?;
                b.bind_input(ins[2].as_str(), &s.valid)?;
                b.bind_output(outs[0].as_str(), &mut d.k)?;
                b.bind_output(outs[1].as_str(), &mut d.v)?;
                b.bind_output(outs[2].as_str(), &mut d.valid)?;
            }
        }
        Ok(())
    }

    fn goal_image_mut(&mut self) -> &mut [u8] {
        self.goal_image
            .try_extract_tensor_mut::<u8>()
            .expect("u8")
            .1
    }

    fn goal_mask_mut(&mut self) -> &mut [u8] {
        self.goal_mask.try_extract_tensor_mut::<u8>().expect("u8").1
    }

    /// Invalidates the memory the next step reads (a memoryless model's every step): the
    /// step graph masks invalid slots, so K and V need no clearing.
    fn forget(&mut self) {
        for b in self.mem[self.parity].iter_mut() {
            b.valid
                .try_extract_tensor_mut::<bool>()
                .expect("bool tensor")
                .1
                .fill(false);
        }
    }

    fn clear_memory(&mut self) {
        for buf in self.mem.iter_mut() {
            for b in buf.iter_mut() {
                b.k.try_extract_tensor_mut::<f32>()
                    .expect("f32 tensor")
                    .1
                    .fill(0.0);
                b.v.try_extract_tensor_mut::<f32>()
                    .expect("f32 tensor")
                    .1
                    .fill(0.0);
                b.valid
                    .try_extract_tensor_mut::<bool>()
                    .expect("bool tensor")
                    .1
                    .fill(false);
            }
        }
        if let (Some(pb), Some(pc)) = (&mut self.prev_buttons, &mut self.prev_camera) {
            pb.try_extract_tensor_mut::<i64>().expect("i64").1.fill(0);
            pc.try_extract_tensor_mut::<f32>().expect("f32").1.fill(0.0);
        }
        self.parity = 0;
        self.steps = 0;
    }

    /// Set the previous env action fed to the next step (buttons in `BINARY_KEYS` order,
    /// camera [pitch, yaw] degrees). A model without the previous-action token ignores it.
    pub fn set_prev_action(&mut self, buttons: &[i64; NUM_BINARY_KEYS], camera: [f32; 2]) {
        if let (Some(pb), Some(pc)) = (&mut self.prev_buttons, &mut self.prev_camera) {
            pb.try_extract_tensor_mut::<i64>()
                .expect("i64")
                .1
                .copy_from_slice(buttons);
            pc.try_extract_tensor_mut::<f32>()
                .expect("f32")
                .1
                .copy_from_slice(&camera);
        }
    }

    /// Take `other`'s last vision output as this state's (classifier-free guidance sees one
    /// frame through two goals: the vision graph runs once). Both must come from one model.
    pub fn copy_vision_from(&mut self, other: &EpisodeState) -> Result<(), PolicyError> {
        if other.model != self.model {
            return Err(PolicyError::ForeignState {
                state: other.model,
                model: self.model,
            });
        }
        self.obs_tokens
            .try_extract_tensor_mut::<f32>()
            .expect("f32")
            .1
            .copy_from_slice(other.obs_tokens());
        Ok(())
    }

    /// The heads of the last step.
    pub fn output(&self) -> StepOutput<'_> {
        StepOutput {
            buttons_logp: self.buttons_logp.extract_tensor().1,
            camera_logp: self.camera_logp.extract_tensor().1,
            vpred: self.vpred.extract_tensor().1[0],
            aux_vis: self.aux_vis.extract_tensor().1,
        }
    }

    /// Steps since the episode began.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The current memory of block `i`: (K, V, valid), oldest slot first.
    pub fn memory(&self, i: usize) -> (&[f32], &[f32], &[bool]) {
        let b = &self.mem[self.parity][i];
        (
            b.k.extract_tensor().1,
            b.v.extract_tensor().1,
            b.valid.extract_tensor().1,
        )
    }

    /// The goal tokens of this episode.
    pub fn cross_tokens(&self) -> &[f32] {
        self.cross_tokens.extract_tensor().1
    }

    /// The vision output of the last frame.
    pub fn obs_tokens(&self) -> &[f32] {
        self.obs_tokens.extract_tensor().1
    }
}
