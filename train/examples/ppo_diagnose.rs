//! PPO diagnostics on a batch of fragments collected with a checkpoint's policy
//! (docs/TRAINING.md §6):
//!
//! * `cargo run --release -p train --example ppo_diagnose -- CHECKPOINT TASKS LR [FRAGS]`:
//!   how far one PPO step (all fragments, one minibatch, no KL term) moves the policy, as
//!   KL(π_θ ‖ π_before) and the clip fraction on the same batch, when every trainable group
//!   moves and when only one does.
//! * `GRADCOS=K` before it: the policy gradient (no value or KL term) of K disjoint batches
//!   of FRAGS/K fragments each, and their pairwise cosines. With g = s + n per batch,
//!   cos ≈ |s|² / (|s|² + |n|²): near 0, the batch's gradient is mostly noise.
use export::model_config::ModelConfig;
use rocket_tasks::{Difficulty, Family, TaskStore};
use std::path::Path;
use tch::{nn, Device};
use train::checkpoint;
use train::model::Rocket2;
use train::rl::normalize::EwmaNormalizer;
use train::rl::ppo::{Learner, PpoConfig};
use train::rl::replay_forward::GoalBank;
use train::rl::rollout::{Rollout, RolloutConfig, TaskSampler};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

const USAGE: &str =
    "usage: ppo_diagnose CHECKPOINT TASKS LR [FRAGS] (GRADCOS=K for gradient cosines)";

fn load(cfg: &ModelConfig, w: &Path) -> Res<(nn::VarStore, Rocket2)> {
    let mut vs = nn::VarStore::new(Device::Cpu);
    let m = Rocket2::new(&vs, cfg);
    let sd = checkpoint::StateDict::read(w)?;
    checkpoint::load_into(&mut vs, &sd)?;
    Ok((vs, m))
}

fn arg<T: std::str::FromStr>(a: &[String], i: usize, what: &str) -> Res<T> {
    let s = a.get(i).ok_or_else(|| format!("missing {what}; {USAGE}"))?;
    s.parse()
        .map_err(|_| format!("{what} {s:?}: expected a number; {USAGE}").into())
}

fn main() -> Res<()> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let ck = Path::new(a.first().ok_or(USAGE)?);
    let store = TaskStore::open(Path::new(a.get(1).ok_or(USAGE)?))?;
    let lr: f64 = arg(&a, 2, "LR")?;
    let nfrag: usize = if a.len() > 3 {
        arg(&a, 3, "FRAGS")?
    } else {
        16
    };
    let k: Option<usize> = match std::env::var("GRADCOS") {
        Ok(v) => Some(
            v.parse()
                .ok()
                .filter(|&k: &usize| k >= 2 && k <= nfrag)
                .ok_or_else(|| {
                    format!("GRADCOS={v}: expected a batch count from 2 to FRAGS ({nfrag})")
                })?,
        ),
        Err(_) => None,
    };
    tch::set_num_threads(1);
    let cfg = ModelConfig::preset("rocket2-tiny")?;
    let tasks = store.tasks.clone();
    let (vs, model) = load(&cfg, ck)?;
    let (rvs, reference) = load(&cfg, ck)?;
    let diffs: Vec<(Difficulty, f64)> = Difficulty::ALL.iter().map(|&d| (d, 1.0)).collect();
    let mut sampler = TaskSampler::new(&tasks, &[(Family::Approach, 1.0)], &diffs, 2)?;
    let mut roll = Rollout::new(
        RolloutConfig {
            worker: 0,
            envs: 16,
            fragment_len: 32,
            seed: 6,
            deadline: None,
            progress_reward: 0.0,
        },
        &cfg,
        Device::Cpu,
    )?;
    let norm = EwmaNormalizer::new(0.99999);
    let mut frags = Vec::new();
    while frags.len() < nfrag {
        frags.extend(
            roll.tick(&model, Some(&reference), 0, &mut sampler, &norm)?
                .fragments,
        );
    }
    frags.truncate(nfrag);
    let rew: f32 = frags.iter().flat_map(|f| f.reward.iter()).sum();
    println!("{} fragments, reward sum {rew}", frags.len());
    let refs: Vec<_> = frags.iter().collect();
    let mut bank = GoalBank::new(&tasks, cfg.image_size());
    if let Some(k) = k {
        let (vs, model) = load(&cfg, ck)?;
        let (rvs, reference) = load(&cfg, ck)?;
        let pc = PpoConfig {
            lr: 0.0,
            epochs: 1,
            minibatch: nfrag,
            kl_coef: 0.0,
            value_coef: 0.0,
            grad_clip: 1e9,
            ..PpoConfig::default()
        };
        let mut l = Learner::new(pc, vs, model, rvs, reference)?;
        let per = nfrag / k;
        let mut grads: Vec<tch::Tensor> = Vec::new();
        for i in 0..k {
            let part: Vec<_> = refs[i * per..(i + 1) * per].to_vec();
            let r: f32 = part.iter().flat_map(|f| f.reward.iter()).sum();
            l.update(&part, &mut bank)?;
            let mut flat = Vec::new();
            let mut vars = l.vs.trainable_variables();
            vars.sort_by_key(|t| t.numel());
            for t in vars {
                let g = t.grad();
                if g.defined() {
                    flat.push(g.reshape([-1]).copy());
                } else {
                    flat.push(t.zeros_like().reshape([-1]));
                }
            }
            let g = tch::Tensor::cat(&flat, 0);
            println!(
                "batch {i}: {per} fragments, reward {r}, |g| {:.4}",
                g.norm().double_value(&[])
            );
            grads.push(g);
        }
        for i in 0..k {
            for j in i + 1..k {
                let c = (&grads[i] * &grads[j])
                    .sum(tch::Kind::Float)
                    .double_value(&[])
                    / (grads[i].norm().double_value(&[]) * grads[j].norm().double_value(&[]));
                println!("cos(g{i}, g{j}) = {c:.4}");
            }
        }
        return Ok(());
    }
    let groups = [
        "ALL",
        "final_ln.",
        "interaction.",
        "dropout_embedding",
        "view_cls_tokens",
        "pi_head.",
        "recurrent.",
        "lastlayer.",
        "view_resampler.",
        "mask_backbone.",
        "updim_",
        "value_head.",
    ];
    drop((vs, model, rvs, reference));
    for g in groups {
        let (vs, model) = load(&cfg, ck)?;
        let (rvs, reference) = load(&cfg, ck)?;
        let pc = PpoConfig {
            lr,
            epochs: 1,
            minibatch: nfrag,
            kl_coef: 0.0,
            value_lr_scale: 1.0,
            ..PpoConfig::default()
        };
        let mut l = Learner::new(pc, vs, model, rvs, reference)?;
        if g != "ALL" {
            l.opt.scale_lr("", 0.0);
            l.opt.scale_lr(g, 1.0);
        }
        let s1 = l.update(&refs, &mut bank)?;
        l.cfg.lr = 0.0;
        let s2 = l.update(&refs, &mut bank)?;
        println!(
            "{g:18} lr {lr:.0e}: KL after one step {:.4}, clip {:.3}, grad_norm {:.3}",
            s2.kl, s2.clip_frac, s1.grad_norm
        );
    }
    Ok(())
}
