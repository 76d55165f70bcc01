#![allow(dead_code)]
use voxel_sim::{Action, Env, EnvConfig};

/// A flat-world env with the player standing still at (0.5, 4, 0.5), facing +z.
pub fn flat_env() -> Env {
    let mut env = Env::new(0, EnvConfig::flat());
    env.teleport(0.5, 4.0, 0.5, 0.0, 0.0);
    for _ in 0..3 {
        env.step(&Action::noop());
    }
    assert!(env.player.body.on_ground);
    assert!((env.player.body.pos[1] - 4.0).abs() < 1e-9);
    env
}

/// Horizontal distance covered in `measure` ticks after `warmup` ticks of holding `a`.
pub fn distance(a: Action, warmup: usize, measure: usize) -> f64 {
    let mut env = flat_env();
    for _ in 0..warmup {
        env.step(&a);
    }
    let p0 = env.player.body.pos;
    for _ in 0..measure {
        env.step(&a);
    }
    let p1 = env.player.body.pos;
    ((p1[0] - p0[0]).powi(2) + (p1[2] - p0[2]).powi(2)).sqrt()
}
