//! `rocket-train`: the training toolchain's command line (task synthesis today; imitation
//! and RL subcommands join it).
use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use rocket_tasks::SynthConfig;
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "rocket-train", version, about = "ROCKET training toolchain")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args)]
struct NetArgs {
    /// NATS server URL(s), comma-separated.
    #[arg(long)]
    nats: String,
    /// Object store for fragments and weights: a directory, file:///dir, or s3://… with
    /// the `s3` feature (gs://, az:// likewise).
    #[arg(long)]
    store: String,
    /// The run's name on the bus and in the store.
    #[arg(long, default_value = "rocket")]
    run: String,
}

/// What `rl` and `trainer` share.
#[derive(clap::Args)]
struct PpoRun {
    /// The run's TOML config (configs/train/).
    #[arg(long)]
    config: PathBuf,
    /// The imitation checkpoint: the initial policy and the frozen KL reference.
    #[arg(long)]
    init: PathBuf,
    /// The task store to train on.
    #[arg(long)]
    tasks: PathBuf,
    /// The run directory.
    #[arg(long)]
    out: PathBuf,
    /// Override the config's iteration count.
    #[arg(long)]
    iterations: Option<u64>,
    /// Continue the run in --out from its last checkpoint.
    #[arg(long)]
    resume: bool,
    /// cpu, cuda or cuda:N.
    #[arg(long, default_value = "cpu")]
    device: String,
    /// libtorch intra-op threads (default: libtorch's choice).
    #[arg(long)]
    threads: Option<i32>,
    #[arg(long)]
    quiet: bool,
}

impl PpoRun {
    /// Sets the threads and loads the config, with the overrides applied.
    fn prepare(&self) -> Result<train::rl::run::RlConfig> {
        if let Some(n) = self.threads {
            train::tch::set_num_threads(n);
        }
        let mut config = train::rl::run::RlConfig::load(&self.config)?;
        if let Some(n) = self.iterations {
            config.iterations = n;
        }
        Ok(config)
    }

    fn args(
        &self,
        config: train::rl::run::RlConfig,
        worker_exe: Option<PathBuf>,
        net: Option<train::rl::net::NetOptions>,
    ) -> Result<train::rl::run::RlArgs> {
        Ok(train::rl::run::RlArgs {
            config,
            init: self.init.clone(),
            tasks: self.tasks.clone(),
            out: self.out.clone(),
            resume: self.resume,
            device: train::il::parse_device(&self.device)?,
            quiet: self.quiet,
            worker_exe,
            net,
        })
    }
}

#[derive(Subcommand)]
enum Command {
    /// Synthesize cross-view tasks into a task store (DIR/tasks.jsonl + manifest.json).
    Synth {
        /// Number of tasks.
        #[arg(long)]
        count: u64,
        /// Seed: the same seed and arguments give the same store.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Family weights, e.g. approach=1,break=1,interact=1,melee_hunt=1,archery=1.
        #[arg(long)]
        mix: Option<String>,
        /// Difficulty levels, drawn uniformly, e.g. easy,medium,hard.
        #[arg(long, default_value = "easy,medium,hard")]
        difficulty: String,
        /// Episode time limit, steps.
        #[arg(long, default_value_t = 600)]
        time_limit: u32,
        /// Fewest target pixels in the 640×360 goal view.
        #[arg(long)]
        min_pixels: Option<u32>,
        /// Fraction of tasks with the entities spawned in the goal view.
        #[arg(long)]
        goal_fraction: Option<f64>,
        /// Fraction of bird's-eye goal views.
        #[arg(long)]
        birds_eye_fraction: Option<f64>,
        /// Tasks sharing a world seed and neighbourhood.
        #[arg(long)]
        tasks_per_site: Option<u32>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Toy approach tasks instead (flat world, the block a few blocks ahead and in view):
        /// for tests and smoke runs of the learners.
        #[arg(long)]
        toy: bool,
        /// With --toy: the start-to-block distance range, blocks, as MIN,MAX.
        #[arg(long, default_value = "4,7")]
        toy_distance: String,
        /// With --toy: the largest angle between the start heading and the block, degrees.
        #[arg(long, default_value_t = 15.0)]
        toy_angle: f64,
        #[arg(long)]
        out: PathBuf,
    },
    /// Run the scripted expert on a task store and write its demonstrations (safetensors
    /// shards + demos.json) with a success report per family × difficulty.
    Expert {
        /// The task store directory.
        #[arg(long)]
        tasks: PathBuf,
        /// Episodes: the store's tasks in order, cycling.
        #[arg(long)]
        episodes: usize,
        /// Output directory (must not hold a set already).
        #[arg(long)]
        out: PathBuf,
        /// Frame size, pixels (the training resolution).
        #[arg(long, default_value_t = 64)]
        size: usize,
        /// Probability per step of a burst of random actions (perturbations).
        #[arg(long, default_value_t = 0.0)]
        epsilon: f64,
        /// Steps per perturbation burst.
        #[arg(long, default_value_t = 4)]
        burst: u32,
        /// Observable search: turn in place until the target shows in the agent's frame,
        /// then walk (demonstrations a policy without privileged state can imitate).
        #[arg(long)]
        search: bool,
        /// Target pixels in the agent's frame (at --size) that end the search.
        #[arg(long, default_value_t = rocket_tasks::expert::SEEN_PIXELS)]
        search_pixels: usize,
        /// Gaze-locked walking: once the target shows, keep the camera on it and walk the
        /// path with forward / strafe / back keys relative to the gaze.
        #[arg(long)]
        gaze: bool,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Frames per shard.
        #[arg(long, default_value_t = 16384)]
        shard_frames: usize,
        /// Also write the success report here (JSON, and Markdown beside it).
        #[arg(long)]
        report: Option<PathBuf>,
        /// DAgger: an exported model directory drives (sampled, as edge-run) and the expert
        /// labels the states it reaches.
        #[arg(long)]
        policy: Option<PathBuf>,
        /// DAgger: probability per step that the expert's own action runs instead.
        #[arg(long, default_value_t = 0.0)]
        beta: f64,
        /// DAgger: the learner's sampling temperature.
        #[arg(long, default_value_t = 1.0)]
        temperature: f32,
        #[arg(long)]
        quiet: bool,
    },
    /// The scripted expert in the car's room (the scene `edge-run --camera mock` shows):
    /// demonstrations for the room-tuned policy, in the format `il` reads.
    RoomDemos {
        /// Episodes.
        #[arg(long)]
        episodes: usize,
        /// Output directory (must not hold a set already).
        #[arg(long)]
        out: PathBuf,
        /// Frame size, pixels (the policy's input size).
        #[arg(long, default_value_t = 96)]
        size: usize,
        /// Room kinds and their weights: easy and hard are the shipped layouts from start
        /// poses wider than the trials', random moves the box and the ball anywhere.
        #[arg(long, default_value = "easy=1,hard=1,random=2")]
        mix: String,
        /// Probability per step of a burst of random actions (labels stay the expert's).
        #[arg(long, default_value_t = 0.1)]
        epsilon: f64,
        /// Steps per perturbation burst.
        #[arg(long, default_value_t = 3)]
        burst: u32,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Frames per shard.
        #[arg(long, default_value_t = 16384)]
        shard_frames: usize,
        /// DAgger: an exported model directory drives (sampled) and the expert labels.
        #[arg(long)]
        policy: Option<PathBuf>,
        /// DAgger: probability per step that the expert's own action runs instead.
        #[arg(long, default_value_t = 0.0)]
        beta: f64,
        #[arg(long)]
        quiet: bool,
    },
    /// An exported policy in the car's room, in process (the robot-car action map, exact
    /// moves; a move into an obstacle ends the episode, as a collision ends a trial): success
    /// and steps per episode, a quick proxy for scripts/room_trials.sh.
    RoomEval {
        /// Exported model directory.
        #[arg(long)]
        policy: PathBuf,
        /// easy, hard or random.
        #[arg(long, default_value = "easy")]
        kind: String,
        #[arg(long, default_value_t = 50)]
        episodes: usize,
        /// First task seed (held out from training sets, which draw theirs by hashing).
        #[arg(long, default_value_t = 1)]
        first_seed: u64,
        /// The layout from the trial start poses FIRST_SEED.. and the demo goal photo.
        #[arg(long)]
        trial_starts: bool,
        /// Sample actions with this seed instead of greedy decoding.
        #[arg(long)]
        sample: Option<u64>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Write every episode here (JSON).
        #[arg(long)]
        report: Option<PathBuf>,
        /// Write a contact sheet of the episodes here (PNG; the goal, then every 4th frame).
        #[arg(long)]
        strips: Option<PathBuf>,
    },
    /// A checkpoint as the shipped policy: float16 safetensors, the reference names,
    /// checked against the model config first (export and edge-run take it as any checkpoint).
    Ship {
        /// Checkpoint file or run directory.
        #[arg(long)]
        weights: PathBuf,
        /// Model preset or TOML file the weights must fit.
        #[arg(long)]
        config: String,
        /// Output .safetensors file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Redraw an RL run's plots (RUN/plots/*.png) from its metrics.jsonl.
    RlPlots {
        /// The run directory.
        run: PathBuf,
    },
    /// PPO post-training from an imitation checkpoint, KL-anchored to it (one machine).
    Rl {
        #[command(flatten)]
        run: PpoRun,
        /// Override the config's rollout worker processes (0: envs in the trainer process).
        #[arg(long)]
        workers: Option<usize>,
    },
    /// The networked trainer: PPO as `rl`, with experience from `rocket-train worker`
    /// processes on any machines, over NATS JetStream and an object store.
    Trainer {
        #[command(flatten)]
        net: NetArgs,
        // `workers` in the config must be 0; the task store is put in the object store for
        // the workers.
        #[command(flatten)]
        run: PpoRun,
        /// Messages the stream holds for the trainer before workers must wait (back-pressure).
        #[arg(long, default_value_t = 256)]
        stream_max_msgs: i64,
        /// Bytes the stream holds (index messages only; fragments are in the store).
        #[arg(long, default_value_t = 64 << 20)]
        stream_max_bytes: i64,
        /// Seconds before an unacked message is redelivered.
        #[arg(long, default_value_t = 30.0)]
        ack_wait: f64,
        /// Seconds a worker's heartbeat lease lasts.
        #[arg(long, default_value_t = 10.0)]
        lease_ttl: f64,
        /// Test hook: abort in iteration N after receiving fragments, before the ack.
        #[arg(long, hide = true)]
        fault_abort_before_ack: Option<u64>,
    },
    /// A networked rollout worker: joins run --run at --nats/--store, acts until the trainer
    /// ends the run. Start and stop any number, any time.
    Worker {
        #[command(flatten)]
        net: NetArgs,
        /// Envs stepped in this process (default: the run config's `envs`).
        #[arg(long)]
        envs: Option<usize>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Append the id of every fragment the server acknowledged to this file.
        #[arg(long)]
        ledger: Option<PathBuf>,
        /// Test hook: truncate every K-th fragment object after its checksum was taken.
        #[arg(long, hide = true)]
        fault_corrupt_every: Option<u64>,
        #[arg(long, default_value = "cpu")]
        device: String,
        #[arg(long)]
        threads: Option<i32>,
    },
    /// The run's stream, trainer consumer and live workers, as JSON.
    NetStatus {
        #[arg(long)]
        nats: String,
        #[arg(long, default_value = "rocket")]
        run: String,
    },
    /// A rollout worker process of `rl --workers` (started by the trainer, not by hand).
    #[command(hide = true)]
    RlWorker {
        #[arg(long)]
        spec: PathBuf,
        #[arg(long)]
        id: u32,
        #[arg(long)]
        seed: u64,
    },
    /// Imitation pre-training on a demonstration set: BC + ROCKET-2's aux heads, tBPTT, AdamW.
    Il {
        #[command(flatten)]
        opts: train::il::IlOptions,
        /// libtorch intra-op threads (default: libtorch's choice).
        #[arg(long)]
        threads: Option<i32>,
        /// Continue the run in --out from its last checkpoint.
        #[arg(long)]
        resume: bool,
    },
    /// Evaluate a policy on a task store: success per family × difficulty with 95% Wilson
    /// intervals (JSON + Markdown) and episode strips.
    Eval {
        /// expert, random, a checkpoint (.safetensors or run directory) or an exported model
        /// directory (the deployed ONNX graphs).
        #[arg(long)]
        policy: String,
        #[arg(long)]
        tasks: PathBuf,
        /// Report file (JSON; the Markdown table goes beside it).
        #[arg(long)]
        report: PathBuf,
        /// Evaluate the first N tasks of the store (default: all).
        #[arg(long, conflicts_with = "per_cell")]
        episodes: Option<usize>,
        /// Evaluate the first N tasks of every family × difficulty cell (a balanced sample;
        /// an error if a cell has fewer).
        #[arg(long)]
        per_cell: Option<usize>,
        /// Only these families, comma-separated (approach,break,interact,melee_hunt,archery);
        /// applied before --episodes and --per-cell.
        #[arg(long)]
        family: Option<String>,
        /// Only these difficulties, comma-separated (easy,medium,hard).
        #[arg(long)]
        difficulty: Option<String>,
        /// Worker threads (expert, random, ONNX).
        #[arg(long)]
        threads: Option<usize>,
        /// Model config of a checkpoint.
        #[arg(long, default_value = "rocket2-tiny")]
        config: String,
        /// Episodes per batched forward pass (checkpoints).
        #[arg(long, default_value_t = 16)]
        batch: usize,
        /// The random policy's seed (each episode's stream comes from it and the task id).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Where to write the episode strips (default: REPORT with extension .strips).
        #[arg(long)]
        strips: Option<PathBuf>,
        /// Strips per outcome.
        #[arg(long, default_value_t = 6)]
        strips_per_outcome: usize,
        #[arg(long, default_value = "cpu")]
        device: String,
        /// Sample actions with this seed (seeded Gumbel-max, as edge-run --seed) instead of
        /// greedy decoding (exported models). Each episode's stream comes from this seed and
        /// its task id, so the report does not depend on --threads or on the other tasks
        /// selected.
        #[arg(long)]
        sample: Option<u64>,
        /// Sampling temperature with --sample: softmax(logp / T) (as edge-run --temperature)
        #[arg(long, default_value_t = 1.0)]
        temperature: f32,
        /// The buttons head's own temperature with --sample (0: greedy buttons, the camera
        /// still sampled at --temperature; as edge-run --buttons-temperature); default:
        /// --temperature
        #[arg(long, value_name = "T")]
        buttons_temperature: Option<f32>,
        /// Execution provider of an exported model (as edge-run --ep): cpu, cuda, tensorrt
        #[arg(long = "ep", value_enum, default_value_t = runtime::policy::Provider::Cpu)]
        ep: runtime::policy::Provider,
        /// Whose goal each episode's policy is shown: own; other (the goal view and mask of
        /// the task half the selection away: does the policy use its goal?); unmasked (its own
        /// goal view with an empty mask). The env, success rule and seeds stay the episode's.
        #[arg(long, value_enum, default_value_t = train::eval::GoalSource::Own)]
        goal: train::eval::GoalSource,
        /// Classifier-free guidance with scale K (exported models, as edge-run --cfg-scale): a
        /// second, unconditioned pass (zero goal, obj_id -1), mixed as (1+K)·cond − K·uncond
        #[arg(long, value_name = "K", allow_hyphen_values = true)]
        cfg_scale: Option<f32>,
        #[arg(long)]
        quiet: bool,
    },
    /// Compare two policies evaluated on the same tasks, task by task: paired success per
    /// cell, family and overall, with the exact McNemar test on the tasks one policy alone
    /// solved (stronger than comparing two Wilson intervals).
    Compare {
        /// Policy A: an eval report (its REPORT.episodes.jsonl is read) or the .jsonl itself.
        a: PathBuf,
        /// Policy B, the same way.
        b: PathBuf,
        /// Also write the comparison as JSON here.
        #[arg(long)]
        report: Option<PathBuf>,
    },
    /// Contact sheets (PNG) per family × difficulty of a task store.
    TasksGallery {
        /// The task store directory.
        dir: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Tasks per sheet.
        #[arg(long, default_value_t = 6)]
        per_sheet: usize,
    },
}

/// The default worker count: every core.
fn all_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("rocket-train: error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Synth {
            count,
            seed,
            mix,
            difficulty,
            time_limit,
            min_pixels,
            goal_fraction,
            birds_eye_fraction,
            tasks_per_site,
            threads,
            quiet,
            toy,
            toy_distance,
            toy_angle,
            out,
        } => {
            if toy {
                let distance = train::cli::parse_range(&toy_distance).context("--toy-distance")?;
                return train::cli::toy_tasks(count, seed, time_limit, distance, toy_angle, &out);
            }
            let d = SynthConfig::default();
            let config = SynthConfig {
                seed,
                mix: match mix {
                    Some(m) => train::cli::parse_mix(&m)?,
                    None => d.mix.clone(),
                },
                difficulties: train::cli::parse_difficulties(&difficulty)?,
                time_limit,
                min_pixels: min_pixels.unwrap_or(d.min_pixels),
                goal_fraction: goal_fraction.unwrap_or(d.goal_fraction),
                birds_eye_fraction: birds_eye_fraction.unwrap_or(d.birds_eye_fraction),
                tasks_per_site: tasks_per_site.unwrap_or(d.tasks_per_site),
                ..d
            };
            let threads = threads.unwrap_or_else(all_cores);
            train::cli::synth(config, count, threads, &out, quiet)
        }
        Command::TasksGallery {
            dir,
            out,
            per_sheet,
        } => train::cli::tasks_gallery(&dir, &out, per_sheet),
        Command::Rl { run, workers } => {
            let mut config = run.prepare()?;
            if let Some(w) = workers {
                config.workers = w;
            }
            let h = train::rl::run::run(&run.args(config, std::env::current_exe().ok(), None)?)?;
            if let Some(m) = h.last() {
                println!(
                    "iteration {}: {} env steps, success {:.1}% (last 100 episodes), KL {:.4}, explained variance {:.3} -> {}",
                    m.iteration, m.env_steps, 100.0 * m.success, m.update.kl, m.update.explained_variance, run.out.display()
                );
            }
            Ok(())
        }
        Command::Trainer {
            net,
            run,
            stream_max_msgs,
            stream_max_bytes,
            ack_wait,
            lease_ttl,
            fault_abort_before_ack,
        } => {
            let config = run.prepare()?;
            let secs = |name: &str, v: f64| -> Result<std::time::Duration> {
                anyhow::ensure!(
                    v.is_finite() && v > 0.0,
                    "--{name} {v}: expected seconds > 0"
                );
                Ok(std::time::Duration::from_secs_f64(v))
            };
            let mut opts = train::rl::net::NetOptions::new(&net.nats, &net.store, &net.run);
            opts.max_msgs = stream_max_msgs;
            opts.max_bytes = stream_max_bytes;
            opts.ack_wait = secs("ack-wait", ack_wait)?;
            opts.lease_ttl = secs("lease-ttl", lease_ttl)?;
            opts.fault_abort_before_ack = fault_abort_before_ack;
            let h = train::rl::run::run(&run.args(config, None, Some(opts))?)?;
            if let Some(m) = h.last() {
                println!(
                    "iteration {}: {} env steps, success {:.1}% (last 100 episodes), {} live workers -> {}",
                    m.iteration, m.env_steps, 100.0 * m.success, m.live_workers, run.out.display()
                );
            }
            Ok(())
        }
        Command::Worker {
            net,
            envs,
            seed,
            ledger,
            fault_corrupt_every,
            device,
            threads,
        } => {
            train::tch::set_num_threads(threads.unwrap_or(1).max(1));
            train::rl::net::worker_main(&train::rl::net::WorkerArgs {
                net: train::rl::net::NetOptions::new(&net.nats, &net.store, &net.run),
                envs,
                device: train::il::parse_device(&device)?,
                seed,
                ledger,
                corrupt_every: fault_corrupt_every,
            })
        }
        Command::NetStatus { nats, run } => {
            let v = train::rl::net::status(&nats, &run)?;
            println!("{}", serde_json::to_string_pretty(&v)?);
            Ok(())
        }
        Command::RlWorker { spec, id, seed } => train::rl::worker::worker_main(&spec, id, seed),
        Command::Il {
            opts,
            threads,
            resume,
        } => {
            if let Some(n) = threads {
                train::tch::set_num_threads(n);
            }
            let m = train::il::train(&opts, resume)?;
            println!(
                "step {}: loss {:.4} (bc {:.3}, exist {:.3}, point {:.4}, box {:.4}), accuracy buttons {:.3} camera {:.3}, {:.0} frames/s -> {}",
                m.step, m.loss, m.bc, m.exist, m.point, m.bbox, m.button_acc, m.camera_acc, m.frames_per_s,
                opts.out.display()
            );
            if opts.patch_weight > 0.0 {
                println!(
                    "  patch loss {:.3}, patch hit {:.3} (training batch)",
                    m.patch, m.patch_hit
                );
            }
            Ok(())
        }
        Command::Eval {
            policy,
            tasks,
            report,
            episodes,
            per_cell,
            family,
            difficulty,
            threads,
            config,
            batch,
            seed,
            strips,
            strips_per_outcome,
            device,
            sample,
            temperature,
            buttons_temperature,
            ep,
            goal,
            cfg_scale,
            quiet,
        } => {
            let args = train::eval::EvalArgs {
                policy: train::eval::PolicySpec::parse(&policy)?,
                tasks,
                report,
                episodes,
                per_cell,
                families: match family {
                    Some(f) => train::cli::parse_families(&f)?,
                    None => Vec::new(),
                },
                difficulties: match difficulty {
                    Some(d) => train::cli::parse_difficulties(&d)?,
                    None => Vec::new(),
                },
                threads: threads.unwrap_or_else(all_cores),
                config,
                batch: batch.max(1),
                seed,
                strips,
                strips_per_outcome,
                device,
                sample,
                temperature,
                buttons_temperature,
                provider: ep,
                goal,
                cfg_scale,
                quiet,
            };
            let r = train::eval::eval(&args)?;
            print!("{}", r.to_markdown());
            println!("report: {} (+ .md)", args.report.display());
            Ok(())
        }
        Command::Compare { a, b, report } => {
            let c = train::compare::compare_files(&a, &b)?;
            print!("{}", c.to_markdown());
            if let Some(r) = report {
                c.write(&r)?;
                println!("report: {}", r.display());
            }
            Ok(())
        }
        Command::RlPlots { run } => {
            let metrics = run.join("metrics.jsonl");
            if !metrics.is_file() {
                anyhow::bail!(
                    "{}: no such file (not an RL run directory?)",
                    metrics.display()
                );
            }
            train::rl::run::plots(&run)?;
            println!("plots redrawn in {}", run.join("plots").display());
            Ok(())
        }
        Command::Ship {
            weights,
            config,
            out,
        } => {
            let n = train::cli::ship(&weights, &config, &out)?;
            println!(
                "shipped {} as float16: {} ({n} bytes)",
                weights.display(),
                out.display()
            );
            Ok(())
        }
        Command::RoomDemos {
            episodes,
            out,
            size,
            mix,
            epsilon,
            burst,
            seed,
            threads,
            shard_frames,
            policy,
            beta,
            quiet,
        } => train::room::room_demos(&train::room::RoomDemoArgs {
            episodes,
            out,
            size,
            mix: train::room::parse_kind_mix(&mix)?,
            epsilon,
            burst,
            seed,
            threads: threads.unwrap_or_else(all_cores),
            shard_frames,
            policy,
            beta,
            quiet,
        })
        .map(|_| ()),
        Command::RoomEval {
            policy,
            kind,
            episodes,
            first_seed,
            trial_starts,
            sample,
            threads,
            report,
            strips,
        } => {
            let a = train::room::RoomEvalArgs {
                policy,
                kind: kind
                    .parse()
                    .map_err(|e: String| anyhow::anyhow!("--kind: {e}"))?,
                episodes,
                first_seed,
                trial_starts,
                sample,
                threads: threads.unwrap_or_else(all_cores),
                strips: strips.is_some(),
            };
            let eps = train::room::room_eval(&a)?;
            if let Some(p) = &strips {
                let size = eps
                    .first()
                    .and_then(|e| e.strip.first())
                    .map_or(0, |f| ((f.len() / 3) as f64).sqrt().round() as usize);
                train::room::write_room_strips(p, &eps, size)?;
                println!("strips: {}", p.display());
            }
            let ok: Vec<_> = eps.iter().filter(|e| e.success).collect();
            let mean = ok.iter().map(|e| e.steps).sum::<usize>() as f64 / ok.len().max(1) as f64;
            println!(
                "room-eval {} {}: {}/{} successes ({:.1}%), {} collisions, mean steps to success {:.1}, mean final distance {:.2} m",
                a.kind.name(),
                if a.trial_starts { "trial starts" } else { "tasks" },
                ok.len(),
                eps.len(),
                100.0 * ok.len() as f64 / eps.len() as f64,
                eps.iter().filter(|e| e.collided).count(),
                mean,
                eps.iter().map(|e| e.final_distance_m).sum::<f64>() / eps.len() as f64
            );
            if let Some(p) = report {
                let tmp = p.with_extension("json.tmp");
                std::fs::write(&tmp, serde_json::to_string_pretty(&eps)? + "\n")
                    .with_context(|| format!("writing {}", tmp.display()))?;
                std::fs::rename(&tmp, &p).with_context(|| format!("writing {}", p.display()))?;
            }
            Ok(())
        }
        Command::Expert {
            tasks,
            episodes,
            out,
            size,
            epsilon,
            burst,
            search,
            search_pixels,
            gaze,
            seed,
            threads,
            shard_frames,
            report,
            policy,
            beta,
            temperature,
            quiet,
        } => train::expert_cmd::expert(&train::expert_cmd::ExpertArgs {
            tasks,
            episodes,
            out,
            size,
            epsilon,
            burst,
            search,
            search_pixels,
            gaze,
            seed,
            threads: threads.unwrap_or_else(all_cores),
            shard_frames,
            report,
            policy,
            beta,
            temperature,
            quiet,
        })
        .map(|_| ()),
    }
}
