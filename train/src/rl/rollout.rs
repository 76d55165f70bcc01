//! A rollout worker's envs: N [`TaskEnv`]s, one batched forward pass of the current policy
//! per tick (no grad), actions sampled from both heads, and fragments of `fragment_len`
//! steps per env cut as they fill.
//!
//! * **An inference queue**: envs work off the tick's thread. An env that starts an episode
//!   generates its world and renders its goal view on a thread of its own; an env that got
//!   its action executes it on a thread of its own (so the envs' steps run in parallel).
//!   An env whose work is done is ready, and a tick's batch runs when every env is ready
//!   (it fills) or once [`RolloutConfig::deadline`] has passed with at least one ready
//!   (`None`: it waits for all, i.e. lockstep, and the run is deterministic). The envs left
//!   out keep their memory untouched and join a later tick ([`TickOut::waiting_steps`],
//!   [`TickOut::waiting_resets`]).
//!
//! * Each env's memory is carried across ticks and reset when its episode starts; the goal
//!   is encoded once per episode.
//! * A fragment stores the memory at its first step ([`memory::capture`]) and, when the tick
//!   after its last step has run, the value of that next observation (`next_value`).
//! * A truncated episode (time limit) spends one more tick on its final observation: that
//!   forward pass gives `trunc_value`, the bootstrap GAE needs; its action is not taken.
//! * Values are stored denormalised (the value head predicts normalised returns).
//! * **Faults**: an env whose reset or step panics, errs or yields a non-finite reward is
//!   rebuilt and starts a new episode; its partial fragment is *dropped* (not closed as
//!   truncated: its last steps would have no bootstrap), its steps counted in
//!   [`TickOut::dropped_steps`]. The dropped fragment's sequence number is skipped, so GAE
//!   never chains across the gap. Every other env carries on untouched.

use super::fragment::{Fragment, FragmentKey, DONE, FIRST, TRUNCATED};
use super::memory;
use super::normalize::EwmaNormalizer;
use crate::model::{PolicyInput, PolicyState, Rocket2};
use anyhow::{bail, Result};
use export::model_config::ModelConfig;
use export::vpt::{self, agent_to_env, BUTTON_CLASSES, CAMERA_CLASSES};
use rocket_rng::Xoshiro256StarStar;
use rocket_tasks::vpt::from_env;
use rocket_tasks::{Difficulty, Family, GoalRenderer, Task, TaskEnv, TaskStep};
use tch::{Device, Kind, Tensor};
use voxel_sim::pixel_env::ObsConfig;

/// Draws tasks with a family mix and a difficulty mix (weights; a cell without tasks is
/// never drawn).
#[derive(Clone, Debug)]
pub struct TaskSampler {
    cells: Vec<((Family, Difficulty), Vec<Task>)>,
    weights: Vec<f64>,
    rng: Xoshiro256StarStar,
}

impl TaskSampler {
    pub fn new(
        tasks: &[Task],
        families: &[(Family, f64)],
        difficulties: &[(Difficulty, f64)],
        seed: u64,
    ) -> Result<Self> {
        let mut cells = Vec::new();
        let mut weights = Vec::new();
        for &(f, wf) in families {
            for &(d, wd) in difficulties {
                if wf < 0.0 || wd < 0.0 || !wf.is_finite() || !wd.is_finite() {
                    bail!(
                        "{}/{}: weights must be finite and non-negative",
                        f.name(),
                        d.name()
                    );
                }
                let ts: Vec<Task> = tasks
                    .iter()
                    .filter(|t| t.family == f && t.difficulty == d)
                    .cloned()
                    .collect();
                if !ts.is_empty() && wf * wd > 0.0 {
                    cells.push(((f, d), ts));
                    weights.push(wf * wd);
                }
            }
        }
        if cells.is_empty() {
            bail!("no task of the store matches the family and difficulty mix");
        }
        Ok(TaskSampler {
            cells,
            weights,
            rng: Xoshiro256StarStar::new(seed),
        })
    }

    pub fn draw(&mut self) -> Task {
        let total: f64 = self.weights.iter().sum();
        let mut u = self.rng.next_f64() * total;
        let mut c = self.cells.len() - 1;
        for (i, w) in self.weights.iter().enumerate() {
            if u < *w {
                c = i;
                break;
            }
            u -= w;
        }
        let ts = &self.cells[c].1;
        ts[self.rng.below(ts.len() as u64) as usize].clone()
    }
}

#[derive(Clone, Copy, Debug)]
pub struct RolloutConfig {
    pub worker: u32,
    pub envs: usize,
    pub fragment_len: usize,
    pub seed: u64,
    /// How long a tick waits for envs still resetting or stepping before it runs the batch
    /// without them (`None`: wait for every env, i.e. lockstep). A tick with no env ready
    /// always waits for the first.
    pub deadline: Option<std::time::Duration>,
    /// The progress reward per block closed on the target (`[reward] progress`; 0: none):
    /// a step's reward is its outcome plus `progress_reward · (d − d')`, the eye-to-target
    /// distance before and after the step, each step's change clamped to ±1 block (a
    /// step moves the agent ≤ 0.3); no shaping on a step where the target is gone.
    pub progress_reward: f32,
}

/// A finished episode, for the metrics.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeEnd {
    pub family: Family,
    pub difficulty: Difficulty,
    pub success: bool,
    pub steps: u32,
    pub ret: f32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Needs a new episode before the next forward pass.
    Reset,
    /// Its env is resetting (world generation, goal view) on a thread of its own.
    Resetting,
    /// Ready for the next forward pass.
    Running,
    /// Its env is executing the last action on a thread of its own.
    Stepping,
    /// Truncated: the next forward pass values the final observation.
    Final,
}

/// What a reset thread hands back: the env, its goal renderer, and the goal view (`None`
/// when the reset failed or panicked).
type ResetResult = (TaskEnv, GoalRenderer, Option<rocket_tasks::GoalView>);

/// What a step thread hands back: the env, the step and the blocks it closed on the target
/// (`None` when it panicked or its reward or progress is not finite).
type StepResult = (TaskEnv, Option<(TaskStep, f32)>);

/// The work a slot's env is doing off the tick's thread.
enum Job {
    Reset(std::thread::JoinHandle<ResetResult>),
    Step(std::thread::JoinHandle<StepResult>),
}

impl Job {
    fn is_finished(&self) -> bool {
        match self {
            Job::Reset(h) => h.is_finished(),
            Job::Step(h) => h.is_finished(),
        }
    }
}

struct Slot {
    /// `None` while a reset or step thread holds it, or after a fault (the next reset
    /// builds one).
    env: Option<TaskEnv>,
    /// The slot's goal renderer (it travels with the env to the reset thread).
    goals: GoalRenderer,
    job: Option<Job>,
    task: Option<Task>,
    phase: Phase,
    frag: Option<Fragment>,
    seq: u64,
    t: u32,
    ret: f32,
    success: bool,
    prev: vpt::EnvAction,
    /// The classes of `prev` (none at an episode's start).
    prev_classes: Option<[i64; 2]>,
    /// Test hook: the next step panics.
    fault: bool,
    /// Test hook: the next step takes this much longer.
    delay: Option<std::time::Duration>,
}

impl Slot {
    /// A reset or step thread that has finished (its result waits to be joined).
    fn job_finished(&self) -> bool {
        self.job.as_ref().is_some_and(Job::is_finished)
    }

    fn step_running(&self) -> bool {
        matches!(&self.job, Some(Job::Step(h)) if !h.is_finished())
    }

    /// Ready for the forward pass: to act, or to value its final frame.
    fn ready(&self) -> bool {
        matches!(self.phase, Phase::Running | Phase::Final)
    }

    /// The env of a slot that is running (or valuing its final frame).
    fn running_env(&self) -> &TaskEnv {
        self.env.as_ref().expect("a running slot has its env")
    }
}

/// What one tick produced.
#[derive(Default)]
pub struct TickOut {
    pub fragments: Vec<Fragment>,
    pub episodes: Vec<EpisodeEnd>,
    /// Env steps taken (actions executed).
    pub steps: usize,
    /// Envs in this tick's forward pass (fewer than all when resets ran past the deadline).
    pub acted: usize,
    /// Envs rebuilt after a panic, an error or a non-finite reward.
    pub failures: usize,
    /// Steps of the partial fragments those envs dropped.
    pub dropped_steps: usize,
    /// Envs left out of this tick's batch because their env step was still running at the
    /// deadline (always 0 in lockstep).
    pub waiting_steps: usize,
    /// Envs left out because their reset was still running.
    pub waiting_resets: usize,
}

pub struct Rollout {
    cfg: RolloutConfig,
    model_cfg: ModelConfig,
    slots: Vec<Slot>,
    state: PolicyState,
    cross: Tensor,
    /// The frozen reference's memory and goal tokens, run alongside when one is given.
    ref_state: PolicyState,
    ref_cross: Tensor,
    sampler: vpt::Sampler,
    device: Device,
}

impl Rollout {
    pub fn new(cfg: RolloutConfig, model_cfg: &ModelConfig, device: Device) -> Result<Self> {
        if cfg.envs == 0 || cfg.fragment_len == 0 {
            bail!("a rollout needs at least one env and a fragment length of at least 1");
        }
        let slots = (0..cfg.envs)
            .map(|_| Slot {
                env: None,
                goals: GoalRenderer::new(),
                job: None,
                task: None,
                phase: Phase::Reset,
                frag: None,
                seq: 0,
                t: 0,
                ret: 0.0,
                success: false,
                prev: vpt::EnvAction::noop(),
                prev_classes: None,
                fault: false,
                delay: None,
            })
            .collect();
        let (b, n, h) = (
            cfg.envs as i64,
            model_cfg.num_patches() as i64,
            model_cfg.hiddim() as i64,
        );
        Ok(Rollout {
            cfg,
            model_cfg: model_cfg.clone(),
            slots,
            state: PolicyState::initial(model_cfg, cfg.envs, device),
            cross: Tensor::zeros([b, n, h], (Kind::Float, device)),
            ref_state: PolicyState::initial(model_cfg, cfg.envs, device),
            ref_cross: Tensor::zeros([b, n, h], (Kind::Float, device)),
            sampler: vpt::Sampler::new(cfg.seed),
            device,
        })
    }

    /// The memory every env carries now (tests compare it with a replay).
    pub fn state(&self) -> &PolicyState {
        &self.state
    }

    /// One batched forward pass on the envs that are ready, whose actions then run on a
    /// thread per env. `version` is the policy version recorded in the fragments started
    /// now. With a `reference` (the frozen imitation policy) its memory is carried too and
    /// stored in the fragments.
    ///
    /// The batch runs when every env is ready (it fills), or once the deadline has passed
    /// with at least one ready; without a deadline (lockstep) it waits for every env, and
    /// the run is deterministic.
    pub fn tick(
        &mut self,
        model: &Rocket2,
        reference: Option<&Rocket2>,
        version: u64,
        tasks: &mut TaskSampler,
        norm: &EwmaNormalizer,
    ) -> Result<TickOut> {
        let _g = tch::no_grad_guard();
        let s = self.model_cfg.image_size();
        let (si, l) = (s as i64, self.cfg.fragment_len);
        let b = self.slots.len();
        let mut out = TickOut::default();
        let mut reset = vec![false; b];
        // The queue: join what has finished (a finished step may end an episode, whose
        // reset starts at once), start resets, until the batch fills or the deadline passes.
        let t0 = std::time::Instant::now();
        loop {
            // In lockstep the steps are joined all together, in slot order, so the tasks
            // are drawn in the same order on every run.
            let join_steps =
                self.cfg.deadline.is_some() || !self.slots.iter().any(Slot::step_running);
            self.join_finished(model, reference, join_steps, &mut reset, &mut out)?;
            self.launch_resets(tasks, s);
            let busy = self.slots.iter().any(|s| s.job.is_some());
            let ready = self.slots.iter().any(Slot::ready);
            let past_deadline = self.cfg.deadline.is_some_and(|d| t0.elapsed() >= d);
            if !busy || (ready && past_deadline) {
                break;
            }
            if !self.slots.iter().any(Slot::job_finished) {
                std::thread::sleep(std::time::Duration::from_micros(100));
            }
        }
        for slot in &self.slots {
            match slot.phase {
                Phase::Stepping => out.waiting_steps += 1,
                Phase::Resetting => out.waiting_resets += 1,
                _ => {}
            }
        }
        self.state.reset_where(&reset);
        self.ref_state.reset_where(&reset);
        // Fragments that start at this step take the memory now.
        let mut start_mem = vec![None; b];
        for (k, slot) in self.slots.iter().enumerate() {
            let full = slot.frag.as_ref().is_none_or(|f| f.len() >= l);
            if slot.phase == Phase::Running && full {
                let ref_mem = match reference {
                    Some(_) => memory::capture(&self.ref_state, k)?,
                    None => Vec::new(),
                };
                start_mem[k] = Some((memory::capture(&self.state, k)?, ref_mem));
            }
        }
        // The forward pass, on the envs ready to act (or to value their final frame).
        let part: Vec<usize> = (0..b).filter(|&k| self.slots[k].ready()).collect();
        if part.is_empty() {
            return Ok(out);
        }
        out.acted = part.len();
        let mut frames = Vec::with_capacity(part.len() * s * s * 3);
        let (mut obj, mut pb, mut pc) = (
            Vec::with_capacity(part.len()),
            Vec::with_capacity(part.len() * 19),
            Vec::with_capacity(part.len() * 2),
        );
        for &k in &part {
            let slot = &self.slots[k];
            frames.extend_from_slice(slot.running_env().obs().rgb);
            obj.push(slot.task.as_ref().map_or(-1, |t| t.obj_id));
            pb.extend_from_slice(&slot.prev.binary_values());
            pc.extend_from_slice(&slot.prev.camera);
        }
        let bi = part.len() as i64;
        let image = Tensor::from_slice(&frames)
            .view([bi, 1, si, si, 3])
            .to_device(self.device);
        let obj_id = Tensor::from_slice(&obj)
            .view([bi, 1])
            .to_device(self.device);
        let prev_buttons = Tensor::from_slice(&pb)
            .view([bi, 1, 19])
            .to_device(self.device);
        let prev_camera = Tensor::from_slice(&pc)
            .view([bi, 1, 2])
            .to_device(self.device);
        let input = PolicyInput {
            image: &image,
            obj_id: &obj_id,
            prev_buttons: &prev_buttons,
            prev_camera: &prev_camera,
        };
        let idx = (part.len() < b).then(|| {
            Tensor::from_slice(&part.iter().map(|&k| k as i64).collect::<Vec<_>>())
                .to_device(self.device)
        });
        let o = forward_subset(model, &input, &self.cross, &mut self.state, idx.as_ref());
        if let Some(r) = reference {
            forward_subset(
                r,
                &input,
                &self.ref_cross,
                &mut self.ref_state,
                idx.as_ref(),
            );
        }
        let cpu = |t: &Tensor| -> Result<Vec<f32>> {
            Ok(Vec::try_from(
                t.to_kind(Kind::Float).reshape([-1]).to_device(Device::Cpu),
            )?)
        };
        let (bl, cl, vp) = (cpu(&o.buttons_logp)?, cpu(&o.camera_logp)?, cpu(&o.vpred)?);
        for (j, &k) in part.iter().enumerate() {
            let slot = &mut self.slots[k];
            let value = norm.denormalize(vp[j]);
            let full = slot.frag.as_ref().is_some_and(|f| f.len() >= l);
            if full || slot.phase == Phase::Final {
                if let Some(f) = slot.frag.as_mut() {
                    if slot.phase == Phase::Final {
                        *f.trunc_value.last_mut().expect("a truncated step") = value;
                    }
                    if f.len() >= l {
                        f.next_value = value;
                        out.fragments.push(slot.frag.take().expect("checked"));
                    }
                }
            }
            if slot.phase == Phase::Final {
                slot.phase = Phase::Reset;
                continue;
            }
            if let Some((mem, ref_mem)) = start_mem[k].take() {
                let (m, h) = memory::shape(&self.state);
                slot.frag = Some(Fragment {
                    key: FragmentKey {
                        worker: self.cfg.worker,
                        env: k as u32,
                        seq: slot.seq,
                    },
                    version,
                    size: s,
                    frames: Vec::with_capacity(l * s * s * 3),
                    buttons: Vec::with_capacity(l),
                    camera: Vec::with_capacity(l),
                    reward: Vec::with_capacity(l),
                    flags: Vec::with_capacity(l),
                    task_id: Vec::with_capacity(l),
                    obj_id: Vec::with_capacity(l),
                    logp: Vec::with_capacity(2 * l),
                    value: Vec::with_capacity(l),
                    trunc_value: Vec::with_capacity(l),
                    next_value: 0.0,
                    prev_action: slot.prev_classes,
                    memory: mem,
                    ref_memory: ref_mem,
                    mem_shape: (m, h),
                });
                slot.seq += 1;
            }
            let brow = &bl[j * BUTTON_CLASSES..(j + 1) * BUTTON_CLASSES];
            let crow = &cl[j * CAMERA_CLASSES..(j + 1) * CAMERA_CLASSES];
            let a = self.sampler.sample(brow, crow);
            let task = slot.task.as_ref().expect("a running slot has a task");
            let f = slot.frag.as_mut().expect("a running slot has a fragment");
            let mut env = slot.env.take().expect("a running slot has its env");
            f.frames.extend_from_slice(env.obs().rgb);
            f.buttons.push(i64::from(a.buttons));
            f.camera.push(i64::from(a.camera));
            f.task_id.push(task.id as i64);
            f.obj_id.push(task.obj_id);
            f.logp.push(brow[a.buttons as usize]);
            f.logp.push(crow[a.camera as usize]);
            f.value.push(value);
            f.trunc_value.push(0.0);
            let env_a = agent_to_env(&a);
            let action = from_env(&env_a);
            slot.prev = env_a;
            slot.prev_classes = Some([i64::from(a.buttons), i64::from(a.camera)]);
            // The env executes the action on a thread of its own; the next tick's queue
            // takes its result.
            let fault = std::mem::take(&mut slot.fault);
            let delay = slot.delay.take();
            let shaped = self.cfg.progress_reward != 0.0;
            slot.job = Some(Job::Step(std::thread::spawn(move || {
                let stepped = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    if let Some(d) = delay {
                        std::thread::sleep(d);
                    }
                    assert!(!fault, "injected env fault");
                    // The distances only when the progress reward is on.
                    let distance = |env: &TaskEnv| shaped.then(|| env.target_distance()).flatten();
                    let before = distance(&env);
                    let st = env.step(&action).1;
                    let closed = match (before, distance(&env)) {
                        (Some(a), Some(b)) => (a - b).clamp(-1.0, 1.0) as f32,
                        _ => 0.0,
                    };
                    (st, closed)
                }));
                let step = stepped
                    .ok()
                    .filter(|(st, closed)| st.reward.is_finite() && closed.is_finite());
                (env, step)
            })));
            slot.phase = Phase::Stepping;
        }
        Ok(out)
    }

    /// Starts an episode on every slot that needs one: it draws a task and resets on a
    /// thread of its own (world generation and the goal view are the slow part of a reset).
    fn launch_resets(&mut self, tasks: &mut TaskSampler, s: usize) {
        for slot in self.slots.iter_mut() {
            if slot.phase != Phase::Reset {
                continue;
            }
            let task = tasks.draw();
            let env = slot.env.take();
            let mut goals = std::mem::take(&mut slot.goals);
            let t = task.clone();
            slot.job = Some(Job::Reset(std::thread::spawn(move || {
                // A new env only for the first episode and after a fault.
                let mut env = env.unwrap_or_else(|| new_env(s));
                let g = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    env.reset(&t).ok()?;
                    goals.goal(&t, s, s).ok()
                }))
                .ok()
                .flatten();
                (env, goals, g)
            })));
            slot.task = Some(task);
            slot.phase = Phase::Resetting;
        }
    }

    /// Joins the finished jobs (steps only when `steps`): a finished reset encodes its goal
    /// and marks its memory row in `reset`; a finished step records its reward and flags
    /// and may end the episode. A job that failed rebuilds its env.
    fn join_finished(
        &mut self,
        model: &Rocket2,
        reference: Option<&Rocket2>,
        steps: bool,
        reset: &mut [bool],
        out: &mut TickOut,
    ) -> Result<()> {
        let si = self.model_cfg.image_size() as i64;
        for (k, slot) in self.slots.iter_mut().enumerate() {
            if !slot.job_finished() || (!steps && matches!(slot.job, Some(Job::Step(_)))) {
                continue;
            }
            match slot.job.take().expect("checked") {
                Job::Reset(h) => {
                    let g = match h.join() {
                        Ok((env, goals, Some(g))) => {
                            slot.env = Some(env);
                            slot.goals = goals;
                            g
                        }
                        Ok((_, goals, None)) => {
                            // Rebuilt; it tries another task next tick.
                            slot.goals = goals;
                            fault_steps(slot, out);
                            continue;
                        }
                        Err(_) => {
                            fault_steps(slot, out);
                            continue;
                        }
                    };
                    let gi = Tensor::from_slice(&g.rgb)
                        .view([1, si, si, 3])
                        .to_device(self.device);
                    let gm = Tensor::from_slice(&g.mask)
                        .view([1, si, si])
                        .to_device(self.device);
                    self.cross
                        .narrow(0, k as i64, 1)
                        .copy_(&model.encode_goal(&gi, &gm));
                    if let Some(r) = reference {
                        self.ref_cross
                            .narrow(0, k as i64, 1)
                            .copy_(&r.encode_goal(&gi, &gm));
                    }
                    (slot.t, slot.ret, slot.success) = (0, 0.0, false);
                    slot.prev = vpt::EnvAction::noop();
                    slot.prev_classes = None;
                    slot.phase = Phase::Running;
                    reset[k] = true;
                }
                Job::Step(h) => {
                    let (step, closed) = match h.join() {
                        Ok((env, Some(st))) => {
                            slot.env = Some(env);
                            st
                        }
                        _ => {
                            fault_steps(slot, out);
                            continue;
                        }
                    };
                    let f = slot.frag.as_mut().expect("a stepping slot has a fragment");
                    let mut flags = if slot.t == 0 { FIRST } else { 0 };
                    if step.terminated {
                        flags |= DONE;
                    } else if step.truncated {
                        flags |= TRUNCATED;
                    }
                    let reward = step.reward + self.cfg.progress_reward * closed;
                    f.reward.push(reward);
                    f.flags.push(flags);
                    slot.t += 1;
                    slot.ret += reward;
                    slot.success |= step.success;
                    out.steps += 1;
                    slot.phase = Phase::Running;
                    if slot.running_env().done() {
                        let task = slot.task.as_ref().expect("a running slot has a task");
                        out.episodes.push(EpisodeEnd {
                            family: task.family,
                            difficulty: task.difficulty,
                            success: slot.success,
                            steps: slot.t,
                            ret: slot.ret,
                        });
                        slot.phase = if step.terminated {
                            Phase::Reset
                        } else {
                            Phase::Final
                        };
                    }
                }
            }
        }
        Ok(())
    }

    /// Steps executed into fragments not yet complete (lost if the worker dies now).
    pub fn open_steps(&self) -> usize {
        self.slots
            .iter()
            .filter_map(|s| s.frag.as_ref())
            .map(|f| f.reward.len())
            .sum()
    }

    /// Test hook: env `k`'s next step panics (as a simulator bug would).
    #[doc(hidden)]
    pub fn inject_fault(&mut self, k: usize) {
        self.slots[k].fault = true;
    }

    /// Test hook: env `k`'s next step takes `d` longer (a slow simulator step).
    #[doc(hidden)]
    pub fn inject_delay(&mut self, k: usize, d: std::time::Duration) {
        self.slots[k].delay = Some(d);
    }
}

/// The policy on the batch rows `idx` of `state` and `cross` (all rows when `None`); the
/// memory of the other rows is left as it is.
fn forward_subset(
    model: &Rocket2,
    input: &PolicyInput,
    cross: &Tensor,
    state: &mut PolicyState,
    idx: Option<&Tensor>,
) -> crate::model::PolicyOutput {
    let Some(idx) = idx else {
        return model.forward(input, cross, state);
    };
    let mut sub = PolicyState {
        blocks: state
            .blocks
            .iter()
            .map(|s| crate::model::recurrent::BlockState {
                k: s.k.index_select(0, idx),
                v: s.v.index_select(0, idx),
                valid: s.valid.index_select(0, idx),
            })
            .collect(),
    };
    let o = model.forward(input, &cross.index_select(0, idx), &mut sub);
    for (s, n) in state.blocks.iter_mut().zip(sub.blocks) {
        s.k = s.k.index_copy(0, idx, &n.k);
        s.v = s.v.index_copy(0, idx, &n.v);
        s.valid = s.valid.index_copy(0, idx, &n.valid);
    }
    o
}

/// An env for frames of `s`×`s`.
fn new_env(s: usize) -> TaskEnv {
    TaskEnv::new(ObsConfig {
        width: s,
        height: s,
        ids: false,
    })
}

/// A faulted slot: the env is dropped (its next reset thread builds a new one), its partial
/// fragment dropped, and it starts over.
fn fault_steps(slot: &mut Slot, out: &mut TickOut) {
    slot.env = None;
    out.failures += 1;
    out.dropped_steps += slot.frag.take().map_or(0, |f| f.reward.len()); // executed steps
    slot.phase = Phase::Reset;
    slot.task = None;
}
