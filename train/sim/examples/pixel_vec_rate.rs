//! Env steps per second of `PixelVecEnv` (step + 224×224 RGB + ids per env) with all cores,
//! the rate a training rollout sees: `cargo run -p voxel-sim --release --example
//! pixel_vec_rate [-- ENVS THREADS]` (default 16 envs, one thread per core). `PORTABLE=1`
//! runs the renderer's portable kernels instead of its AVX2 ones (identical frames).
use std::time::Instant;
use voxel_sim::pixel_env::{ObsConfig, PixelVecEnv};
use voxel_sim::{Action, EnvConfig};

fn main() {
    let mut args = std::env::args().skip(1).map(|a| a.parse::<usize>());
    let envs = args.next().and_then(Result::ok).unwrap_or(16);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = args.next().and_then(Result::ok).unwrap_or(cores);
    // `SEED=S`: seeds S, S + 1, … (default 0).
    let seed0: u64 = std::env::var("SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let seeds: Vec<u64> = (seed0..seed0 + envs as u64).collect();
    let cfg = EnvConfig {
        mobs: 12,
        ..EnvConfig::default()
    };
    let obs = ObsConfig {
        ids: true,
        ..ObsConfig::default()
    };
    let mut v = PixelVecEnv::new(&seeds, cfg, obs, threads);
    let portable = std::env::var("PORTABLE").is_ok_and(|s| s == "1");
    for e in &mut v.envs {
        e.renderer.set_portable(portable);
    }
    let act = |i: usize, k: usize| Action {
        forward: true,
        jump: (i + k) % 9 == 0,
        camera: [0.0, if (i / 30 + k) % 2 == 0 { 3.0 } else { -3.0 }],
        ..Action::noop()
    };
    for i in 0..100 {
        let a: Vec<Action> = (0..envs).map(|k| act(i, k)).collect();
        v.step(&a);
    }
    let steps = std::env::var("STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000);
    let t = Instant::now();
    for i in 0..steps {
        let a: Vec<Action> = (0..envs).map(|k| act(i, k)).collect();
        v.step(&a);
    }
    let s = t.elapsed().as_secs_f64();
    let rate = (steps * envs) as f64 / s;
    println!(
        "{envs} envs on {threads} threads, 224x224 RGB+ID{}: {rate:.0} env steps/s ({:.0} per thread)",
        if portable { " (portable kernels)" } else { "" },
        rate / threads as f64
    );
}
