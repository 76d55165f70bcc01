//! `rocket-train rl`: PPO post-training on one machine, synchronous for now. Each iteration
//! the rollout collects fragments with the current policy (and the frozen reference run
//! alongside), writes them to the run's fragment store and replay, samples a batch under the
//! staleness and reuse limits, and makes one PPO update. The store sits behind
//! [`FragmentStore`], the boundary the multi-process and networked versions plug into.
//!
//! `RUN/` holds `checkpoint.safetensors` (reference key names: `export` reads it),
//! `optimizer.safetensors`, `rl_state.json` (iteration, KL coefficient, value normaliser,
//! replay, RNG, env steps), `fragments/`, `metrics.jsonl` and `plots/*.png`. `--resume`
//! continues from the last checkpoint (episodes in flight restart).

use super::fragment::{DirStore, Fragment, FragmentKey, FragmentStore};
use super::net::{NetOptions, NetState, NetTrainer, ObjFragStore};
use super::normalize::EwmaNormalizer;
use super::ppo::{Learner, PpoConfig, UpdateStats};
use super::replay::{Replay, ReplayConfig};
use super::replay_forward::GoalBank;
use super::rollout::{EpisodeEnd, Rollout, RolloutConfig, TaskSampler};
use super::worker::{publish, WorkerPool, WorkerSpec};
use crate::checkpoint;
use crate::il::plot::{chart, read_history, Series};
use crate::il::{append_jsonl, truncate_log_after, write_atomic};
use crate::model::Rocket2;
use anyhow::{bail, Context, Result};
use export::model_config::ModelConfig;
use indicatif::{ProgressBar, ProgressStyle};
use rocket_rng::Xoshiro256StarStar;
use rocket_tasks::{Difficulty, Family, TaskStore};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};
use std::time::Instant;
use tch::{nn, Device};

/// A run's configuration (`configs/train/*.toml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RlConfig {
    /// Model preset or TOML path.
    pub model: String,
    pub iterations: u64,
    pub envs: usize,
    pub fragment_len: usize,
    /// Fragments per update (collected fresh each iteration, sampled from the replay).
    pub fragments_per_update: usize,
    pub checkpoint_every: u64,
    pub seed: u64,
    /// Rollout worker processes; 0 steps the envs inside the trainer process.
    #[serde(default)]
    pub workers: usize,
    /// How long a rollout tick waits for envs still resetting or stepping (each on a
    /// thread of its own) before it runs the batch without them; absent: lockstep.
    /// `reset_deadline_ms`, its name before env steps joined the queue, is read too.
    #[serde(default, alias = "reset_deadline_ms")]
    pub batch_deadline_ms: Option<u64>,
    /// Family weights; default uniform.
    #[serde(default)]
    pub families: BTreeMap<String, f64>,
    /// Difficulty weights; default uniform (the paper's mixed curriculum).
    #[serde(default)]
    pub difficulties: BTreeMap<String, f64>,
    #[serde(default)]
    pub ppo: PpoConfig,
    #[serde(default)]
    pub replay: ReplayConfig,
    /// Reward shaping on top of the task's binary outcome; default none (the paper's).
    #[serde(default, skip_serializing_if = "RewardConfig::is_default")]
    pub reward: RewardConfig,
}

/// `[reward]`: optional shaping on top of the task's outcome reward (1 on success).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// A progress reward per block the agent's eye closes on the target's box
    /// ([`rocket_tasks::TaskEnv::target_distance`], privileged): potential-based with
    /// Φ = −progress · distance, so it sums to `progress · (d₀ − d_T)` over an episode and a
    /// loop earns nothing. 0 (the default) turns it off.
    pub progress: f32,
}

impl RewardConfig {
    fn is_default(&self) -> bool {
        *self == RewardConfig::default()
    }
}

impl RlConfig {
    pub fn load(path: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let c: RlConfig = toml::from_str(&text)
            .with_context(|| format!("{}: not an RL config", path.display()))?;
        c.validate().with_context(|| path.display().to_string())?;
        Ok(c)
    }

    pub fn validate(&self) -> Result<()> {
        for (k, v) in [
            ("envs", self.envs),
            ("fragment_len", self.fragment_len),
            ("fragments_per_update", self.fragments_per_update),
        ] {
            if v == 0 {
                bail!("`{k}` must be at least 1");
            }
        }
        if self.checkpoint_every == 0 {
            bail!("`checkpoint_every` must be at least 1");
        }
        if !(self.reward.progress.is_finite() && self.reward.progress >= 0.0) {
            bail!(
                "`reward.progress` must be finite and non-negative (got {})",
                self.reward.progress
            );
        }
        self.family_mix()?;
        self.difficulty_mix()?;
        Ok(())
    }

    pub fn family_mix(&self) -> Result<Vec<(Family, f64)>> {
        if self.families.is_empty() {
            return Ok(Family::ALL.iter().map(|&f| (f, 1.0)).collect());
        }
        self.families
            .iter()
            .map(|(k, &w)| {
                let f = Family::ALL
                    .into_iter()
                    .find(|f| f.name() == k)
                    .with_context(|| {
                        format!(
                            "`families.{k}`: expected one of {}",
                            Family::ALL.map(|f| f.name()).join(", ")
                        )
                    })?;
                Ok((f, w))
            })
            .collect()
    }

    pub fn difficulty_mix(&self) -> Result<Vec<(Difficulty, f64)>> {
        if self.difficulties.is_empty() {
            return Ok(Difficulty::ALL.iter().map(|&d| (d, 1.0)).collect());
        }
        self.difficulties
            .iter()
            .map(|(k, &w)| {
                let d = Difficulty::from_name(k).with_context(|| {
                    format!("`difficulties.{k}`: expected easy, medium or hard")
                })?;
                Ok((d, w))
            })
            .collect()
    }
}

/// What `rl_state.json` holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RlState {
    pub iteration: u64,
    pub kl_coef: f64,
    pub norm: EwmaNormalizer,
    pub replay: Replay,
    pub rng: [u64; 4],
    pub env_steps: u64,
    pub episodes: u64,
    pub config: RlConfig,
}

/// One line of `metrics.jsonl`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct IterationMetrics {
    pub iteration: u64,
    pub env_steps: u64,
    pub env_steps_per_s: f64,
    pub episodes: u64,
    /// Rolling success (last 100 episodes) over all cells, and per `family/difficulty`.
    pub success: f64,
    pub success_cells: BTreeMap<String, f64>,
    pub mean_return: f64,
    /// Mean versions the sampled fragments lag the learner by.
    pub policy_lag: f64,
    pub dropped_stale: u64,
    pub dropped_evicted: u64,
    /// Worker processes restarted so far, and the steps lost with them.
    #[serde(default)]
    pub worker_restarts: u64,
    #[serde(default)]
    pub lost_steps: u64,
    /// Steps of partial fragments dropped with rebuilt envs, so far.
    #[serde(default)]
    pub dropped_steps: u64,
    /// In-process rollouts: the mean share of the envs in a tick's batch (below 1 when the
    /// queue's deadline ran batches without the envs still resetting or stepping).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub batch_fill: Option<f64>,
    /// Distinct workers (worker ids) the update's fragments came from.
    #[serde(default)]
    pub update_workers: usize,
    pub update: UpdateStats,
    /// Networked runs: workers with a live lease, and the bus counters so far.
    #[serde(default)]
    pub live_workers: usize,
    /// Seconds of the iteration in the PPO update (the learner's own rate is
    /// `update.steps / update_s`), and of the whole iteration.
    #[serde(default)]
    pub update_s: f64,
    #[serde(default)]
    pub iteration_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub net: Option<super::net::NetCounts>,
}

pub struct RlArgs {
    pub config: RlConfig,
    pub init: PathBuf,
    pub tasks: PathBuf,
    pub out: PathBuf,
    pub resume: bool,
    pub device: Device,
    pub quiet: bool,
    /// The `rocket-train` binary the worker processes run (`config.workers` > 0).
    pub worker_exe: Option<PathBuf>,
    /// `rocket-train trainer`: experience from networked workers over NATS and an object
    /// store ([`super::net`]) instead of local envs or child processes.
    pub net: Option<NetOptions>,
}

/// Where experience comes from: envs stepped in this process, worker processes, or
/// networked workers.
enum Collector {
    Local(Box<Rollout>),
    Pool(WorkerPool),
    Net(Box<NetTrainer>, std::sync::Arc<ObjFragStore>),
}

/// Runs (or resumes) an RL run; returns the last iteration's metrics.
pub fn run(a: &RlArgs) -> Result<Vec<IterationMetrics>> {
    let c = &a.config;
    let mcfg = ModelConfig::preset_or_file(&c.model)?;
    let store = TaskStore::open(&a.tasks)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let state_path = a.out.join("rl_state.json");
    if state_path.exists() && !a.resume {
        bail!(
            "{}: a run is already there (pass --resume to continue it)",
            a.out.display()
        );
    }
    let load = |weights: &Path| -> Result<(nn::VarStore, Rocket2)> {
        let mut vs = nn::VarStore::new(a.device);
        let model = Rocket2::new(&vs, &mcfg);
        let sd = checkpoint::StateDict::read(weights)?;
        checkpoint::load_into(&mut vs, &sd)?;
        Ok((vs, model))
    };
    let resumed = a.resume && state_path.exists();
    let start = if resumed {
        a.out.join("checkpoint.safetensors")
    } else {
        a.init.clone()
    };
    let (vs, model) = load(&start)?;
    let (ref_vs, reference) = load(&a.init)?;
    let mut learner = Learner::new(c.ppo.clone(), vs, model, ref_vs, reference)?;
    let mut replay = Replay::new(c.replay);
    let mut rng = Xoshiro256StarStar::new(c.seed);
    let (mut env_steps, mut episodes) = (0u64, 0u64);
    if resumed {
        let text = std::fs::read_to_string(&state_path)
            .with_context(|| format!("reading {}", state_path.display()))?;
        let st: RlState = serde_json::from_str(&text)
            .with_context(|| format!("{}: not an RL state", state_path.display()))?;
        learner
            .opt
            .load(&a.out.join("optimizer.safetensors"), &learner.vs)?;
        learner.iteration = st.iteration;
        learner.kl_coef = st.kl_coef;
        learner.norm = st.norm;
        replay = st.replay;
        rng = Xoshiro256StarStar::from_state(st.rng)
            .context("rl_state.json: `rng` is not a valid generator state")?;
        (env_steps, episodes) = (st.env_steps, st.episodes);
        // Iterations logged after the checkpoint are redone: drop their lines.
        truncate_log_after(&a.out.join("metrics.jsonl"), "iteration", st.iteration)?;
    } else {
        // MineStudio zero-initialises the value head for RL: the imitation run never trained it.
        tch::no_grad(|| {
            for (name, mut t) in learner.vs.variables() {
                if name.starts_with("value") {
                    let _ = t.zero_();
                }
            }
        });
    }
    let net_path = a.out.join("net_state.json");
    let mut net_state = NetState::default();
    type Net = Option<(NetTrainer, std::sync::Arc<ObjFragStore>)>;
    let (frag_store, mut net): (std::sync::Arc<dyn FragmentStore>, Net) = match &a.net {
        None => {
            let frag_store = DirStore::open(&a.out.join("fragments"))?;
            // The store and the checkpoint's replay are made to agree, both ways. Fragments on
            // disk the replay does not hold (written after the last checkpoint) go; replay
            // entries whose fragments are gone (a run written before retired fragments waited
            // for the checkpoint, `Retired`) go, said once.
            let held: std::collections::HashSet<_> = replay.keys().into_iter().collect();
            let mut on_disk = std::collections::HashSet::new();
            for m in frag_store.list() {
                if held.contains(&m.key) {
                    on_disk.insert(m.key);
                } else {
                    frag_store.remove(&m.key)?;
                }
            }
            let gone = replay.retain(|k| on_disk.contains(k));
            if !gone.is_empty() {
                eprintln!(
                    "rl: {}: {} fragment(s) of the checkpoint's replay are not in the store \
                     (removed after the checkpoint by an older build); resuming without them",
                    a.out.display(),
                    gone.len()
                );
            }
            (std::sync::Arc::new(frag_store), None)
        }
        Some(opts) => {
            if c.workers > 0 {
                bail!("`workers` must be 0 for `rocket-train trainer` (its workers are `rocket-train worker` processes)");
            }
            if resumed {
                // The ledger is newer than the checkpoint: its replay and use counts hold.
                if let Some(st) = NetState::load(&net_path)? {
                    net_state = st;
                    if let Some(r) = net_state.replay.take() {
                        replay = r;
                    }
                }
            } else if net_path.exists() {
                bail!(
                    "{}: a networked run is already there (pass --resume)",
                    net_path.display()
                );
            }
            let (t, fs) = NetTrainer::connect(opts, c, &a.tasks, &a.init, net_state.counts)?;
            for m in replay.metas() {
                fs.adopt(m);
            }
            let fs = std::sync::Arc::new(fs);
            (fs.clone(), Some((t, fs)))
        }
    };
    let tasks = store.tasks.clone();
    let mut sampler = TaskSampler::new(
        &tasks,
        &c.family_mix()?,
        &c.difficulty_mix()?,
        rng.next_u64(),
    )?;
    let mut bank = GoalBank::new(&tasks, mcfg.image_size());
    let broadcast = a.out.join("broadcast");
    let mut collector = if let Some((mut t, fs)) = net.take() {
        t.publish_weights(&learner.vs, learner.iteration, &learner.norm, false)?;
        Collector::Net(Box::new(t), fs)
    } else if c.workers == 0 {
        let worker = learner.iteration as u32; // a fresh worker id per (re)start keeps keys unique
        Collector::Local(Box::new(Rollout::new(
            RolloutConfig {
                worker,
                envs: c.envs,
                fragment_len: c.fragment_len,
                seed: rng.next_u64(),
                deadline: c.batch_deadline_ms.map(std::time::Duration::from_millis),
                progress_reward: c.reward.progress,
            },
            &mcfg,
            a.device,
        )?))
    } else {
        let exe = a
            .worker_exe
            .as_ref()
            .context("`workers` > 0 needs the rocket-train binary for the worker processes")?;
        publish(&broadcast, &learner.vs, learner.iteration, &learner.norm)?;
        let spec = WorkerSpec {
            config: c.clone(),
            tasks: a.tasks.clone(),
            reference: a.init.clone(),
            broadcast: broadcast.clone(),
            device: device_name(a.device),
            threads: 1,
        };
        Collector::Pool(WorkerPool::start(
            exe,
            &a.out,
            &spec,
            c.workers,
            rng.next_u64(),
        )?)
    };
    let mut dropped_steps = 0u64;
    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(c.iterations)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} rl [{bar:30}] {pos}/{len} it  {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_position(learner.iteration);
    let mut recent: VecDeque<EpisodeEnd> = VecDeque::new();
    let mut history = Vec::new();
    let mut retired = Retired {
        defer: a.net.is_none(),
        pending: Vec::new(),
    };
    while learner.iteration < c.iterations {
        let t0 = Instant::now();
        let version = learner.iteration;
        let mut fresh = 0;
        let mut steps = 0u64;
        let (mut acted, mut ticks) = (0usize, 0usize);
        while fresh < c.fragments_per_update {
            let out = match &mut collector {
                Collector::Local(roll) => roll.tick(
                    &learner.model,
                    Some(&learner.reference),
                    version,
                    &mut sampler,
                    &learner.norm,
                )?,
                Collector::Pool(pool) => pool.collect(64)?,
                Collector::Net(t, fs) => {
                    let got = t.receive(
                        64,
                        std::time::Duration::from_millis(500),
                        &net_state.consumed,
                        fs.as_ref(),
                    )?;
                    let fault = a.net.as_ref().and_then(|n| n.fault_abort_before_ack);
                    if fault == Some(learner.iteration + 1) && !got.fresh.is_empty() {
                        eprintln!("trainer: test hook: aborting before the ack");
                        std::process::abort();
                    }
                    for e in got.episodes {
                        episodes += record(&mut recent, e);
                    }
                    let any = !got.fresh.is_empty();
                    for meta in got.fresh {
                        steps += meta.steps as u64;
                        net_state.consumed.insert(meta.key.id(), 0);
                        fresh += usize::from(admit(
                            &mut replay,
                            frag_store.as_ref(),
                            &mut retired,
                            meta,
                        )?);
                    }
                    // Durable first, then acked: a crash in between redelivers, and the
                    // ledger skips what it already holds. An empty or all-duplicate pull
                    // changes nothing the ledger holds, so it is not rewritten.
                    if any {
                        net_state.save_with(&replay, t.counts, &net_path)?;
                    }
                    t.ack()?;
                    t.liveness();
                    continue;
                }
            };
            steps += out.steps as u64;
            if let Collector::Local(_) = &collector {
                (acted, ticks) = (acted + out.acted, ticks + 1);
            }
            dropped_steps += out.dropped_steps as u64;
            for e in out.episodes {
                episodes += record(&mut recent, e);
            }
            for f in out.fragments {
                let meta = frag_store.put(&f)?;
                fresh += usize::from(admit(&mut replay, frag_store.as_ref(), &mut retired, meta)?);
            }
        }
        env_steps += steps;
        let (metas, used_up) = replay.sample(c.fragments_per_update, &mut rng);
        if let Collector::Net(t, _) = &collector {
            // The uses count before the update runs: a crash during it never lets a
            // fragment be trained on beyond `max_reuse`.
            for m in &metas {
                *net_state.consumed.entry(m.key.id()).or_default() += 1;
            }
            net_state.save_with(&replay, t.counts, &net_path)?;
        }
        let frags: Vec<Fragment> = metas
            .iter()
            .map(|m| frag_store.get(&m.key))
            .collect::<Result<_, _>>()?;
        retired.retire(frag_store.as_ref(), used_up)?;
        let lag = metas
            .iter()
            .map(|m| (version - m.version.min(version)) as f64)
            .sum::<f64>()
            / metas.len().max(1) as f64;
        let refs: Vec<&Fragment> = frags.iter().collect();
        let t_update = Instant::now();
        let update = learner.update(&refs, &mut bank)?;
        let update_s = t_update.elapsed().as_secs_f64();
        retired.retire(frag_store.as_ref(), replay.set_version(learner.iteration))?;
        let last = learner.iteration >= c.iterations;
        match &mut collector {
            Collector::Pool(_) => {
                publish(&broadcast, &learner.vs, learner.iteration, &learner.norm)?
            }
            Collector::Net(t, _) => {
                t.publish_weights(&learner.vs, learner.iteration, &learner.norm, last)?
            }
            Collector::Local(_) => {}
        }
        let (worker_restarts, lost_steps) = match &collector {
            Collector::Pool(p) => (p.restarts, p.lost_steps),
            _ => (0, 0),
        };
        let (live_workers, net_counts) = match &mut collector {
            Collector::Net(t, _) => {
                let live = t.liveness();
                net_state.save_with(&replay, t.counts, &net_path)?;
                (live, Some(t.counts))
            }
            _ => (0, None),
        };
        let dt = t0.elapsed().as_secs_f64();
        let mut cells: BTreeMap<String, (f64, f64)> = BTreeMap::new();
        for e in &recent {
            let c = cells
                .entry(format!("{}/{}", e.family.name(), e.difficulty.name()))
                .or_default();
            c.0 += f64::from(u8::from(e.success));
            c.1 += 1.0;
        }
        let n = recent.len().max(1) as f64;
        let m = IterationMetrics {
            iteration: learner.iteration,
            env_steps,
            env_steps_per_s: steps as f64 / dt,
            episodes,
            success: recent.iter().filter(|e| e.success).count() as f64 / n,
            success_cells: cells.into_iter().map(|(k, (s, n))| (k, s / n)).collect(),
            mean_return: recent.iter().map(|e| f64::from(e.ret)).sum::<f64>() / n,
            policy_lag: lag,
            dropped_stale: replay.counts.stale,
            dropped_evicted: replay.counts.evicted,
            worker_restarts,
            lost_steps,
            dropped_steps,
            batch_fill: (ticks > 0).then(|| acted as f64 / (ticks * c.envs) as f64),
            update_workers: metas
                .iter()
                .map(|m| m.key.worker)
                .collect::<std::collections::BTreeSet<_>>()
                .len(),
            update,
            live_workers,
            net: net_counts,
            update_s,
            iteration_s: dt,
        };
        append_jsonl(&a.out.join("metrics.jsonl"), &m)?;
        bar.set_message(format!(
            "{:.0} env-steps/s  success {:.0}%  KL {:.3}  EV {:.2}",
            m.env_steps_per_s,
            100.0 * m.success,
            m.update.kl,
            m.update.explained_variance
        ));
        bar.inc(1);
        history.push(m);
        if learner.iteration % c.checkpoint_every == 0 || learner.iteration == c.iterations {
            checkpoint::save(&learner.vs, a.out.join("checkpoint.safetensors"))?;
            learner.opt.save(&a.out.join("optimizer.safetensors"))?;
            let st = RlState {
                iteration: learner.iteration,
                kl_coef: learner.kl_coef,
                norm: learner.norm.clone(),
                replay: replay.clone(),
                rng: rng.state(),
                env_steps,
                episodes,
                config: c.clone(),
            };
            write_atomic(
                &state_path,
                (serde_json::to_string_pretty(&st)? + "\n").as_bytes(),
            )?;
            // The checkpointed replay no longer holds them.
            retired.flush(frag_store.as_ref())?;
            plots(&a.out)?;
        }
    }
    bar.finish_and_clear();
    Ok(history)
}

/// Keeps a finished episode among the last 100 (the rolling success); returns 1 (the count).
fn record(recent: &mut VecDeque<EpisodeEnd>, e: EpisodeEnd) -> u64 {
    recent.push_back(e);
    if recent.len() > 100 {
        recent.pop_front();
    }
    1
}

/// Adds a stored fragment to the replay and retires what the replay lets go; false when
/// the fragment itself was too stale on arrival (a worker's backlog).
fn admit(
    replay: &mut Replay,
    store: &dyn FragmentStore,
    retired: &mut Retired,
    meta: super::fragment::FragmentMeta,
) -> Result<bool> {
    let key = meta.key;
    let out = replay.add(meta);
    let accepted = !out.contains(&key);
    retired.retire(store, out)?;
    Ok(accepted)
}

/// Fragments the replay has let go (used up, stale, evicted), removed from the store once
/// nothing a resume reads refers to them. A local run resumes from its last checkpoint's
/// replay, so its fragments wait for the next checkpoint: removed at once, a run killed
/// between two checkpoints would resume with a replay naming fragments already gone. A
/// networked run resumes from its ledger, saved every iteration before anything is retired,
/// so its fragments go at once.
struct Retired {
    defer: bool,
    pending: Vec<FragmentKey>,
}

impl Retired {
    fn retire(
        &mut self,
        store: &dyn FragmentStore,
        keys: impl IntoIterator<Item = FragmentKey>,
    ) -> Result<()> {
        for k in keys {
            if self.defer {
                self.pending.push(k);
            } else {
                store.remove(&k)?;
            }
        }
        Ok(())
    }

    /// After a checkpoint: the deferred fragments go.
    fn flush(&mut self, store: &dyn FragmentStore) -> Result<()> {
        for k in self.pending.drain(..) {
            store.remove(&k)?;
        }
        Ok(())
    }
}

/// The `--device` spelling of a device.
fn device_name(d: Device) -> String {
    match d {
        Device::Cuda(i) => format!("cuda:{i}"),
        _ => "cpu".into(),
    }
}

/// `plots/rl.png` (success, explained variance, KL, discounted return) and
/// `plots/rl-families.png` (rolling success per family) from `metrics.jsonl`.
pub fn plots(out: &Path) -> Result<()> {
    let hist: Vec<IterationMetrics> = read_history(&out.join("metrics.jsonl"));
    let dir = out.join("plots");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let pts = |f: &dyn Fn(&IterationMetrics) -> f64| {
        hist.iter()
            .map(|m| (m.iteration as f64, f(m)))
            .collect::<Vec<_>>()
    };
    chart(
        &dir.join("rl.png"),
        "RL: SUCCESS, EXPLAINED VARIANCE, KL, RETURN",
        "ITERATION",
        &[
            Series {
                name: "SUCCESS (LAST 100 EPISODES)",
                colour: [20, 120, 40],
                points: pts(&|m| m.success),
            },
            Series {
                name: "EXPLAINED VARIANCE",
                colour: [30, 60, 200],
                points: pts(&|m| m.update.explained_variance),
            },
            Series {
                name: "KL TO REFERENCE",
                colour: [200, 40, 40],
                points: pts(&|m| m.update.kl),
            },
            Series {
                name: "DISCOUNTED RETURN",
                colour: [150, 90, 10],
                points: pts(&|m| m.update.mean_return_target),
            },
        ],
        false,
    )?;
    // Rolling success per family: the mean over the difficulty cells it has episodes in.
    const COLOURS: [[u8; 3]; 5] = [
        [20, 120, 40],
        [200, 40, 40],
        [30, 60, 200],
        [150, 90, 10],
        [120, 30, 150],
    ];
    let names: Vec<String> = Family::ALL
        .iter()
        .map(|f| f.name().to_uppercase())
        .collect();
    let families: Vec<Series> = Family::ALL
        .iter()
        .zip(COLOURS)
        .zip(&names)
        .map(|((f, colour), name)| {
            let prefix = format!("{}/", f.name());
            let points = hist
                .iter()
                .filter_map(|m| {
                    let v: Vec<f64> = m
                        .success_cells
                        .iter()
                        .filter(|(k, _)| k.starts_with(&prefix))
                        .map(|(_, v)| *v)
                        .collect();
                    (!v.is_empty())
                        .then(|| (m.iteration as f64, v.iter().sum::<f64>() / v.len() as f64))
                })
                .collect();
            Series {
                name,
                colour,
                points,
            }
        })
        .collect();
    chart(
        &dir.join("rl-families.png"),
        "RL: ROLLING SUCCESS PER FAMILY",
        "ITERATION",
        &families,
        false,
    )
}
