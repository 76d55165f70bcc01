//! The edge loop behind `edge-run`: capture → preprocess → vision → step → decode → map →
//! bridge, one tick at a time, with a deadline per tick and the car stopped on every failure
//! path (overrun, stale or lost camera, lost link, Ctrl+C). Every run can be recorded to MCAP
//! (`--record`), and a recording replays (`--camera mcap:FILE`) to the same actions.
//!
//! Lifecycle: [`EdgeRun::start`] (load the model, encode the goal, open camera and bridge,
//! start the recording) → [`EdgeRun::tick`] per step → [`EdgeRun::finish`] (stop the car,
//! close the recording).
//!
//! Time comes from the [`Clock`] in [`EdgeOptions`] (the cameras stamp frames with it too), so
//! the deadline, stale-frame and rate behaviours are tested on a [`crate::clock::MockClock`].
//! With `cfg_scale`, classifier-free guidance runs a second [`EpisodeState`] on the same
//! [`EdgeModel`] with the unconditioned goal. Errors are [`EdgeError`]: one variant per stage,
//! each naming the flag or file it came from.

use crate::action_map::ActionMapError;
use crate::action_map::{ActionMap, CarActionMap, CarCommand, CarPlan};
use crate::camera::{self, AnySource, CameraError, Frame, FrameSource, RoomCheck, SourceOptions};
use crate::clock::Clock;
use crate::policy::{EdgeModel, EpisodeState, Guidance, PolicyError, Provider};
use crate::preprocess::{self, GoalError, Preprocessor, ResizeError};
use crate::record::{
    ActionSelection, CameraEncoding, PolicyStep, RecordError, Recorder, RecorderOptions, RunMeta,
    StageTimings, Visibility,
};
use export::vpt::{self, AgentAction, EnvAction, Sampler};
use firmware_bridge::config::ConfigError;
use firmware_bridge::{
    open_endpoint, CarConfig, CarLink, Endpoint, LinkError, LinkStatus, MockCarServer,
};
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Why a run could not start, or stopped with an error. Each variant names where it came from;
/// `{:#}` on an `anyhow` wrapper (the binary) prints the chain of causes, each once.
#[derive(Debug, thiserror::Error)]
pub enum EdgeError {
    #[error("loading the model from {}", dir.display())]
    Model {
        dir: PathBuf,
        #[source]
        source: PolicyError,
    },
    #[error("{flag}")]
    Goal {
        flag: &'static str,
        #[source]
        source: GoalError,
    },
    #[error("give the target as --goal-mask PNG or --goal-box x0,y0,x1,y1")]
    NoTarget,
    #[error("give either --goal-mask or --goal-box, not both")]
    TwoTargets,
    #[error("--cfg-scale {0}: expected a finite guidance scale")]
    CfgScale(f32),
    #[error("--temperature {0}: expected a finite temperature above 0")]
    Temperature(f32),
    #[error("--buttons-temperature {0}: expected a finite temperature of at least 0 (0: greedy buttons)")]
    ButtonsTemperature(f32),
    #[error("encoding the goal")]
    EncodeGoal(#[source] PolicyError),
    #[error(transparent)]
    ActionMap(#[from] ActionMapError),
    #[error(transparent)]
    CarConfig(#[from] ConfigError),
    #[error("opening --camera {spec}")]
    OpenCamera {
        spec: String,
        #[source]
        source: Box<CameraError>,
    },
    #[error("opening --bridge {endpoint}")]
    OpenBridge {
        endpoint: String,
        #[source]
        source: std::io::Error,
    },
    #[error("connecting to the car")]
    Connect(#[source] LinkError),
    #[error("--record {}", path.display())]
    CreateRecord {
        path: PathBuf,
        #[source]
        source: RecordError,
    },
    #[error("writing the recording")]
    Record(#[source] RecordError),
    #[error("camera")]
    Camera(#[source] Box<CameraError>),
    #[error("preprocessing the frame")]
    Preprocess(#[source] ResizeError),
    #[error("running the policy")]
    Policy(#[source] PolicyError),
    #[error("link to the car lost")]
    LinkLost,
    #[error("driving the car")]
    Drive(#[source] LinkError),
    #[error("sending stop at the end of the run")]
    Stop(#[source] LinkError),
}

/// The interaction types of the paper's tasks, as ROCKET-2 ids (launch.py SEGMENT_MAPPING).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Interaction {
    Approach,
    Break,
    Interact,
    Hunt,
}

impl Interaction {
    pub fn obj_id(self) -> i64 {
        match self {
            Interaction::Hunt => 0,
            Interaction::Break => 2,
            Interaction::Interact => 3,
            Interaction::Approach => 6,
        }
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct EdgeOptions {
    pub camera: String,
    pub goal: PathBuf,
    pub goal_mask: Option<PathBuf>,
    pub goal_box: Option<String>,
    pub interaction: Interaction,
    pub model: PathBuf,
    pub bridge: Endpoint,
    pub car_config: Option<PathBuf>,
    /// Ticks per second; 0 = no deadline (as fast as the pipeline goes).
    pub hz: f64,
    /// Classifier-free guidance scale k: `(1 + k)·cond − k·uncond` on the log-probabilities.
    /// `None`: no guidance (one pass a step).
    pub cfg_scale: Option<f32>,
    pub max_steps: Option<u64>,
    pub record: Option<PathBuf>,
    /// `None`: greedy decoding; `Some(seed)`: seeded Gumbel-max sampling.
    pub seed: Option<u64>,
    /// Sampling temperature with `seed`: `softmax(logp / T)`; 1.0 is the policy as trained.
    pub temperature: f32,
    /// The buttons head's own temperature with `seed` (0: argmax, so a pressed button is
    /// held while it is the most likely combination); `None`: `temperature`.
    pub buttons_temperature: Option<f32>,
    pub action_map: Option<PathBuf>,
    pub threads: usize,
    /// The execution provider the graphs run on (`--ep`).
    pub provider: Provider,
    /// Frames older than this when the tick reads them are refused (the car is stopped).
    pub max_frame_age: Duration,
    pub argv: Vec<String>,
    /// The loop's time, and the cameras' ([`crate::clock::system`] for real runs).
    pub clock: Arc<dyn Clock>,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EndReason {
    MaxSteps,
    CameraEnded,
    Interrupted,
    /// With `--camera mock` and `--bridge mock`: the room's success rule held after a step
    /// (within 0.5 m of the ball, ball in view), so the episode is over, as a task's is.
    RoomSuccess,
    /// With `--camera mock` and `--bridge mock`: after a step the car's footprint touched this
    /// obstacle (the mock car drives through anything; a real one would have hit it), so
    /// the episode is over, failed.
    RoomCollision(&'static str),
}

/// How many of the last actions a [`RunSummary`] keeps.
pub const RECENT_ACTIONS: usize = 16;

/// What a run did.
#[derive(Debug, Clone)]
pub struct RunSummary {
    pub steps: u64,
    pub overruns: u64,
    pub stale_frames: u64,
    /// The last [`RECENT_ACTIONS`] actions, oldest first (the recording has them all): a
    /// summary stays the same size however long the run.
    pub actions: VecDeque<AgentAction>,
    pub end: EndReason,
    pub record: Option<PathBuf>,
    pub mean_tick_ms: f64,
    /// With `--camera mock` and `--bridge mock`: the room's success rule (within 0.5 m of the
    /// ball, ball in view) at the car's final pose. The run ends at the first step after which
    /// it holds ([`EndReason::RoomSuccess`]; `steps` is then the steps it took).
    pub room_success: Option<bool>,
}

#[cfg(feature = "mock-camera")]
pub use crate::camera::follow_mock_car;

// ---------------------------------------------------------------------------------------------
// Running a car plan (the blocking half of the action map, next to the loop that uses it)

/// How close (degrees) the camera must come to its target for a pitch command to count as
/// done.
pub const CAMERA_PITCH_TOLERANCE_DEG: f64 = 1.0;

/// Run `plan` on the car, one command after another, each after the previous completed:
/// `translate`/`rotate` return on the car's `MoveDone`; a camera pitch waits until telemetry
/// shows the camera within [`CAMERA_PITCH_TOLERANCE_DEG`] of the (clamped) target, or fails
/// with [`LinkError::MoveTimeout`] (seq 0: pitch is not a numbered move); a beep is done when
/// acknowledged (it sounds while the next command runs). On the first error the rest is
/// skipped and `stop()` is sent (best effort) before the error is returned.
pub fn execute(plan: &CarPlan, link: &CarLink) -> Result<(), LinkError> {
    for cmd in plan {
        let done = match *cmd {
            CarCommand::Translate { dx_m, dy_m } => link.translate(dx_m, dy_m),
            CarCommand::Rotate { deg } => link.rotate(deg),
            CarCommand::CameraPitch { abs_deg } => link
                .camera_pitch(abs_deg)
                .and_then(|()| wait_camera_pitch(link, abs_deg)),
            CarCommand::Beep {
                freq_hz,
                duration_ms,
            } => link.beep(freq_hz, Duration::from_millis(u64::from(duration_ms))),
        };
        if let Err(e) = done {
            if let Err(stop) = link.stop() {
                tracing::warn!("stop after a failed car command failed too: {stop}");
            }
            return Err(e);
        }
    }
    Ok(())
}

fn wait_camera_pitch(link: &CarLink, abs_deg: f64) -> Result<(), LinkError> {
    let l = &link.config().limits;
    // What `CarLink::camera_pitch` sent.
    let target = if abs_deg.is_finite() {
        abs_deg.clamp(l.camera_pitch_min_deg, l.camera_pitch_max_deg)
    } else {
        0.0
    };
    // A full sweep at the servo's rate, twice, plus slack for telemetry.
    let sweep_s = (l.camera_pitch_max_deg - l.camera_pitch_min_deg) / l.camera_pitch_rate_deg_s;
    let timeout = Duration::from_secs_f64(2.0 * sweep_s.max(0.0) + 0.5);
    let deadline = Instant::now() + timeout;
    let timed_out = LinkError::MoveTimeout {
        seq: 0,
        timeout_ms: timeout.as_millis() as u64,
    };
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(timed_out);
        }
        match link.wait_telemetry(left) {
            Ok(t)
                if (f64::from(t.camera_pitch_deg) - target).abs() <= CAMERA_PITCH_TOLERANCE_DEG =>
            {
                return Ok(())
            }
            Ok(_) => {}
            // `wait_telemetry` reports its own timeout as a lost link; with the link up it
            // was our deadline.
            Err(LinkError::LinkLost { .. }) if link.status() == LinkStatus::Up => {
                return Err(timed_out)
            }
            Err(e) => return Err(e),
        }
    }
}

/// A running edge loop.
pub struct EdgeRun {
    opts: EdgeOptions,
    model: EdgeModel,
    state: EpisodeState,
    guidance: Option<Guidance>,
    source: AnySource,
    link: CarLink,
    mock: Option<MockCarServer>,
    map: CarActionMap,
    pre: Preprocessor,
    frame: Frame,
    input: Vec<u8>,
    sampler: Option<Sampler>,
    recorder: Option<Recorder>,
    shutdown: Arc<AtomicBool>,
    prev: EnvAction,
    steps: u64,
    overruns: u64,
    stale: u64,
    actions: VecDeque<AgentAction>,
    tick_ms_sum: f64,
}

type Result<T, E = EdgeError> = std::result::Result<T, E>;

impl EdgeRun {
    /// Load everything; fails with a clear error naming the bad input.
    pub fn start(opts: EdgeOptions, shutdown: Arc<AtomicBool>) -> Result<Self> {
        if let Some(k) = opts.cfg_scale {
            if !k.is_finite() {
                return Err(EdgeError::CfgScale(k));
            }
        }
        if !Sampler::valid_temperature(opts.temperature) {
            return Err(EdgeError::Temperature(opts.temperature));
        }
        if let Some(t) = opts.buttons_temperature {
            if !Sampler::valid_buttons_temperature(t) {
                return Err(EdgeError::ButtonsTemperature(t));
            }
        }
        let model_err = |source| EdgeError::Model {
            dir: opts.model.clone(),
            source,
        };
        let model =
            EdgeModel::load_on(&opts.model, opts.threads, opts.provider).map_err(model_err)?;
        let mut state = model.new_state().map_err(model_err)?;
        let s = model.cfg.image_size() as u32;
        let goal_err = |flag| move |source| EdgeError::Goal { flag, source };
        let goal = preprocess::load_goal_image(&opts.goal, s).map_err(goal_err("--goal"))?;
        let mask = match (&opts.goal_mask, &opts.goal_box) {
            (Some(m), None) => preprocess::load_goal_mask(m, goal.source_size, s)
                .map_err(goal_err("--goal-mask"))?,
            (None, Some(b)) => {
                let [x0, y0, x1, y1] =
                    preprocess::parse_goal_box(b).map_err(goal_err("--goal-box"))?;
                preprocess::mask_from_box(x0, y0, x1, y1, goal.source_size.0, goal.source_size.1, s)
                    .map_err(goal_err("--goal-box"))?
            }
            (None, None) => return Err(EdgeError::NoTarget),
            (Some(_), Some(_)) => return Err(EdgeError::TwoTargets),
        };
        model
            .begin_episode(&mut state, &goal.rgb, &mask, opts.interaction.obj_id())
            .map_err(EdgeError::EncodeGoal)?;
        let guidance = match opts.cfg_scale {
            Some(scale) => {
                let mut g = Guidance::new(&model, scale).map_err(model_err)?;
                g.begin(&model).map_err(EdgeError::EncodeGoal)?;
                Some(g)
            }
            None => None,
        };

        let map = match &opts.action_map {
            Some(p) => ActionMap::from_file(p)?.into_car()?,
            None => ActionMap::robot_car_default(),
        };
        let car_cfg = match &opts.car_config {
            Some(p) => CarConfig::from_file(p)?,
            None => CarConfig::embedded_default(),
        };
        let source_opts = SourceOptions {
            clock: opts.clock.clone(),
            ..SourceOptions::default()
        };
        let mut source = camera::open_source(&opts.camera, &source_opts).map_err(|source| {
            EdgeError::OpenCamera {
                spec: opts.camera.clone(),
                source: Box::new(source),
            }
        })?;
        // The simulated camera sits where the car config says the real one does.
        source.set_mock_camera_height(car_cfg.geometry.camera_height_m);
        let (transport, mock) =
            open_endpoint(&opts.bridge, &car_cfg).map_err(|source| EdgeError::OpenBridge {
                endpoint: format!("{:?}", opts.bridge),
                source,
            })?;
        let link = CarLink::connect_with_cancel(transport, car_cfg, shutdown.clone())
            .map_err(EdgeError::Connect)?;

        let mut recorder = match &opts.record {
            Some(path) => {
                // PNG keeps replay bit-exact: the replayed run sees the very pixels this one saw.
                let ropts = RecorderOptions {
                    camera: CameraEncoding::Png,
                    ..RecorderOptions::default()
                };
                Some(
                    Recorder::create(path, ropts).map_err(|source| EdgeError::CreateRecord {
                        path: path.clone(),
                        source,
                    })?,
                )
            }
            None => None,
        };
        if let Some(r) = recorder.as_mut() {
            let t = opts.clock.unix_ns();
            let mut flags = std::collections::BTreeMap::new();
            flags.insert(
                "interaction".into(),
                format!("{:?}", opts.interaction).to_lowercase(),
            );
            flags.insert("hz".into(), opts.hz.to_string());
            flags.insert("bridge".into(), format!("{:?}", opts.bridge));
            if let Some(k) = opts.cfg_scale {
                flags.insert("cfg_scale".into(), k.to_string());
            }
            let meta = RunMeta {
                model_dir: opts.model.display().to_string(),
                seed: opts.seed.unwrap_or(0),
                camera: opts.camera.clone(),
                flags,
                argv: opts.argv.clone(),
                version: env!("CARGO_PKG_VERSION").into(),
            };
            (|| {
                r.write_meta(t, &meta)?;
                r.write_goal_image(t, &goal.rgb, s, s)?;
                r.write_goal_mask(t, &mask, s, s)
            })()
            .map_err(EdgeError::Record)?;
        }
        let sampler = opts.seed.map(|s| {
            let buttons = opts.buttons_temperature.unwrap_or(opts.temperature);
            Sampler::with_head_temperatures(s, buttons, opts.temperature)
        });
        let n = model.cfg.image_size();
        Ok(Self {
            pre: Preprocessor::new(s),
            input: vec![0; n * n * 3],
            frame: Frame::new(),
            sampler,
            recorder,
            shutdown,
            prev: EnvAction::noop(),
            steps: 0,
            overruns: 0,
            stale: 0,
            actions: VecDeque::with_capacity(RECENT_ACTIONS),
            tick_ms_sum: 0.0,
            opts,
            model,
            state,
            guidance,
            source,
            link,
            mock,
            map,
        })
    }

    /// The link to the car (for its counters and sent log).
    pub fn link(&self) -> &CarLink {
        &self.link
    }

    /// The in-process mock car, with `--bridge mock`.
    pub fn mock_car(&self) -> Option<&MockCarServer> {
        self.mock.as_ref()
    }

    fn stop_car(&self, why: &str) {
        tracing::warn!("stopping the car: {why}");
        if let Err(e) = self.link.stop() {
            tracing::error!("stop failed: {e}");
        }
    }

    /// One tick. `Ok(None)` to continue, `Ok(Some(reason))` when the run is over.
    pub fn tick(&mut self) -> Result<Option<EndReason>> {
        if self.shutdown.load(Ordering::Relaxed) {
            return Ok(Some(EndReason::Interrupted));
        }
        if let Some(max) = self.opts.max_steps {
            if self.steps >= max {
                return Ok(Some(EndReason::MaxSteps));
            }
        }
        if self.link.status() == LinkStatus::Lost {
            self.stop_car("link lost");
            return Err(EdgeError::LinkLost);
        }
        let clock = &*self.opts.clock;
        let t0 = clock.now();
        let deadline =
            (self.opts.hz > 0.0).then(|| t0 + Duration::from_secs_f64(1.0 / self.opts.hz));
        let mut tm = StageTimings::default();

        // Capture. The mock camera sees the mock car's pose (closed loop).
        if let Some(mock) = &self.mock {
            self.source.follow_mock_car(mock);
        }
        let got = match self.source.next_frame_into(&mut self.frame) {
            Ok(got) => got,
            Err(e) => {
                self.stop_car("camera lost");
                return Err(EdgeError::Camera(Box::new(e)));
            }
        };
        if !got {
            return Ok(Some(EndReason::CameraEnded));
        }
        let t1 = clock.now();
        tm.capture = StageTimings::ms(t1 - t0);
        if self.frame.check_fresh(t1, self.opts.max_frame_age).is_err() {
            self.stale += 1;
            self.stop_car("stale camera frame");
            return Ok(None);
        }
        if let Some(r) = self.recorder.as_mut() {
            r.write_camera(&self.frame).map_err(EdgeError::Record)?;
        }

        // Preprocess, vision, step (twice with guidance, on one vision output).
        let t1 = clock.now();
        self.pre
            .run(
                &self.frame.rgb,
                self.frame.width,
                self.frame.height,
                &mut self.input,
            )
            .map_err(EdgeError::Preprocess)?;
        let t2 = clock.now();
        let (buttons, camera) = (self.prev.binary_values(), self.prev.camera);
        self.state.set_prev_action(&buttons, camera);
        self.model
            .vision(&mut self.state, &self.input)
            .map_err(EdgeError::Policy)?;
        if let Some(g) = self.guidance.as_mut() {
            g.follow(&self.state, &buttons, camera)
                .map_err(EdgeError::Policy)?;
        }
        let t3 = clock.now();
        let out = self
            .model
            .step(&mut self.state)
            .map_err(EdgeError::Policy)?;
        let (buttons_logp, camera_logp) = match self.guidance.as_mut() {
            Some(g) => g.mix(&self.model, &out).map_err(EdgeError::Policy)?,
            None => (out.buttons_logp, out.camera_logp),
        };
        let t4 = clock.now();
        let (action, selection) = match self.sampler.as_mut() {
            Some(s) => (
                s.sample(buttons_logp, camera_logp),
                ActionSelection::Sampled,
            ),
            None => (
                vpt::greedy(buttons_logp, camera_logp),
                ActionSelection::Greedy,
            ),
        };
        let aux = out.aux_vis;
        let visibility = Visibility {
            exist_prob: 1.0 / (1.0 + (-aux[0]).exp()),
            point_yx: [aux[1], aux[2]],
            bbox: [aux[3], aux[4], aux[5], aux[6]],
        };
        let env = vpt::agent_to_env(&action);
        let t5 = clock.now();
        let pitch_now = self
            .link
            .telemetry()
            .map(|(t, _)| t.camera_pitch_deg as f64)
            .unwrap_or(0.0);
        let plan: CarPlan = self.map.car_commands(&env, pitch_now);
        let t6 = clock.now();
        tm.preprocess = StageTimings::ms(t2 - t1);
        tm.vision = StageTimings::ms(t3 - t2);
        tm.step = StageTimings::ms(t4 - t3);
        tm.decode = StageTimings::ms(t5 - t4);
        tm.map = StageTimings::ms(t6 - t5);

        // Bridge: sequential, each command waits for completion, unless the tick already
        // missed its deadline, in which case the (stale) action is dropped and the car stopped.
        let overrun = deadline.is_some_and(|d| clock.now() > d);
        let mut interrupted = false;
        if overrun {
            self.overruns += 1;
            self.stop_car("tick deadline missed before the action went out");
        } else if let Err(e) = execute(&plan, &self.link) {
            if self.shutdown.load(Ordering::Relaxed) {
                // Ctrl+C cancelled the move in flight: record the step, then end (`finish`
                // sends the stop).
                interrupted = true;
            } else {
                self.stop_car("command failed");
                return Err(EdgeError::Drive(e));
            }
        }
        let t7 = clock.now();
        tm.bridge = StageTimings::ms(t7 - t6);
        tm.tick = StageTimings::ms(t7 - t0);
        self.tick_ms_sum += tm.tick as f64;

        if let Some(r) = self.recorder.as_mut() {
            let step = PolicyStep {
                step: self.steps,
                frame_seq: self.frame.seq,
                frame_stamp_ns: self.frame.stamp_ns,
                agent_action: action,
                env_action: env,
                selection,
                visibility,
                timings_ms: tm,
                car_plan: if overrun {
                    vec!["(dropped: overrun)".into()]
                } else {
                    plan.iter().map(|c| format!("{c:?}")).collect()
                },
            };
            let t = clock.unix_ns();
            r.write_step(t, &step).map_err(EdgeError::Record)?;
            if let Some((tel, _)) = self.link.telemetry() {
                r.write_telemetry(t, &tel).map_err(EdgeError::Record)?;
            }
        }
        // A ring of the last few: once full, a push reuses the slot it pops (no allocation).
        if self.actions.len() == RECENT_ACTIONS {
            self.actions.pop_front();
        }
        self.actions.push_back(action);
        self.prev = env;
        self.steps += 1;
        if interrupted {
            return Ok(Some(EndReason::Interrupted));
        }
        if let Some(mock) = &self.mock {
            match self.source.mock_room_check(mock) {
                Some(c) if c.success => return Ok(Some(EndReason::RoomSuccess)),
                Some(RoomCheck {
                    collision: Some(what),
                    ..
                }) => return Ok(Some(EndReason::RoomCollision(what))),
                _ => {}
            }
        }
        // Hold the rate: wait out the rest of the period.
        if let Some(d) = deadline {
            clock.sleep_until(d);
        }
        Ok(None)
    }

    /// Stop the car, close the recording.
    pub fn finish(mut self, end: EndReason) -> Result<RunSummary> {
        let room_success = match &self.mock {
            Some(mock) => self.source.mock_room_success(mock),
            None => None,
        };
        let EdgeRun {
            link,
            recorder,
            steps,
            overruns,
            stale,
            actions,
            tick_ms_sum,
            mock,
            ..
        } = self;
        let stopped = link.shutdown();
        let record = match recorder {
            Some(r) => Some(r.finish().map_err(EdgeError::Record)?),
            None => None,
        };
        drop(mock);
        stopped.map_err(EdgeError::Stop)?;
        Ok(RunSummary {
            steps,
            overruns,
            stale_frames: stale,
            actions,
            end,
            record,
            room_success,
            mean_tick_ms: if steps > 0 {
                tick_ms_sum / steps as f64
            } else {
                0.0
            },
        })
    }

    /// Run to the end.
    pub fn run(mut self) -> Result<RunSummary> {
        loop {
            match self.tick() {
                Ok(None) => continue,
                Ok(Some(end)) => return self.finish(end),
                Err(e) => {
                    // Keep what was recorded: close the file, then report the error.
                    let _ = self.finish(EndReason::Interrupted);
                    return Err(e);
                }
            }
        }
    }
}
