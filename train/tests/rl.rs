//! RL post-training at test size: the memory stored once per fragment is exact. A rollout
//! worker acts with the policy step by step; the trainer rebuilds every fragment's inputs
//! and replays it in context chunks from its stored first-step memory, and gets the same
//! log-probabilities and values the worker acted with, across episode starts inside
//! fragments, truncations and chunk boundaries, with and without the previous-action input.

use export::model_config::ModelConfig;
use rocket_tasks::{synthesize, Difficulty, Family, SynthConfig};
use tch::{nn, Device, Kind, Tensor};
use train::model::Rocket2;
use train::rl::fragment::{Fragment, DONE, FIRST, TRUNCATED};
use train::rl::normalize::EwmaNormalizer;
use train::rl::replay_forward::{chunk, chunk_cross, forward_chunk, initial_state, GoalBank};
use train::rl::rollout::{Rollout, RolloutConfig, TaskSampler};

/// libtorch's generator is global to the process, and the test harness runs this file's
/// tests on parallel threads: without this lock one test's `manual_seed` and the weights it
/// then draws interleave with another's, and which model a test gets depends on timing.
static TORCH_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn torch_rng() -> std::sync::MutexGuard<'static, ()> {
    TORCH_RNG.lock().unwrap_or_else(|e| e.into_inner())
}

fn config(prev_action: bool) -> ModelConfig {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../configs/models/rocket2-tiny.toml"
    ))
    .unwrap();
    let text = text.replace(
        "use_prev_action = false",
        &format!("use_prev_action = {prev_action}"),
    );
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.toml");
    std::fs::write(&p, text).unwrap();
    let c = ModelConfig::preset_or_file(p.to_str().unwrap()).unwrap();
    assert_eq!(c.use_prev_action(), prev_action);
    c
}

/// Replays `refs` as one batch in chunks of `ctx` steps from their stored memories and
/// returns the largest difference to what the worker stored (log-probs of both heads and the
/// value); panics past 1e-4.
fn replay_worst(
    model: &Rocket2,
    refs: &[&Fragment],
    bank: &mut GoalBank,
    norm: &EwmaNormalizer,
    len: usize,
    ctx: usize,
) -> f32 {
    let _g = tch::no_grad_guard();
    let mut state = initial_state(refs, Device::Cpu, Kind::Float).unwrap();
    let mut worst = 0f32;
    let mut t0 = 0;
    while t0 < len {
        let c = ctx.min(len - t0);
        let ch = chunk(refs, t0, c, Device::Cpu).unwrap();
        let cross = chunk_cross(model, &ch, bank).unwrap();
        let o = forward_chunk(model, &ch, &cross, &mut state);
        let lb = o
            .buttons_logp
            .gather(-1, &ch.buttons.unsqueeze(-1), false)
            .squeeze_dim(-1);
        let lc = o
            .camera_logp
            .gather(-1, &ch.camera.unsqueeze(-1), false)
            .squeeze_dim(-1);
        let lb: Vec<f32> = Vec::try_from(lb.reshape([-1])).unwrap();
        let lc: Vec<f32> = Vec::try_from(lc.reshape([-1])).unwrap();
        let vp: Vec<f32> = Vec::try_from(o.vpred.reshape([-1])).unwrap();
        for (i, f) in refs.iter().enumerate() {
            for j in 0..c {
                let t = t0 + j;
                let k = i * c + j;
                let d = [
                    (lb[k] - f.logp[2 * t]).abs(),
                    (lc[k] - f.logp[2 * t + 1]).abs(),
                    (norm.denormalize(vp[k]) - f.value[t]).abs(),
                ];
                for x in d {
                    worst = worst.max(x);
                }
                assert!(
                    d.iter().all(|&x| x < 1e-4),
                    "{} step {t}: {d:?}",
                    f.key.id()
                );
            }
        }
        t0 += c;
    }
    worst
}

/// `n` synthesized tasks of the families `mix` (equal weights) from `seed`, task `i` with the
/// time limit `limit(i)` (`None`: the synthesizer's).
fn tasks_of(
    seed: u64,
    mix: &[Family],
    n: usize,
    limit: impl Fn(usize) -> Option<u32>,
) -> Vec<rocket_tasks::Task> {
    let config_s = SynthConfig {
        seed,
        mix: mix.iter().map(|&f| (f, 1.0)).collect(),
        ..SynthConfig::default()
    };
    let (mut tasks, _) = synthesize(&config_s, n as u64, 2, &()).unwrap();
    for (i, t) in tasks.iter_mut().enumerate() {
        if let Some(l) = limit(i) {
            t.time_limit = l;
        }
    }
    tasks
}

/// Ticks `roll` (policy version 0) until it has cut at least `n` fragments.
fn fragments(
    roll: &mut Rollout,
    model: &Rocket2,
    reference: Option<&Rocket2>,
    sampler: &mut TaskSampler,
    norm: &EwmaNormalizer,
    n: usize,
) -> Vec<Fragment> {
    let mut frags = Vec::new();
    while frags.len() < n {
        frags.extend(
            roll.tick(model, reference, 0, sampler, norm)
                .unwrap()
                .fragments,
        );
    }
    frags
}

#[test]
fn replaying_a_fragment_from_its_stored_memory_reproduces_the_worker() {
    let _rng = torch_rng();
    // Short episodes: truncations and episode starts fall inside fragments.
    let tasks = tasks_of(21, &[Family::Approach, Family::Break], 6, |i| {
        Some(5 + 3 * i as u32)
    });
    // Lockstep with and without the previous-action input; the asynchronous queue with a
    // zero deadline (ticks run on whichever envs are ready); and the queue with a deadline
    // of 5 ms and one env whose steps now and then take 60 ms longer (ticks run without
    // it while its step is still running).
    let ms = std::time::Duration::from_millis;
    for (prev, deadline, slow) in [
        (false, None, false),
        (true, None, false),
        (false, Some(std::time::Duration::ZERO), false),
        (false, Some(ms(5)), true),
    ] {
        let cfg = config(prev);
        tch::manual_seed(3);
        let vs = nn::VarStore::new(Device::Cpu);
        let model = Rocket2::new(&vs, &cfg);
        // A value head that says something, so the stored values are not all one number.
        tch::no_grad(|| {
            for (name, mut t) in vs.variables() {
                if name.starts_with("value") {
                    t.copy_(&(Tensor::randn(t.size(), (Kind::Float, Device::Cpu)) * 0.3));
                }
            }
        });
        let mut norm = EwmaNormalizer::new(0.99);
        norm.update(&[0.5, 2.0, -1.0]);
        let diffs: Vec<(Difficulty, f64)> = Difficulty::ALL.iter().map(|&d| (d, 1.0)).collect();
        let mut sampler = TaskSampler::new(
            &tasks,
            &[(Family::Approach, 1.0), (Family::Break, 1.0)],
            &diffs,
            9,
        )
        .unwrap();
        let len = 10;
        let mut roll = Rollout::new(
            RolloutConfig {
                worker: 2,
                envs: 3,
                fragment_len: len,
                seed: 4,
                deadline,
                progress_reward: 0.0,
            },
            &cfg,
            Device::Cpu,
        )
        .unwrap();
        let mut frags: Vec<Fragment> = Vec::new();
        let (mut episodes, mut ticks, mut partial, mut waited) = (0, 0, 0, 0);
        while ticks < 48 || (deadline.is_some() && (frags.len() < 9 || episodes < 6)) {
            assert!(
                ticks < 4000,
                "{} fragments, {episodes} episodes",
                frags.len()
            );
            if slow && ticks % 10 == 3 {
                roll.inject_delay(1, ms(60));
            }
            let out = roll.tick(&model, None, 7, &mut sampler, &norm).unwrap();
            episodes += out.episodes.len();
            partial += usize::from(out.acted < 3);
            waited += usize::from(out.waiting_steps > 0);
            assert!(out.acted + out.waiting_steps + out.waiting_resets <= 3);
            frags.extend(out.fragments);
            ticks += 1;
        }
        if deadline.is_none() {
            assert_eq!(partial, 0, "lockstep: every tick runs every env");
            assert_eq!(waited, 0, "lockstep: no tick runs before every step is in");
        } else {
            assert!(
                partial > 0,
                "with a deadline some tick runs without a resetting or stepping env"
            );
        }
        if slow {
            assert!(
                waited > 0,
                "some tick runs while the slow env's step is still running"
            );
        }
        assert!(frags.len() >= 9, "{} fragments", frags.len());
        assert!(episodes >= 6, "{episodes} episodes");
        let flags: Vec<u8> = frags.iter().flat_map(|f| f.flags.iter().copied()).collect();
        assert!(
            frags
                .iter()
                .any(|f| f.flags[1..].iter().any(|&x| x & FIRST != 0)),
            "an episode starts inside a fragment"
        );
        assert!(flags.iter().any(|&x| x & TRUNCATED != 0), "a truncation");
        // Every truncated step has its final observation's value; others none.
        for f in &frags {
            assert_eq!(f.len(), len);
            assert_eq!(f.version, 7);
            for t in 0..len {
                assert_eq!(
                    f.flags[t] & TRUNCATED != 0,
                    f.trunc_value[t] != 0.0,
                    "{} step {t}",
                    f.key.id()
                );
                assert!(f.flags[t] & DONE == 0 || f.flags[t] & TRUNCATED == 0);
            }
        }
        // Consecutive fragments of one env have consecutive sequence numbers.
        for e in 0..3u32 {
            let seqs: Vec<u64> = frags
                .iter()
                .filter(|f| f.key.env == e)
                .map(|f| f.key.seq)
                .collect();
            assert_eq!(seqs, (0..seqs.len() as u64).collect::<Vec<_>>());
        }
        // The trainer's replay: all fragments as one batch, chunks of 4, 4, 2 steps.
        let mut bank = GoalBank::new(&tasks, cfg.image_size());
        let refs: Vec<&Fragment> = frags.iter().collect();
        let _g = tch::no_grad_guard();
        let worst = replay_worst(&model, &refs, &mut bank, &norm, len, 4);
        println!(
            "prev-action {prev}, deadline {deadline:?}, slow env {slow}: {} fragments replayed \
             ({partial} of {ticks} ticks without every env, {waited} while a step ran), \
             worst |Δ| {worst:.2e}",
            refs.len()
        );
        // The replay is not trivially equal: dropping the stored memory changes the result.
        let mut blank = train::model::PolicyState::initial(&cfg, refs.len(), Device::Cpu);
        let ch = chunk(&refs, 0, 4, Device::Cpu).unwrap();
        let cross = chunk_cross(&model, &ch, &mut bank).unwrap();
        let o = forward_chunk(&model, &ch, &cross, &mut blank);
        let lb: Vec<f32> = Vec::try_from(
            o.buttons_logp
                .gather(-1, &ch.buttons.unsqueeze(-1), false)
                .reshape([-1]),
        )
        .unwrap();
        let off = refs
            .iter()
            .enumerate()
            .flat_map(|(i, f)| (0..4).map(move |j| (i, j, f)))
            .map(|(i, j, f)| (lb[i * 4 + j] - f.logp[2 * j]).abs())
            .fold(0f32, f32::max);
        assert!(
            off > 1e-3,
            "without the stored memory the logits should differ (max |Δ| {off})"
        );
    }
}

/// One PPO update moves probability towards the actions with positive advantage and away
/// from the others, keeps the frozen parts frozen, and the KL to the reference becomes
/// positive once the policy has moved.
#[test]
fn a_ppo_update_follows_the_advantages() {
    let _rng = torch_rng();
    use train::rl::ppo::{advantages, Learner, PpoConfig};
    let tasks = tasks_of(8, &[Family::Approach], 4, |_| Some(12));
    let cfg = config(false);
    tch::manual_seed(5);
    let vs = nn::VarStore::new(Device::Cpu);
    let model = Rocket2::new(&vs, &cfg);
    let mut ref_vs = nn::VarStore::new(Device::Cpu);
    let reference = Rocket2::new(&ref_vs, &cfg);
    ref_vs.copy(&vs).unwrap();
    let view_before = vs.variables()["view_backbone.model.patch_embed.proj.weight"].copy();
    // Every aux head tensor, by name (the variables map has no order).
    let aux = |vs: &nn::VarStore| -> Vec<(String, Tensor)> {
        let mut v: Vec<(String, Tensor)> = vs
            .variables()
            .into_iter()
            .filter(|(n, _)| n.starts_with("aux_vis_head"))
            .map(|(n, t)| (n, t.copy()))
            .collect();
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    };
    let aux_before = aux(&vs);
    assert!(!aux_before.is_empty());
    let norm = EwmaNormalizer::new(0.99);
    let diffs: Vec<(Difficulty, f64)> = Difficulty::ALL.iter().map(|&d| (d, 1.0)).collect();
    let mut sampler = TaskSampler::new(&tasks, &[(Family::Approach, 1.0)], &diffs, 2).unwrap();
    let mut roll = Rollout::new(
        RolloutConfig {
            worker: 0,
            envs: 4,
            fragment_len: 16,
            seed: 6,
            deadline: None,
            progress_reward: 0.0,
        },
        &cfg,
        Device::Cpu,
    )
    .unwrap();
    let mut frags = fragments(&mut roll, &model, Some(&reference), &mut sampler, &norm, 8);
    // A synthetic reward: +1 for every step whose camera class is below the middle, −1 else.
    for f in &mut frags {
        for t in 0..f.len() {
            f.reward[t] = if f.camera[t] < 60 { 1.0 } else { -1.0 };
        }
        assert!(!f.ref_memory.is_empty());
    }
    let refs: Vec<&Fragment> = frags.iter().collect();
    let adv = advantages(&refs, 0.9, 0.9, false);
    let mut bank = GoalBank::new(&tasks, cfg.image_size());
    let score = |model: &Rocket2, bank: &mut GoalBank| -> f64 {
        // Σ advantage · log π(a) over every step (from stored memory).
        let _g = tch::no_grad_guard();
        let mut state = initial_state(&refs, Device::Cpu, Kind::Float).unwrap();
        let ch = chunk(&refs, 0, 16, Device::Cpu).unwrap();
        let cross = chunk_cross(model, &ch, bank).unwrap();
        let o = forward_chunk(model, &ch, &cross, &mut state);
        let lp =
            train::rl::loss::action_logp(&o.buttons_logp, &o.camera_logp, &ch.buttons, &ch.camera);
        // Centred, as the learner normalises them: PPO raises Σ (A − Ā)·log π, and with
        // Ā ≠ 0 the raw Σ A·log π also moves with the overall log-probability.
        let a: Vec<f32> = adv.iter().flat_map(|(a, _)| a.iter().copied()).collect();
        let mean = a.iter().sum::<f32>() / a.len() as f32;
        let a: Vec<f32> = a.iter().map(|x| x - mean).collect();
        (lp.reshape([-1]) * Tensor::from_slice(&a))
            .sum(Kind::Float)
            .double_value(&[])
    };
    let before = score(&model, &mut bank);
    let cfgp = PpoConfig {
        gamma: 0.9,
        lambda: 0.9,
        // Small enough that the first update does not overshoot: with the visual path
        // trainable, Adam's first step at 3e-4 moved the policy by a KL of ~0.6.
        lr: 1e-4,
        context: 8,
        minibatch: 8,
        ..PpoConfig::default()
    };
    let mut learner = Learner::new(cfgp, vs, model, ref_vs, reference).unwrap();
    let s1 = learner.update(&refs, &mut bank).unwrap();
    assert_eq!(s1.skipped, 0);
    assert!(
        s1.kl.abs() < 1e-6,
        "the first minibatch starts at the reference: KL {}",
        s1.kl
    );
    let s2 = learner.update(&refs, &mut bank).unwrap();
    let after = score(&learner.model, &mut bank);
    println!(
        "Σ (A − Ā)·logπ {before:.3} → {after:.3}; KL {:.2e} → {:.2e}; clip {:.3}",
        s1.kl, s2.kl, s2.clip_frac
    );
    assert!(after > before + 1.0, "Σ (A − Ā)·logπ {before} → {after}");
    assert!(
        s2.kl > 1e-5,
        "the policy moved from the reference: KL {}",
        s2.kl
    );
    assert!((s2.kl_coef - 0.2 * 0.9995).abs() < 1e-12 && learner.iteration == 2);
    let vars = learner.vs.variables();
    assert!(
        vars["view_backbone.model.patch_embed.proj.weight"].equal(&view_before),
        "the view backbone is frozen"
    );
    for ((n, a), (_, b)) in aux(&learner.vs).iter().zip(&aux_before) {
        assert!(a.equal(b), "the aux head is frozen: {n} changed");
    }
}

/// An env that panics mid-fragment is rebuilt; its partial fragment is dropped (and its
/// sequence number skipped), and every other env's fragments are whole and still replay
/// exactly.
#[test]
fn an_env_panic_loses_no_other_envs_data() {
    let _rng = torch_rng();
    let tasks = tasks_of(13, &[Family::Approach], 4, |_| None);
    let cfg = config(false);
    tch::manual_seed(7);
    let vs = nn::VarStore::new(Device::Cpu);
    let model = Rocket2::new(&vs, &cfg);
    let norm = EwmaNormalizer::new(0.99);
    let diffs: Vec<(Difficulty, f64)> = Difficulty::ALL.iter().map(|&d| (d, 1.0)).collect();
    let mut sampler = TaskSampler::new(&tasks, &[(Family::Approach, 1.0)], &diffs, 1).unwrap();
    let len = 8;
    let mut roll = Rollout::new(
        RolloutConfig {
            worker: 0,
            envs: 3,
            fragment_len: len,
            seed: 2,
            deadline: None,
            progress_reward: 0.0,
        },
        &cfg,
        Device::Cpu,
    )
    .unwrap();
    let mut frags: Vec<Fragment> = Vec::new();
    let (mut failures, mut dropped) = (0, 0);
    for tick in 0..41 {
        if tick == 13 {
            roll.inject_fault(1); // 5 steps into env 1's second fragment
        }
        let out = roll.tick(&model, None, 0, &mut sampler, &norm).unwrap();
        failures += out.failures;
        dropped += out.dropped_steps;
        frags.extend(out.fragments);
    }
    assert_eq!(failures, 1);
    assert_eq!(dropped, 5, "the partial fragment's steps");
    let seqs = |e: u32| -> Vec<u64> {
        frags
            .iter()
            .filter(|f| f.key.env == e)
            .map(|f| f.key.seq)
            .collect()
    };
    // Envs 0 and 2: a fragment every 8 ticks (emitted the tick after), none lost.
    assert_eq!(seqs(0), vec![0, 1, 2, 3, 4]);
    assert_eq!(seqs(2), vec![0, 1, 2, 3, 4]);
    // Env 1: fragment 1 dropped at the fault; it restarts with a new episode at once.
    assert_eq!(seqs(1), vec![0, 2, 3, 4]);
    let restart = frags
        .iter()
        .find(|f| f.key.env == 1 && f.key.seq == 2)
        .unwrap();
    assert!(
        restart.flags[0] & FIRST != 0,
        "the rebuilt env starts a new episode"
    );
    let refs: Vec<&Fragment> = frags.iter().collect();
    let mut bank = GoalBank::new(&tasks, cfg.image_size());
    let worst = replay_worst(&model, &refs, &mut bank, &norm, len, 8);
    println!(
        "{} fragments after the fault replay within {worst:.1e}",
        refs.len()
    );
}

/// `[reward] progress`: the rollout adds `progress · (d − d')` to a step's outcome reward,
/// d and d' the eye-to-target distance before and after the step (clamped to ±1 block a
/// step). Two lockstep rollouts of one seed and model, with and without it, take the same
/// actions; the difference of their rewards is checked against the distances of an
/// independent replay of each env's episodes in a fresh `TaskEnv`.
#[test]
fn the_progress_reward_is_the_distance_closed_on_the_target() {
    let _rng = torch_rng();
    use rocket_tasks::vpt::from_env;
    use rocket_tasks::TaskEnv;
    use voxel_sim::pixel_env::ObsConfig;
    let tasks = tasks_of(12, &[Family::Approach, Family::MeleeHunt], 6, |_| Some(24));
    let cfg = config(false);
    tch::manual_seed(9);
    let vs = nn::VarStore::new(Device::Cpu);
    let model = Rocket2::new(&vs, &cfg);
    let norm = EwmaNormalizer::new(0.99);
    let diffs: Vec<(Difficulty, f64)> = Difficulty::ALL.iter().map(|&d| (d, 1.0)).collect();
    let mix = [(Family::Approach, 1.0), (Family::MeleeHunt, 1.0)];
    let collect = |progress: f32| -> Vec<Fragment> {
        let mut sampler = TaskSampler::new(&tasks, &mix, &diffs, 3).unwrap();
        let mut roll = Rollout::new(
            RolloutConfig {
                worker: 0,
                envs: 2,
                fragment_len: 12,
                seed: 5,
                deadline: None,
                progress_reward: progress,
            },
            &cfg,
            Device::Cpu,
        )
        .unwrap();
        let mut frags = fragments(&mut roll, &model, None, &mut sampler, &norm, 8);
        frags.truncate(8);
        frags
    };
    let c = 0.5f32;
    let (plain, shaped) = (collect(0.0), collect(c));
    let mut env = TaskEnv::new(ObsConfig {
        width: cfg.image_size(),
        height: cfg.image_size(),
        ids: false,
    });
    let (mut moved, mut checked) = (0usize, 0usize);
    for e in 0..2u32 {
        let of = |fs: &[Fragment]| -> Vec<Fragment> {
            let mut v: Vec<Fragment> = fs.iter().filter(|f| f.key.env == e).cloned().collect();
            v.sort_by_key(|f| f.key.seq);
            v
        };
        let (p, s) = (of(&plain), of(&shaped));
        assert_eq!(p.len(), s.len());
        for (fp, fs) in p.iter().zip(&s) {
            assert_eq!(
                fp.buttons, fs.buttons,
                "the shaping does not change the actions"
            );
            assert_eq!(fp.camera, fs.camera);
            assert_eq!(fp.flags, fs.flags);
            for t in 0..fs.len() {
                if fs.flags[t] & FIRST != 0 {
                    let task = tasks.iter().find(|x| x.id as i64 == fs.task_id[t]).unwrap();
                    env.reset(task).unwrap();
                }
                if fp.key.seq == 0 && t == 0 {
                    assert!(fs.flags[0] & FIRST != 0);
                }
                let a = export::vpt::AgentAction {
                    buttons: fs.buttons[t] as u16,
                    camera: fs.camera[t] as u8,
                };
                let before = env.target_distance();
                let step = env.step(&from_env(&export::vpt::agent_to_env(&a))).1;
                let closed = match (before, env.target_distance()) {
                    (Some(x), Some(y)) => (x - y).clamp(-1.0, 1.0) as f32,
                    _ => 0.0,
                };
                assert_eq!(
                    fp.reward[t], step.reward,
                    "the replay reproduces the outcome"
                );
                let got = fs.reward[t] - fp.reward[t];
                assert!(
                    (got - c * closed).abs() < 1e-5,
                    "env {e} seq {} step {t}: shaped − plain = {got}, expected {}",
                    fs.key.seq,
                    c * closed
                );
                assert!(got.abs() <= c + 1e-6);
                moved += usize::from(closed.abs() > 1e-3);
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 8 * 12);
    assert!(
        moved > 10,
        "the agent moved relative to its target on {moved} steps"
    );
}
