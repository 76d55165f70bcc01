//! `rocket-train eval`: one harness that measures success honestly, on any policy:
//!
//! * `expert`: the scripted expert (no perturbations);
//! * `random`: a uniformly random VPT action (button class and camera class) every step;
//! * a checkpoint (`.safetensors`, or a run directory holding `checkpoint.safetensors`): the
//!   tch model, greedy, `B` episodes batched per forward pass;
//! * an exported model directory (`manifest.json` + ONNX graphs): the deployed artefact,
//!   through the same `runtime::policy::EdgeModel` graphs and `vpt::greedy` decoding that
//!   `edge-run` uses, one `EpisodeState` per episode, episodes spread over threads.
//!
//! Every task runs through `TaskEnv` up to its time limit. The report is a
//! `rocket_tasks::report::SuccessReport` (JSON and Markdown): success per family ×
//! difficulty with 95% Wilson intervals, mean steps to success, and the funnel `seen` (the
//! target in the agent's frame at some step) → `reached` → success. Beside it,
//! `REPORT.episodes.jsonl` holds one [`EpisodeLine`] per episode (what the task holds, how
//! it ended, and its [`Sight`]), which `rocket-train compare` pairs across two policies. Episode strips (PNG
//! contact sheets of the goal view and every k-th frame) are written for a sample of
//! successes and failures. Sampled and random episodes draw from a stream of their own
//! ([`episode_seed`]: the run's seed and the task id), so a report does not depend on the
//! thread count.

use crate::checkpoint;
use crate::edge_policy::EdgePolicy;
use crate::model::{PolicyInput, PolicyState, Rocket2};
use anyhow::{bail, Context, Result};
use export::model_config::ModelConfig;
use export::vpt::{self, agent_to_env, AgentAction, BUTTON_CLASSES, CAMERA_CLASSES};
use indicatif::{ProgressBar, ProgressStyle};
use rocket_rng::Xoshiro256StarStar;
use rocket_tasks::expert::{Expert, ExpertConfig};
use rocket_tasks::report::{SuccessReport, Tally};
use rocket_tasks::vpt::from_env;
use rocket_tasks::{Difficulty, Family, GoalRenderer, Task, TaskEnv, TaskStore};
use runtime::policy::EdgeModel;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use tch::{nn, Device, Kind, Tensor};
use voxel_sim::pixel_env::ObsConfig;
use voxel_sim::Action;

/// Which policy to evaluate.
#[derive(Clone, Debug, PartialEq)]
pub enum PolicySpec {
    Expert,
    Random,
    Checkpoint(PathBuf),
    Onnx(PathBuf),
}

impl PolicySpec {
    /// `expert`, `random`, a checkpoint file or run directory, or an exported model directory.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "expert" => return Ok(PolicySpec::Expert),
            "random" => return Ok(PolicySpec::Random),
            _ => {}
        }
        let p = PathBuf::from(s);
        if p.join("manifest.json").is_file() {
            return Ok(PolicySpec::Onnx(p));
        }
        if p.join("checkpoint.safetensors").is_file() {
            return Ok(PolicySpec::Checkpoint(p.join("checkpoint.safetensors")));
        }
        if p.is_file() && p.extension().is_some_and(|e| e == "safetensors") {
            return Ok(PolicySpec::Checkpoint(p));
        }
        bail!(
            "--policy {s}: expected expert, random, a .safetensors checkpoint, a run directory \
             with checkpoint.safetensors, or an exported model directory with manifest.json"
        )
    }
}

/// What `rocket-train eval` runs.
#[derive(Clone, Debug)]
pub struct EvalArgs {
    pub policy: PolicySpec,
    pub tasks: PathBuf,
    pub report: PathBuf,
    /// At most this many tasks (the first of the store); `None`: all.
    pub episodes: Option<usize>,
    /// The first N tasks of every family × difficulty cell, in store order; `None`: no
    /// balancing. Exclusive with `episodes`.
    pub per_cell: Option<usize>,
    /// Only these families (`--family`); empty: all. Applied before `episodes`/`per_cell`.
    pub families: Vec<Family>,
    /// Only these difficulties (`--difficulty`); empty: all.
    pub difficulties: Vec<Difficulty>,
    pub threads: usize,
    /// The model config of a checkpoint (preset or TOML).
    pub config: String,
    /// Episodes per batched forward pass (checkpoints).
    pub batch: usize,
    pub seed: u64,
    /// Where to write episode strips (default: beside the report).
    pub strips: Option<PathBuf>,
    /// Strips per outcome (successes, failures).
    pub strips_per_outcome: usize,
    pub device: String,
    /// Sample actions (seeded Gumbel-max, as `edge-run --seed`) instead of greedy decoding;
    /// exported models only.
    pub sample: Option<u64>,
    /// Sampling temperature (with `sample`): `softmax(logp / T)`; 1.0 is the policy as
    /// trained.
    pub temperature: f32,
    /// The buttons head's own temperature with `sample` (0: argmax); `None`: `temperature`.
    pub buttons_temperature: Option<f32>,
    /// Execution provider of an exported model (`--ep`).
    pub provider: runtime::policy::Provider,
    /// Whose goal each episode is shown (`--goal`): the ablation that asks whether the policy
    /// uses its goal at all.
    pub goal: GoalSource,
    /// Classifier-free guidance scale k (`--cfg-scale`, exported models): `(1 + k)·cond −
    /// k·uncond` on the log-probabilities, as `edge-run --cfg-scale`; `None`: none.
    pub cfg_scale: Option<f32>,
    pub quiet: bool,
}

/// Which goal an episode's policy is shown (`--goal`). The tasks, their envs, their success
/// rule and (for sampling) their seeds stay the episode's own; only what the policy is told
/// to look for changes, so a report under `other` pairs task by task with one under `own`
/// (`rocket-train compare`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum GoalSource {
    /// The task's own goal view and mask.
    #[default]
    Own,
    /// The goal view and mask of the task half the selection away (another scene, another
    /// target): the policy is told nothing about its own target.
    Other,
    /// The task's own goal view with an empty mask: the scene, but not which object.
    Unmasked,
}

impl GoalSource {
    /// The index of the task whose goal view episode `i` of `n` is shown.
    pub fn goal_index(self, i: usize, n: usize) -> usize {
        match self {
            GoalSource::Other => (i + n / 2) % n,
            GoalSource::Own | GoalSource::Unmasked => i,
        }
    }

    /// The goal `tasks[i]`'s policy is shown, rendered at `size`.
    fn render(
        self,
        goals: &mut GoalRenderer,
        tasks: &[Task],
        i: usize,
        size: usize,
    ) -> Result<rocket_tasks::GoalView> {
        let from = &tasks[self.goal_index(i, tasks.len())];
        let mut g = goals
            .goal(from, size, size)
            .with_context(|| format!("rendering the goal view of task {}", from.id))?;
        if self == GoalSource::Unmasked {
            g.mask.fill(0);
        }
        Ok(g)
    }

    fn describe(self) -> &'static str {
        match self {
            GoalSource::Own => "own",
            GoalSource::Other => {
                "other: the goal view and mask of the task half the selection away"
            }
            GoalSource::Unmasked => "unmasked: the task's own goal view, an empty mask",
        }
    }
}

/// One finished episode.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub index: usize,
    pub success: bool,
    /// The approach rule held at some step (`TaskStep::reached`): the agent got to the target.
    pub reached: bool,
    pub steps: u32,
    /// What the agent saw of the target on the way.
    pub sight: Sight,
    /// Thumbnails for a strip (every `STRIP_EVERY`-th frame), when kept.
    pub strip: Vec<Vec<u8>>,
}

const STRIP_EVERY: u32 = 25;

/// Privileged, per episode: how much of the target the agent's own frames showed (the id
/// buffer, at the policy's frame size) and how near it got. It splits a failure into "never
/// saw it" (search) and "saw it and did not get there" (recognition, homing).
///
/// In an [`EpisodeLine`] its fields sit flat beside the others; files from before
/// 2026-12-24 lack them and read as the default (0 and `None`).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Sight {
    /// Frames (before each action) with at least one target pixel.
    pub seen_steps: u32,
    /// The first such frame's step.
    pub first_seen: Option<u32>,
    /// The most target pixels in one frame.
    pub max_pixels: u32,
    /// The least eye-to-target-box distance over the episode's frames, blocks.
    pub min_distance: Option<f64>,
    /// Steps on which a walking key (forward, back, left or right) was held and the agent
    /// moved less than [`BLOCKED_MOVE`] blocks horizontally: walking into a trunk, leaves or
    /// a wall (a walk covers about 0.2 a step, and one step from rest still 0.1). `None` in
    /// files from before it was measured (session 25, 2026-12-24).
    pub blocked_steps: Option<u32>,
}

/// The horizontal move, blocks, under which a step with a walking key held counts as
/// blocked ([`Sight::blocked_steps`]).
pub const BLOCKED_MOVE: f64 = 0.03;

impl Sight {
    /// An episode's start: nothing seen, nothing blocked yet.
    fn start() -> Self {
        Sight {
            blocked_steps: Some(0),
            ..Sight::default()
        }
    }

    /// Records the frame the agent acts on at step `t`.
    fn observe(&mut self, env: &TaskEnv, t: u32) {
        let px = env.target_pixels() as u32;
        if px > 0 {
            self.seen_steps += 1;
            self.first_seen.get_or_insert(t);
        }
        self.max_pixels = self.max_pixels.max(px);
        if let Some(d) = env.target_distance() {
            self.min_distance = Some(self.min_distance.map_or(d, |m| m.min(d)));
        }
    }

    /// Records step `a`, which took the agent's feet from `before` to `after`.
    fn moved(&mut self, a: &Action, before: [f64; 3], after: [f64; 3]) {
        let walking = a.forward || a.back || a.left || a.right;
        let d = (after[0] - before[0]).hypot(after[2] - before[2]);
        let n = self.blocked_steps.get_or_insert(0);
        if walking && d < BLOCKED_MOVE {
            *n += 1;
        }
    }
}

/// Frame size the env renders at for `policy` (the model's input size; 64 otherwise).
fn frame_size(args: &EvalArgs) -> Result<usize> {
    Ok(match &args.policy {
        PolicySpec::Onnx(dir) => export::package::Manifest::load(dir)?.1.image_size(),
        PolicySpec::Checkpoint(_) => ModelConfig::preset_or_file(&args.config)?.image_size(),
        _ => 64,
    })
}

fn random_action(rng: &mut Xoshiro256StarStar) -> Action {
    let a = AgentAction {
        buttons: rng.below(BUTTON_CLASSES as u64) as u16,
        camera: rng.below(CAMERA_CLASSES as u64) as u8,
    };
    from_env(&agent_to_env(&a))
}

/// A policy that acts one step at a time on its own episode (one per worker thread).
trait StepPolicy {
    /// A new episode of `task` starts (the env is reset); `goal` is the goal it is shown
    /// ([`GoalSource`]), rendered at the frame size, when [`wants_goal`](Self::wants_goal).
    fn begin(
        &mut self,
        env: &mut TaskEnv,
        task: &Task,
        goal: Option<&rocket_tasks::GoalView>,
    ) -> Result<()>;
    /// Whether [`begin`](Self::begin) reads its goal (the expert and random do not, so no
    /// goal view is rendered for them).
    fn wants_goal(&self) -> bool {
        false
    }
    fn act(&mut self, env: &mut TaskEnv) -> Result<Action>;
}

struct ExpertPolicy(Expert);

impl StepPolicy for ExpertPolicy {
    fn begin(
        &mut self,
        _: &mut TaskEnv,
        _: &Task,
        _: Option<&rocket_tasks::GoalView>,
    ) -> Result<()> {
        self.0.reset();
        Ok(())
    }
    fn act(&mut self, env: &mut TaskEnv) -> Result<Action> {
        Ok(self.0.act(env).executed)
    }
}

/// The seed of `task`'s episode under the run's seed (`--seed` for random, `--sample` for an
/// exported model): a function of the two alone, so an episode's actions do not depend on
/// which worker thread runs it, on the thread count, or on which other tasks are selected
/// (`--per-cell 120` and `--per-cell 240` play their shared tasks alike).
pub fn episode_seed(seed: u64, task: &Task) -> u64 {
    Xoshiro256StarStar::new(seed ^ task.id.wrapping_mul(0x9E37_79B9_7F4A_7C15)).next_u64()
}

/// A uniformly random action every step, its stream reseeded per episode ([`episode_seed`]).
struct RandomPolicy {
    seed: u64,
    rng: Xoshiro256StarStar,
}

impl RandomPolicy {
    fn new(seed: u64) -> Self {
        // Replaced at every episode's start.
        let rng = Xoshiro256StarStar::new(seed);
        RandomPolicy { seed, rng }
    }
}

impl StepPolicy for RandomPolicy {
    fn begin(
        &mut self,
        _: &mut TaskEnv,
        task: &Task,
        _: Option<&rocket_tasks::GoalView>,
    ) -> Result<()> {
        self.rng = Xoshiro256StarStar::new(episode_seed(self.seed, task));
        Ok(())
    }
    fn act(&mut self, _: &mut TaskEnv) -> Result<Action> {
        Ok(random_action(&mut self.rng))
    }
}

/// Seeded sampling for an exported model: `--sample` seed and the two heads' temperatures.
#[derive(Clone, Copy, Debug)]
struct Sampling {
    seed: u64,
    buttons: f32,
    camera: f32,
}

/// The deployed artefact: `EdgeModel` graphs, greedy or seeded sampled decoding, the previous
/// action fed back, as `edge-run` does ([`EdgePolicy`]).
struct OnnxPolicy<'m> {
    driver: EdgePolicy<'m>,
    /// `None`: greedy. Otherwise the sampler is reseeded per episode ([`episode_seed`]).
    sampling: Option<Sampling>,
}

impl<'m> OnnxPolicy<'m> {
    fn new(model: &'m EdgeModel, sampling: Option<Sampling>, cfg: Option<f32>) -> Result<Self> {
        Ok(OnnxPolicy {
            driver: EdgePolicy::new(model, None)?.with_guidance(cfg)?,
            sampling,
        })
    }
}

impl StepPolicy for OnnxPolicy<'_> {
    fn wants_goal(&self) -> bool {
        true
    }
    fn begin(
        &mut self,
        _: &mut TaskEnv,
        task: &Task,
        g: Option<&rocket_tasks::GoalView>,
    ) -> Result<()> {
        let g = g.context("an exported policy begins an episode with its goal")?;
        if let Some(s) = self.sampling {
            self.driver
                .set_sampler(Some(vpt::Sampler::with_head_temperatures(
                    episode_seed(s.seed, task),
                    s.buttons,
                    s.camera,
                )));
        }
        self.driver.begin(&g.rgb, &g.mask, task.obj_id)?;
        Ok(())
    }
    fn act(&mut self, env: &mut TaskEnv) -> Result<Action> {
        Ok(from_env(&self.driver.act(env.obs().rgb)?))
    }
}

/// Runs `tasks[i]` for every `i` the shared counter hands out, with `policy`.
#[allow(clippy::too_many_arguments)]
fn run_stepwise(
    tasks: &[Task],
    size: usize,
    goal: GoalSource,
    next: &AtomicUsize,
    keep_strip: &dyn Fn(usize) -> bool,
    policy: &mut dyn StepPolicy,
    out: &Mutex<Vec<Outcome>>,
    bar: &ProgressBar,
) -> Result<()> {
    let mut env = TaskEnv::new(ObsConfig {
        width: size,
        height: size,
        ids: true,
    });
    let mut goals = GoalRenderer::new();
    loop {
        let i = next.fetch_add(1, Ordering::Relaxed);
        if i >= tasks.len() {
            return Ok(());
        }
        env.reset(&tasks[i])
            .with_context(|| format!("task {}", tasks[i].id))?;
        let g = if policy.wants_goal() {
            Some(goal.render(&mut goals, tasks, i, size)?)
        } else {
            None
        };
        policy.begin(&mut env, &tasks[i], g.as_ref())?;
        let keep = keep_strip(i);
        let mut strip = Vec::new();
        let (mut t, mut success, mut reached) = (0u32, false, false);
        let mut sight = Sight::start();
        while !env.done() {
            sight.observe(&env, t);
            if keep && t % STRIP_EVERY == 0 {
                strip.push(env.obs().rgb.to_vec());
            }
            let a = policy.act(&mut env)?;
            let before = env.env().player.body.pos;
            let s = env.step(&a).1;
            sight.moved(&a, before, env.env().player.body.pos);
            success |= s.success;
            reached |= s.reached;
            t += 1;
        }
        out.lock().expect("results").push(Outcome {
            index: i,
            success,
            reached,
            steps: t,
            sight,
            strip,
        });
        bar.inc(1);
    }
}

/// What every eval worker shares: the tasks, their frame size and goal source, which
/// episodes keep strips, where outcomes go, the progress bar.
struct Workers<'r> {
    threads: usize,
    tasks: &'r [Task],
    size: usize,
    goal: GoalSource,
    keep: &'r (dyn Fn(usize) -> bool + Sync),
    results: &'r Mutex<Vec<Outcome>>,
    bar: &'r ProgressBar,
}

impl Workers<'_> {
    /// `threads` workers, each with the policy `make(worker)` builds, over the shared task
    /// counter.
    fn run<'a>(
        &self,
        make: &(dyn Fn(usize) -> Result<Box<dyn StepPolicy + 'a>> + Sync),
    ) -> Result<()> {
        let next = AtomicUsize::new(0);
        std::thread::scope(|sc| -> Result<()> {
            let hs: Vec<_> = (0..self.threads)
                .map(|w| {
                    let next = &next;
                    sc.spawn(move || -> Result<()> {
                        let mut policy = make(w)?;
                        run_stepwise(
                            self.tasks,
                            self.size,
                            self.goal,
                            next,
                            self.keep,
                            policy.as_mut(),
                            self.results,
                            self.bar,
                        )
                    })
                })
                .collect();
            for h in hs {
                h.join().expect("eval worker")?;
            }
            Ok(())
        })
    }
}

/// Greedy checkpoint evaluation, `batch` episodes per forward pass on one thread.
#[allow(clippy::too_many_arguments)]
fn run_checkpoint(
    tasks: &[Task],
    goal: GoalSource,
    cfg: &ModelConfig,
    weights: &Path,
    batch: usize,
    device: Device,
    keep_strip: &dyn Fn(usize) -> bool,
    bar: &ProgressBar,
) -> Result<Vec<Outcome>> {
    let mut vs = nn::VarStore::new(device);
    let model = Rocket2::new(&vs, cfg);
    let sd = checkpoint::StateDict::read(weights)?;
    checkpoint::load_into(&mut vs, &sd)?;
    let _g = tch::no_grad_guard();
    let s = cfg.image_size();
    let b = batch.min(tasks.len()).max(1);
    let mut envs: Vec<TaskEnv> = (0..b)
        .map(|_| {
            TaskEnv::new(ObsConfig {
                width: s,
                height: s,
                ids: true,
            })
        })
        .collect();
    let mut goals = GoalRenderer::new();
    let mut slot_task: Vec<Option<usize>> = vec![None; b];
    let mut slot_t = vec![0u32; b];
    let mut slot_success = vec![false; b];
    let mut slot_reached = vec![false; b];
    let mut slot_sight = vec![Sight::start(); b];
    let mut slot_strip: Vec<Vec<Vec<u8>>> = vec![Vec::new(); b];
    let mut prev: Vec<vpt::EnvAction> = vec![vpt::EnvAction::noop(); b];
    let mut state = PolicyState::initial(cfg, b, device);
    let h = cfg.hiddim() as i64;
    let np = cfg.num_patches() as i64;
    let cross = Tensor::zeros([b as i64, np, h], (Kind::Float, device));
    let mut next = 0usize;
    let mut out = Vec::new();
    loop {
        // Fill free slots with the next tasks; their memory and goal tokens start afresh.
        let mut reset = vec![false; b];
        for k in 0..b {
            if slot_task[k].is_none() && next < tasks.len() {
                let task = &tasks[next];
                envs[k]
                    .reset(task)
                    .with_context(|| format!("task {}", task.id))?;
                let g = goal.render(&mut goals, tasks, next, s)?;
                let gi = Tensor::from_slice(&g.rgb)
                    .view([1, s as i64, s as i64, 3])
                    .to_device(device);
                let gm = Tensor::from_slice(&g.mask)
                    .view([1, s as i64, s as i64])
                    .to_device(device);
                let c = model.encode_goal(&gi, &gm);
                cross.narrow(0, k as i64, 1).copy_(&c);
                slot_task[k] = Some(next);
                slot_t[k] = 0;
                slot_success[k] = false;
                slot_reached[k] = false;
                slot_sight[k] = Sight::start();
                slot_strip[k].clear();
                prev[k] = vpt::EnvAction::noop();
                reset[k] = true;
                next += 1;
            }
        }
        if slot_task.iter().all(Option::is_none) {
            return Ok(out);
        }
        state.reset_where(&reset);
        let mut frames = Vec::with_capacity(b * s * s * 3);
        let mut obj = Vec::with_capacity(b);
        let mut pb = Vec::with_capacity(b * 19);
        let mut pc = Vec::with_capacity(b * 2);
        for k in 0..b {
            frames.extend_from_slice(envs[k].obs().rgb);
            obj.push(slot_task[k].map_or(-1, |i| tasks[i].obj_id));
            pb.extend_from_slice(&prev[k].binary_values());
            pc.extend_from_slice(&prev[k].camera);
        }
        let bi = b as i64;
        let si = s as i64;
        let image = Tensor::from_slice(&frames)
            .view([bi, 1, si, si, 3])
            .to_device(device);
        let obj_id = Tensor::from_slice(&obj).view([bi, 1]).to_device(device);
        let prev_buttons = Tensor::from_slice(&pb).view([bi, 1, 19]).to_device(device);
        let prev_camera = Tensor::from_slice(&pc).view([bi, 1, 2]).to_device(device);
        let o = model.forward(
            &PolicyInput {
                image: &image,
                obj_id: &obj_id,
                prev_buttons: &prev_buttons,
                prev_camera: &prev_camera,
            },
            &cross,
            &mut state,
        );
        let bl: Vec<f32> = Vec::try_from(
            o.buttons_logp
                .to_kind(Kind::Float)
                .reshape([-1])
                .to_device(Device::Cpu),
        )?;
        let cl: Vec<f32> = Vec::try_from(
            o.camera_logp
                .to_kind(Kind::Float)
                .reshape([-1])
                .to_device(Device::Cpu),
        )?;
        for k in 0..b {
            let Some(i) = slot_task[k] else { continue };
            let a = vpt::greedy(
                &bl[k * BUTTON_CLASSES..(k + 1) * BUTTON_CLASSES],
                &cl[k * CAMERA_CLASSES..(k + 1) * CAMERA_CLASSES],
            );
            let env_a = agent_to_env(&a);
            slot_sight[k].observe(&envs[k], slot_t[k]);
            if keep_strip(i) && slot_t[k] % STRIP_EVERY == 0 {
                slot_strip[k].push(envs[k].obs().rgb.to_vec());
            }
            let a = from_env(&env_a);
            let before = envs[k].env().player.body.pos;
            let s = envs[k].step(&a).1;
            slot_sight[k].moved(&a, before, envs[k].env().player.body.pos);
            slot_success[k] |= s.success;
            slot_reached[k] |= s.reached;
            slot_t[k] += 1;
            prev[k] = env_a;
            if envs[k].done() {
                out.push(Outcome {
                    index: i,
                    success: slot_success[k],
                    reached: slot_reached[k],
                    steps: slot_t[k],
                    sight: slot_sight[k],
                    strip: std::mem::take(&mut slot_strip[k]),
                });
                slot_task[k] = None;
                bar.inc(1);
            }
        }
    }
}

/// The tasks of the named families and difficulties (an empty list names them all), in store
/// order.
pub fn select(tasks: Vec<Task>, families: &[Family], difficulties: &[Difficulty]) -> Vec<Task> {
    tasks
        .into_iter()
        .filter(|t| families.is_empty() || families.contains(&t.family))
        .filter(|t| difficulties.is_empty() || difficulties.contains(&t.difficulty))
        .collect()
}

/// The first `n` tasks of every family × difficulty cell in store order; an error naming the
/// first cell with fewer. Only the cells of `families` × `difficulties` are required (an empty
/// list: all), so it composes with [`select`].
pub fn balanced(
    tasks: Vec<Task>,
    n: usize,
    families: &[Family],
    difficulties: &[Difficulty],
) -> Result<Vec<Task>> {
    if n == 0 {
        bail!("expected at least 1 task per cell");
    }
    let mut count = std::collections::BTreeMap::<(&str, &str), usize>::new();
    let mut keep = Vec::new();
    for t in tasks {
        let c = count
            .entry((t.family.name(), t.difficulty.name()))
            .or_default();
        if *c < n {
            *c += 1;
            keep.push(t);
        }
    }
    let families = if families.is_empty() {
        &Family::ALL[..]
    } else {
        families
    };
    let difficulties = if difficulties.is_empty() {
        &Difficulty::ALL[..]
    } else {
        difficulties
    };
    for &f in families {
        for &d in difficulties {
            let have = count.get(&(f.name(), d.name())).copied().unwrap_or(0);
            if have < n {
                bail!(
                    "the store has {have} {}/{} tasks, fewer than {n}",
                    f.name(),
                    d.name()
                );
            }
        }
    }
    Ok(keep)
}

/// `a,b,c`, or `all` for none.
fn names<'a>(it: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<&str> = it.collect();
    if v.is_empty() {
        "all".into()
    } else {
        v.join(",")
    }
}

/// The report's `run`: what produced its figures, as strings.
pub fn run_description(args: &EvalArgs, episodes: usize) -> BTreeMap<String, String> {
    let (policy, decoding) = match &args.policy {
        PolicySpec::Expert => ("expert".to_string(), "the scripted expert".to_string()),
        PolicySpec::Random => ("random".into(), format!("uniform, seed {}", args.seed)),
        PolicySpec::Checkpoint(w) => (
            format!(
                "checkpoint {} (config {}, device {})",
                w.display(),
                args.config,
                args.device
            ),
            "greedy".into(),
        ),
        PolicySpec::Onnx(d) => (
            format!("exported {} (provider {})", d.display(), args.provider),
            match args.sample {
                Some(seed) => match args.buttons_temperature {
                    None => format!("sampled, seed {seed}, temperature {}", args.temperature),
                    Some(0.0) => format!(
                        "sampled, seed {seed}, buttons greedy, camera temperature {}",
                        args.temperature
                    ),
                    Some(b) => format!(
                        "sampled, seed {seed}, buttons temperature {b}, camera temperature {}",
                        args.temperature
                    ),
                },
                None => "greedy".into(),
            },
        ),
    };
    let mut selection = format!(
        "family {} × difficulty {}",
        names(args.families.iter().map(|f| f.name())),
        names(args.difficulties.iter().map(|d| d.name()))
    );
    if let Some(n) = args.episodes {
        selection.push_str(&format!(", the first {n} tasks"));
    }
    if let Some(n) = args.per_cell {
        selection.push_str(&format!(", the first {n} of each cell"));
    }
    BTreeMap::from([
        ("policy".to_string(), policy),
        ("decoding".to_string(), decoding),
        ("tasks".to_string(), args.tasks.display().to_string()),
        ("selection".to_string(), selection),
        ("episodes".to_string(), episodes.to_string()),
        ("threads".to_string(), args.threads.to_string()),
        ("goal".to_string(), args.goal.describe().to_string()),
        (
            "guidance".to_string(),
            match args.cfg_scale {
                Some(k) => format!("classifier-free, scale {k}"),
                None => "none".to_string(),
            },
        ),
        (
            "rocket-train".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
    ])
}

/// `rocket-train eval`.
pub fn eval(args: &EvalArgs) -> Result<SuccessReport> {
    if !vpt::Sampler::valid_temperature(args.temperature) {
        bail!(
            "--temperature {}: expected a finite number above 0",
            args.temperature
        );
    }
    if args.temperature != 1.0 && args.sample.is_none() {
        bail!(
            "--temperature {}: only sampling has a temperature (add --sample SEED)",
            args.temperature
        );
    }
    if let Some(t) = args.buttons_temperature {
        if !vpt::Sampler::valid_buttons_temperature(t) {
            bail!("--buttons-temperature {t}: expected a finite number of at least 0 (0: greedy buttons)");
        }
        if args.sample.is_none() {
            bail!("--buttons-temperature {t}: only sampling has a temperature (add --sample SEED)");
        }
    }
    if let Some(k) = args.cfg_scale {
        if !k.is_finite() {
            bail!("--cfg-scale {k}: expected a finite guidance scale");
        }
        if !matches!(args.policy, PolicySpec::Onnx(_)) {
            bail!("--cfg-scale {k}: guidance runs on an exported model (evaluate the export)");
        }
    }
    if args.goal != GoalSource::Own
        && matches!(args.policy, PolicySpec::Expert | PolicySpec::Random)
    {
        bail!(
            "--goal {}: only a learned policy reads a goal (the expert and random do not)",
            clap::ValueEnum::to_possible_value(&args.goal)
                .expect("every GoalSource has a name")
                .get_name()
        );
    }
    let store = TaskStore::open(&args.tasks)?;
    let mut tasks = select(store.tasks.clone(), &args.families, &args.difficulties);
    if tasks.is_empty() && (!args.families.is_empty() || !args.difficulties.is_empty()) {
        bail!(
            "{}: no task of the store is in --family {} × --difficulty {}",
            args.tasks.display(),
            names(args.families.iter().map(|f| f.name())),
            names(args.difficulties.iter().map(|d| d.name()))
        );
    }
    if let Some(n) = args.episodes {
        if n == 0 {
            bail!("--episodes must be at least 1");
        }
        tasks.truncate(n);
    }
    if let Some(n) = args.per_cell {
        tasks = balanced(tasks, n, &args.families, &args.difficulties)
            .with_context(|| format!("{}: --per-cell {n}", args.tasks.display()))?;
    }
    if tasks.is_empty() {
        bail!("{}: the store has no tasks", args.tasks.display());
    }
    if args.goal == GoalSource::Other && tasks.len() < 2 {
        bail!(
            "--goal other: shows each episode another task's goal, so it needs at least 2 \
             selected tasks (got {})",
            tasks.len()
        );
    }
    if args.threads == 0 {
        bail!("--threads must be at least 1");
    }
    let size = frame_size(args)?;
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(tasks.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} eval [{bar:40}] {pos}/{len} episodes  {per_sec}  eta {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    // Strips for the first few of each family, success or not; chosen again below.
    let keep = |i: usize| i < 200;
    let results = Mutex::new(Vec::new());
    let workers = Workers {
        threads: args.threads,
        tasks: &tasks,
        size,
        goal: args.goal,
        keep: &keep,
        results: &results,
        bar: &bar,
    };
    match &args.policy {
        PolicySpec::Expert => {
            workers.run(&|_| Ok(Box::new(ExpertPolicy(Expert::new(ExpertConfig::default())))))?
        }
        PolicySpec::Random => workers.run(&|_| Ok(Box::new(RandomPolicy::new(args.seed))))?,
        PolicySpec::Onnx(dir) => {
            let model = EdgeModel::load_on(dir, 1, args.provider)
                .with_context(|| format!("loading the exported model from {}", dir.display()))?;
            let model = &model;
            let sampling = args.sample.map(|seed| Sampling {
                seed,
                buttons: args.buttons_temperature.unwrap_or(args.temperature),
                camera: args.temperature,
            });
            workers.run(&|_| Ok(Box::new(OnnxPolicy::new(model, sampling, args.cfg_scale)?)))?
        }
        PolicySpec::Checkpoint(_) if args.sample.is_some() => {
            bail!("--sample: only exported models (and edge-run) sample; evaluate the export")
        }
        PolicySpec::Checkpoint(w) => {
            let cfg = ModelConfig::preset_or_file(&args.config)?;
            let device = crate::il::parse_device(&args.device)?;
            let r = run_checkpoint(&tasks, args.goal, &cfg, w, args.batch, device, &keep, &bar)?;
            results.lock().expect("results").extend(r);
        }
    }
    bar.finish_and_clear();
    let mut results = results.into_inner().expect("results");
    results.sort_by_key(|o| o.index);
    let mut tally = Tally::default();
    for o in &results {
        let t = &tasks[o.index];
        tally.add(
            t.family,
            t.difficulty,
            o.success,
            o.reached,
            o.steps,
            Some(o.sight.seen_steps > 0),
        );
    }
    let mut report = tally.report();
    report.run = run_description(args, tasks.len());
    if let Some(parent) = args.report.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    report
        .write(&args.report)
        .with_context(|| format!("writing {}", args.report.display()))?;
    let lines = episodes_path(&args.report);
    write_episodes(&lines, &tasks, &results)
        .with_context(|| format!("writing {}", lines.display()))?;
    let strips = args
        .strips
        .clone()
        .unwrap_or_else(|| args.report.with_extension("strips"));
    write_strips(&strips, &tasks, &results, size, args.strips_per_outcome)?;
    Ok(report)
}

/// One line of a report's per-episode file (`REPORT.episodes.jsonl`): the task it ran and how
/// it ended, so two policies evaluated on the same tasks can be compared task by task
/// (`rocket-train compare`) and failures grouped by what the task holds.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeLine {
    pub task_id: u64,
    pub family: String,
    pub difficulty: String,
    pub biome: String,
    pub goal_view: rocket_tasks::task::ViewKind,
    /// The goal mask's pixels at the synthesizer's 640×360.
    pub goal_pixels: u32,
    /// Horizontal start-to-target distance, blocks.
    pub distance: f64,
    pub time_limit: u32,
    pub success: bool,
    pub reached: bool,
    pub steps: u32,
    /// What the agent saw of the target ([`Sight`]).
    #[serde(flatten)]
    pub sight: Sight,
}

/// Where the per-episode lines of the report at `report` go: `X.json` → `X.episodes.jsonl`.
pub fn episodes_path(report: &Path) -> PathBuf {
    report.with_extension("episodes.jsonl")
}

/// Writes one [`EpisodeLine`] per result, in store order, to a temporary name, then renames it
/// into place.
fn write_episodes(path: &Path, tasks: &[Task], results: &[Outcome]) -> Result<()> {
    let mut text = String::new();
    for o in results {
        let t = &tasks[o.index];
        let line = EpisodeLine {
            task_id: t.id,
            family: t.family.name().into(),
            difficulty: t.difficulty.name().into(),
            biome: rocket_tasks::names::biome_name(t.biome).into(),
            goal_view: t.goal.view,
            goal_pixels: t.goal.pixels,
            distance: t.distance,
            time_limit: t.time_limit,
            success: o.success,
            reached: o.reached,
            steps: o.steps,
            sight: o.sight,
        };
        text.push_str(&serde_json::to_string(&line)?);
        text.push('\n');
    }
    crate::il::write_atomic(path, text.as_bytes())
}

/// Reads a per-episode file, naming the file and line of anything that is not an
/// [`EpisodeLine`].
pub fn read_episodes(path: &Path) -> Result<Vec<EpisodeLine>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).with_context(|| {
                format!(
                    "{} line {}: expected an episode record (task_id, family, difficulty, \
                     success, …)",
                    path.display(),
                    i + 1
                )
            })
        })
        .collect()
}

/// Contact sheets of a sample of successes and failures: the goal view with its mask, then
/// every `STRIP_EVERY`-th frame, one row per episode.
fn write_strips(
    dir: &Path,
    tasks: &[Task],
    results: &[Outcome],
    size: usize,
    per: usize,
) -> Result<()> {
    if per == 0 {
        return Ok(());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut goals = GoalRenderer::new();
    for (name, want) in [("successes", true), ("failures", false)] {
        let rows: Vec<&Outcome> = results
            .iter()
            .filter(|o| o.success == want && !o.strip.is_empty())
            .take(per)
            .collect();
        if rows.is_empty() {
            continue;
        }
        let cols = rows.iter().map(|o| o.strip.len()).max().unwrap_or(1) + 1;
        let (cell, label) = (size as u32 + 4, 14u32);
        let mut img = image::RgbImage::from_pixel(
            cols as u32 * cell,
            rows.len() as u32 * (cell + label),
            image::Rgb([30, 30, 30]),
        );
        for (r, o) in rows.iter().enumerate() {
            let task = &tasks[o.index];
            let y0 = r as u32 * (cell + label);
            let text = format!(
                "TASK {} {} {} {} STEPS",
                task.id,
                task.family.name(),
                task.difficulty.name(),
                o.steps
            );
            rocket_tasks::font::draw_text(&mut img, 2, y0 as i64 + 3, &text, 1, [255, 255, 255]);
            let g = goals.goal(task, size, size)?;
            let mut frames = vec![g.rgb.clone()];
            // The goal view with its mask tinted.
            for (p, &m) in frames[0].chunks_exact_mut(3).zip(&g.mask) {
                if m > 0 {
                    p[0] = p[0] / 2 + 127;
                }
            }
            frames.extend(o.strip.iter().cloned());
            for (c, f) in frames.iter().enumerate() {
                rocket_tasks::gallery::blit_frame(
                    &mut img,
                    f,
                    size,
                    c as u32 * cell + 2,
                    y0 + label + 2,
                );
            }
        }
        let path = dir.join(format!("{name}.png"));
        let tmp = path.with_extension("png.tmp");
        img.save_with_format(&tmp, image::ImageFormat::Png)
            .with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, &path)
            .with_context(|| format!("renaming into {}", path.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balanced_keeps_the_first_n_of_every_cell_in_store_order() {
        let cfg = rocket_tasks::SynthConfig {
            seed: 3,
            ..Default::default()
        };
        let (one, _) = rocket_tasks::synthesize(&cfg, 1, 1, &()).unwrap();
        // Cell (f, d) gets f + d + 2 tasks, interleaved; ids record the store order.
        let mut tasks = Vec::new();
        for round in 0..8 {
            for (fi, f) in Family::ALL.iter().enumerate() {
                for (di, d) in Difficulty::ALL.iter().enumerate() {
                    if round < fi + di + 2 {
                        let mut t = one[0].clone();
                        (t.family, t.difficulty, t.id) = (*f, *d, tasks.len() as u64);
                        tasks.push(t);
                    }
                }
            }
        }
        let kept = balanced(tasks.clone(), 2, &[], &[]).unwrap();
        assert_eq!(kept.len(), 2 * 15);
        assert!(
            kept.windows(2).all(|w| w[0].id < w[1].id),
            "store order kept"
        );
        for f in Family::ALL {
            for d in Difficulty::ALL {
                let ids: Vec<u64> = kept
                    .iter()
                    .filter(|t| t.family == f && t.difficulty == d)
                    .map(|t| t.id)
                    .collect();
                let first: Vec<u64> = tasks
                    .iter()
                    .filter(|t| t.family == f && t.difficulty == d)
                    .take(2)
                    .map(|t| t.id)
                    .collect();
                assert_eq!(ids, first, "{}/{}", f.name(), d.name());
            }
        }
        // approach/easy has only 2: asking for 3 names that cell.
        let e = balanced(tasks.clone(), 3, &[], &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("2 approach/easy tasks, fewer than 3"), "{e}");

        // --family / --difficulty: only the named cells, in store order, and only those are
        // required of --per-cell (approach/easy's 2 no longer matter).
        let fam = [Family::Archery, Family::Interact];
        let dif = [Difficulty::Hard];
        let sel = select(tasks.clone(), &fam, &dif);
        assert!(!sel.is_empty());
        assert!(sel
            .iter()
            .all(|t| fam.contains(&t.family) && t.difficulty == Difficulty::Hard));
        let want = tasks
            .iter()
            .filter(|t| fam.contains(&t.family) && t.difficulty == Difficulty::Hard)
            .count();
        assert_eq!(sel.len(), want);
        assert!(
            sel.windows(2).all(|w| w[0].id < w[1].id),
            "store order kept"
        );
        let kept = balanced(sel, 3, &fam, &dif).unwrap();
        assert_eq!(kept.len(), 6);
        // Without the filter a per-cell balance of the selection names a missing cell.
        let sel = select(tasks.clone(), &[Family::Approach], &[]);
        assert_eq!(
            sel.len(),
            tasks
                .iter()
                .filter(|t| t.family == Family::Approach)
                .count()
        );
        let e = balanced(sel, 3, &[], &[]).unwrap_err().to_string();
        assert!(e.contains("fewer than 3"), "{e}");
    }

    /// Runs every task with the policies `make` builds on `threads` workers, every strip kept
    /// (with 60-step episodes, frames at steps 0, 25 and 50: the later two show where the
    /// actions took the agent); episodes by task id.
    fn run_all<'a>(
        threads: usize,
        tasks: &[Task],
        size: usize,
        make: &(dyn Fn(usize) -> Result<Box<dyn StepPolicy + 'a>> + Sync),
    ) -> BTreeMap<u64, (u32, Vec<Vec<u8>>)> {
        let results = Mutex::new(Vec::new());
        Workers {
            threads,
            tasks,
            size,
            goal: GoalSource::Own,
            keep: &|_| true,
            results: &results,
            bar: &ProgressBar::hidden(),
        }
        .run(make)
        .unwrap();
        let r = results.into_inner().unwrap();
        assert_eq!(r.len(), tasks.len());
        r.into_iter()
            .map(|o| (tasks[o.index].id, (o.steps, o.strip)))
            .collect()
    }

    /// Three easy 60-step tasks (seed 4).
    fn three_easy_tasks() -> Vec<Task> {
        let config = rocket_tasks::SynthConfig {
            seed: 4,
            difficulties: vec![Difficulty::Easy],
            time_limit: 60,
            ..Default::default()
        };
        rocket_tasks::synthesize(&config, 3, 2, &()).unwrap().0
    }

    /// A randomly initialised `rocket2-tiny`, exported (f32) under `dir` and loaded: the model
    /// and its frame size.
    fn tiny_export(dir: &Path) -> (EdgeModel, usize) {
        let cfg = ModelConfig::preset("rocket2-tiny").unwrap();
        tch::manual_seed(5);
        let vs = nn::VarStore::new(Device::Cpu);
        let _model = Rocket2::new(&vs, &cfg);
        let ckpt = dir.join("checkpoint.safetensors");
        checkpoint::save(&vs, &ckpt).unwrap();
        let onnx = dir.join("onnx");
        export::package::export_policy(
            &cfg,
            &export::graph::Weights::from_safetensors(&ckpt).unwrap(),
            export::graph::Precision::F32,
            &onnx,
            "test",
        )
        .unwrap();
        (EdgeModel::load(&onnx, 1).unwrap(), cfg.image_size())
    }

    /// `--cfg-scale`: scale 0 plays exactly the unguided episodes (the mix is the conditioned
    /// pass), a scale of 3 plays other ones (the second pass is used).
    #[test]
    fn guidance_at_scale_zero_is_no_guidance_and_a_real_scale_changes_the_episodes() {
        let tasks = three_easy_tasks();
        let dir = tempfile::tempdir().unwrap();
        let (model, size) = tiny_export(dir.path());
        let sampling = Sampling {
            seed: 1,
            buttons: 1.0,
            camera: 1.0,
        };
        let play = |cfg: Option<f32>| {
            run_all(1, &tasks, size, &|_| {
                Ok(Box::new(OnnxPolicy::new(&model, Some(sampling), cfg)?) as Box<dyn StepPolicy>)
            })
        };
        let plain = play(None);
        assert!(play(Some(0.0)) == plain, "scale 0 changed the episodes");
        assert!(
            play(Some(3.0)) != plain,
            "scale 3 played the unguided episodes"
        );
        // A non-finite scale, or guidance on a checkpoint, is refused by name.
        let mut a = sampled_args();
        a.tasks = "/nonexistent/tasks".into();
        a.cfg_scale = Some(f32::NAN);
        let e = format!("{:#}", eval(&a).unwrap_err());
        assert!(e.contains("--cfg-scale NaN") && e.contains("finite"), "{e}");
        (a.cfg_scale, a.policy) = (Some(1.0), PolicySpec::Checkpoint("w.safetensors".into()));
        let e = format!("{:#}", eval(&a).unwrap_err());
        assert!(e.contains("--cfg-scale 1") && e.contains("exported"), "{e}");
    }

    #[test]
    fn sampled_and_random_episodes_do_not_depend_on_threads_or_selection() {
        let tasks = three_easy_tasks();
        let dir = tempfile::tempdir().unwrap();
        let (model, size) = tiny_export(dir.path());
        fn sampled(model: &EdgeModel, seed: u64) -> Result<Box<dyn StepPolicy + '_>> {
            let sampling = Sampling {
                seed,
                buttons: 1.0,
                camera: 1.0,
            };
            Ok(Box::new(OnnxPolicy::new(model, Some(sampling), None)?))
        }
        fn random(seed: u64) -> Result<Box<dyn StepPolicy>> {
            Ok(Box::new(RandomPolicy::new(seed)))
        }
        for (name, one, two, other) in [
            (
                "sampled",
                run_all(1, &tasks, size, &|_| sampled(&model, 1)),
                run_all(2, &tasks, size, &|_| sampled(&model, 1)),
                run_all(2, &tasks, size, &|_| sampled(&model, 2)),
            ),
            (
                "random",
                run_all(1, &tasks, size, &|_| random(1)),
                run_all(2, &tasks, size, &|_| random(1)),
                run_all(2, &tasks, size, &|_| random(2)),
            ),
        ] {
            assert!(one == two, "{name}: 1 and 2 threads played other episodes");
            assert!(
                one != other,
                "{name}: seeds 1 and 2 played the same episodes (is the seed used?)"
            );
            // A task plays alike whichever tasks come before it.
            let tail = match name {
                "sampled" => run_all(2, &tasks[1..], size, &|_| sampled(&model, 1)),
                _ => run_all(2, &tasks[1..], size, &|_| random(1)),
            };
            for (id, ep) in &tail {
                assert!(
                    &one[id] == ep,
                    "{name}: task {id} changed with the selection"
                );
            }
        }
    }

    #[test]
    fn a_step_is_blocked_when_a_walking_key_moves_the_agent_less_than_the_threshold() {
        let mut sight = Sight::default();
        let walk = Action {
            forward: true,
            ..Action::noop()
        };
        let strafe = Action {
            left: true,
            ..Action::noop()
        };
        let still = Action {
            camera: [0.0, 15.0],
            ..Action::noop()
        };
        let o = [3.0, 64.0, 5.0];
        // Pushing into a trunk: a walking key, a hair's move (a fall changes only y).
        sight.moved(&walk, o, [3.01, 63.0, 5.01]);
        sight.moved(&strafe, o, o);
        assert_eq!(sight.blocked_steps, Some(2));
        // A real walk step, and a turn in place with no key, are not blocked.
        sight.moved(&walk, o, [3.15, 64.0, 5.1]);
        sight.moved(&still, o, o);
        assert_eq!(sight.blocked_steps, Some(2));
    }

    /// (task id, goal RGB, goal mask) per episode begun.
    type ShownGoals = std::sync::Arc<Mutex<Vec<(u64, Vec<u8>, Vec<u8>)>>>;

    /// Records the goal each episode was shown, and stands still.
    struct GoalRecorder(ShownGoals);

    impl StepPolicy for GoalRecorder {
        fn wants_goal(&self) -> bool {
            true
        }
        fn begin(
            &mut self,
            _: &mut TaskEnv,
            task: &Task,
            g: Option<&rocket_tasks::GoalView>,
        ) -> Result<()> {
            let g = g.expect("wants_goal: a goal every episode");
            let mut v = self.0.lock().unwrap();
            v.push((task.id, g.rgb.clone(), g.mask.clone()));
            Ok(())
        }
        fn act(&mut self, _: &mut TaskEnv) -> Result<Action> {
            Ok(Action::default())
        }
    }

    /// `--goal`: `own` shows each episode its task's goal, `other` the goal of the task half
    /// the selection away (never its own, a different scene), `unmasked` its own view with an
    /// empty mask; the episodes stay their own tasks.
    #[test]
    fn goal_ablations_show_each_episode_the_goal_they_name() {
        let config = rocket_tasks::SynthConfig {
            seed: 11,
            difficulties: vec![Difficulty::Easy],
            time_limit: 2,
            ..Default::default()
        };
        let (tasks, _) = rocket_tasks::synthesize(&config, 5, 1, &()).unwrap();
        let size = 64;
        let mut r = GoalRenderer::new();
        let own: Vec<rocket_tasks::GoalView> = tasks
            .iter()
            .map(|t| r.goal(t, size, size).unwrap())
            .collect();
        let n = tasks.len();
        // A tiny target may show no pixel at this size; the unmasked check needs masks to clear.
        let masked = own.iter().filter(|g| g.mask.iter().any(|&m| m > 0)).count();
        assert!(
            masked >= 3,
            "only {masked} of {n} goal masks show the target at {size} px"
        );
        for source in [GoalSource::Own, GoalSource::Other, GoalSource::Unmasked] {
            let seen = std::sync::Arc::new(Mutex::new(Vec::new()));
            let results = Mutex::new(Vec::new());
            Workers {
                threads: 2,
                tasks: &tasks,
                size,
                goal: source,
                keep: &|_| false,
                results: &results,
                bar: &ProgressBar::hidden(),
            }
            .run(&|_| Ok(Box::new(GoalRecorder(seen.clone()))))
            .unwrap();
            let mut seen = seen.lock().unwrap().clone();
            seen.sort_by_key(|e| e.0);
            assert_eq!(seen.len(), n, "{source:?}: one goal per episode");
            for (i, (id, rgb, mask)) in seen.iter().enumerate() {
                assert_eq!(*id, tasks[i].id);
                let j = source.goal_index(i, n);
                match source {
                    GoalSource::Own => {
                        assert_eq!((rgb, mask), (&own[i].rgb, &own[i].mask));
                    }
                    GoalSource::Other => {
                        assert_ne!(j, i, "{source:?}: episode {i} shown its own goal");
                        assert_eq!((rgb, mask), (&own[j].rgb, &own[j].mask));
                        assert_ne!(
                            rgb, &own[i].rgb,
                            "task {id}: the other goal is the same view"
                        );
                    }
                    GoalSource::Unmasked => {
                        assert_eq!(rgb, &own[i].rgb);
                        assert!(mask.iter().all(|&m| m == 0), "task {id}: a mask is left");
                    }
                }
            }
        }
        // Refusals name the flag.
        let mut a = sampled_args();
        a.tasks = "/nonexistent/tasks".into();
        (a.policy, a.goal) = (PolicySpec::Expert, GoalSource::Other);
        let e = format!("{:#}", eval(&a).unwrap_err());
        assert!(
            e.contains("--goal other") && e.contains("learned policy"),
            "{e}"
        );
        assert_eq!(
            run_description(&sampled_args(), 1)["goal"],
            "own",
            "the default goal is named in the report"
        );
    }

    fn sampled_args() -> EvalArgs {
        EvalArgs {
            policy: PolicySpec::Onnx("runs/il14/onnx".into()),
            tasks: "tasks-heldout".into(),
            report: "r.json".into(),
            episodes: None,
            per_cell: Some(120),
            families: vec![Family::Approach],
            difficulties: vec![Difficulty::Easy, Difficulty::Hard],
            threads: 2,
            config: "rocket2-tiny".into(),
            batch: 8,
            seed: 7,
            strips: None,
            strips_per_outcome: 3,
            device: "cpu".into(),
            sample: Some(1),
            temperature: 0.5,
            buttons_temperature: None,
            provider: runtime::policy::Provider::Cpu,
            goal: GoalSource::Own,
            cfg_scale: None,
            quiet: true,
        }
    }

    /// A bad `--buttons-temperature`, or one without `--sample`, is refused before any task
    /// is read, naming the flag.
    #[test]
    fn a_bad_buttons_temperature_is_refused_by_name() {
        let mut a = sampled_args();
        a.tasks = "/nonexistent/tasks".into();
        for bad in [-0.5f32, f32::NAN, f32::INFINITY] {
            a.buttons_temperature = Some(bad);
            let e = format!("{:#}", eval(&a).unwrap_err());
            assert!(
                e.contains("--buttons-temperature") && e.contains("at least 0"),
                "{bad}: {e}"
            );
        }
        (a.buttons_temperature, a.sample, a.temperature) = (Some(0.0), None, 1.0);
        let e = format!("{:#}", eval(&a).unwrap_err());
        assert!(
            e.contains("--buttons-temperature 0") && e.contains("add --sample SEED"),
            "{e}"
        );
    }

    #[test]
    fn the_report_names_the_policy_tasks_selection_and_decoding() {
        let mut a = sampled_args();
        let r = run_description(&a, 240);
        assert_eq!(r["policy"], "exported runs/il14/onnx (provider cpu)");
        assert_eq!(r["decoding"], "sampled, seed 1, temperature 0.5");
        assert_eq!(r["tasks"], "tasks-heldout");
        assert_eq!(
            r["selection"],
            "family approach × difficulty easy,hard, the first 120 of each cell"
        );
        assert_eq!(
            (r["episodes"].as_str(), r["threads"].as_str()),
            ("240", "2")
        );
        a.buttons_temperature = Some(0.0);
        assert_eq!(
            run_description(&a, 240)["decoding"],
            "sampled, seed 1, buttons greedy, camera temperature 0.5"
        );
        a.buttons_temperature = Some(0.25);
        assert_eq!(
            run_description(&a, 240)["decoding"],
            "sampled, seed 1, buttons temperature 0.25, camera temperature 0.5"
        );
        a.buttons_temperature = None;
        a.sample = None;
        assert_eq!(run_description(&a, 240)["decoding"], "greedy");
        a.policy = PolicySpec::Random;
        (a.per_cell, a.episodes, a.families) = (None, Some(30), vec![]);
        let r = run_description(&a, 30);
        assert_eq!(r["decoding"], "uniform, seed 7");
        assert_eq!(
            r["selection"],
            "family all × difficulty easy,hard, the first 30 tasks"
        );
    }
}
