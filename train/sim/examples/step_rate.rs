//! Steps per second of one env and of a VecEnv: `cargo run -p voxel-sim --release --example step_rate`.
use std::time::Instant;
use voxel_sim::{Action, Env, EnvConfig, VecEnv};

fn main() {
    let mut env = Env::new(
        1,
        EnvConfig {
            mobs: 4,
            ..EnvConfig::default()
        },
    );
    let a = Action {
        forward: true,
        sprint: true,
        attack: true,
        camera: [0.0, 3.0],
        ..Action::noop()
    };
    let n = 20_000;
    let t = Instant::now();
    for _ in 0..n {
        env.step(&a);
    }
    let dt = t.elapsed().as_secs_f64();
    println!(
        "single env: {:.0} steps/s ({} chunks loaded)",
        n as f64 / dt,
        env.world.loaded_chunks()
    );

    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let seeds: Vec<u64> = (0..16).collect();
    let mut venv = VecEnv::new(&seeds, EnvConfig::default(), threads);
    let acts = vec![a; seeds.len()];
    let steps = 2_000;
    let t = Instant::now();
    for _ in 0..steps {
        venv.step(&acts);
    }
    let dt = t.elapsed().as_secs_f64();
    println!(
        "vec env ({} envs, {threads} threads): {:.0} env-steps/s",
        seeds.len(),
        (steps * seeds.len()) as f64 / dt
    );
}
