//! PPO learns: the pipeline in miniature, as the paper runs it. A policy pre-trained by
//! imitation is post-trained with PPO (KL anchor, fragments, replay, tBPTT) on toy approach
//! tasks in the flat world with the target in view, and its on-policy success rises.
//!
//! The imitation set is the scripted expert on *near* toy tasks (the block 4–7 blocks ahead,
//! within 15° of the heading, so it is in view from the first frame). A short imitation run
//! (100 steps) makes a policy that heads for the block but wanders when its actions are
//! sampled: with a 20-step limit (the expert needs ~14) it succeeds about half the time. PPO
//! on the same kind of tasks must sharpen it: the run's rolling success (sampled actions, the
//! last 100 episodes) has to rise from the imitation policy's level by a stated margin to a
//! stated floor within a fixed budget of iterations. docs/TRAINING.md §6 has the runs that
//! set the numbers.

use rocket_tasks::toy::ToyConfig;
use std::path::Path;
use tch::Device;
use train::cli::toy_tasks;
use train::expert_cmd::{expert, ExpertArgs};
use train::il::{self, IlOptions};
use train::rl::run::{run, RlArgs, RlConfig};

/// A toy approach store through `rocket-train synth --toy`'s own code.
fn toy_store(dir: &Path, count: u64, seed: u64, time_limit: u32) {
    let d = ToyConfig::default();
    toy_tasks(count, seed, time_limit, d.distance, d.max_angle, dir).unwrap();
}

const IL_STEPS: u64 = 100;
/// The rolling success, averaged over the last 5 iterations, must end at least this high …
const FLOOR: f64 = 0.58;
/// … and at least this far above its average over iterations 2–4 (the imitation policy's
/// level: those 100-odd episodes were acted by policy versions 0–3).
const MARGIN: f64 = 0.07;
const RL_CONFIG: &str = r#"
model = "rocket2-tiny"
iterations = 60
envs = 16
fragment_len = 32
fragments_per_update = 32
checkpoint_every = 20
seed = 2
# Resets (a world each) run on a thread per env; a tick waits at most this long for them.
# Lockstep resets would make the run reproducible but 5× slower with 20-step episodes.
batch_deadline_ms = 20

[ppo]
# lr 1e-4 with a KL anchor of 0.05 rises steadily; lr 3e-4 without the anchor rose faster in
# four runs of five but stayed flat in the fifth (docs/TRAINING.md §6), too often for CI.
lr = 1e-4
minibatch = 8
epochs = 2
context = 16
kl_coef = 0.05
value_lr_scale = 10.0

[replay]
capacity = 128
max_staleness = 2
max_reuse = 2
"#;

#[test]
fn ppo_from_imitation_raises_toy_success() {
    tch::set_num_threads(2);
    tch::manual_seed(0);
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let demo_tasks = d.join("near");
    toy_store(&demo_tasks, 64, 1, 60);
    // The same kind of tasks (other seeds), with a limit that leaves ~6 steps of slack.
    let rl_tasks = d.join("near-20");
    toy_store(&rl_tasks, 64, 21, 20);

    // 1. Demonstrations.
    let demos = d.join("demos");
    let tally = expert(&ExpertArgs {
        tasks: demo_tasks,
        episodes: 128,
        out: demos.clone(),
        epsilon: 0.03,
        search: true,
        seed: 3,
        threads: 2,
        quiet: true,
        ..ExpertArgs::default()
    })
    .unwrap();
    let r = tally.report();
    assert!(
        r.overall.success >= 0.9,
        "the expert on near toy tasks: {:?}",
        r.overall
    );

    // 2. Imitation, short.
    let il_run = d.join("il");
    il::train(
        &IlOptions {
            data: vec![demos],
            out: il_run.clone(),
            steps: IL_STEPS,
            batch: 8,
            seq_len: 32,
            lr: 3e-4,
            warmup: 50,
            log_every: 10,
            val_every: IL_STEPS,
            checkpoint_every: IL_STEPS,
            val_windows: 8,
            seed: 1,
            quiet: true,
            ..IlOptions::default()
        },
        false,
    )
    .unwrap();

    // 3. PPO from the imitation checkpoint, in process.
    let config: RlConfig = toml::from_str(RL_CONFIG).unwrap();
    config.validate().unwrap();
    let history = run(&RlArgs {
        config,
        init: il_run.join("checkpoint.safetensors"),
        tasks: rl_tasks,
        out: d.join("rl"),
        resume: false,
        device: Device::Cpu,
        quiet: true,
        worker_exe: None,
        net: None,
    })
    .unwrap();

    let curve: Vec<String> = history
        .iter()
        .map(|m| format!("{}:{:.2}/{:.2}", m.iteration, m.success, m.update.entropy))
        .collect();
    eprintln!("iteration:success/entropy {}", curve.join(" "));
    assert_eq!(history.len(), 60);
    let mean = |ms: &[train::rl::run::IterationMetrics]| {
        ms.iter().map(|m| m.success).sum::<f64>() / ms.len() as f64
    };
    assert!(
        history[1].episodes >= 50,
        "{} episodes by iteration 2",
        history[1].episodes
    );
    let first = mean(&history[1..4]);
    let last = mean(&history[55..]);
    assert!(
        last >= FLOOR && last >= first + MARGIN,
        "rolling success {first:.3} (iterations 2–4) → {last:.3} (56–60): expected ≥ {FLOOR} \
         and ≥ +{MARGIN}"
    );
    let last = history.last().unwrap();
    // Sharper, not merely luckier: the policy's entropy fell by 0.3 nats or more.
    assert!(
        last.update.entropy < history[0].update.entropy - 0.3,
        "entropy {:.2} → {:.2}",
        history[0].update.entropy,
        last.update.entropy
    );
    assert_eq!(
        history.iter().map(|m| m.update.skipped).sum::<u32>(),
        0,
        "no minibatch skipped"
    );
}
