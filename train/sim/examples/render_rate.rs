//! Env steps per second on one core with a 224×224 RGB + instance-id frame per step:
//! `cargo run -p voxel-sim --release --example render_rate`.
use std::time::Instant;
use voxel_sim::render::{Camera, Renderer};
use voxel_sim::{Action, Env, EnvConfig};

fn main() {
    let mut env = Env::new(
        3,
        EnvConfig {
            mobs: 12,
            ..EnvConfig::default()
        },
    );
    let mut r = Renderer::new(Camera::minerl(224, 224));
    let n = 224 * 224;
    let (mut rgb, mut ids) = (vec![0u8; 3 * n], vec![0u32; n]);
    let mut rng = voxel_sim::rng::Rng::new(1);
    let mut act = Action::noop();
    let mut run = |steps: usize, env: &mut Env, r: &mut Renderer| {
        for i in 0..steps {
            // Walk and look around: a new heading and pitch sweep every 40 ticks.
            if i % 40 == 0 {
                act = Action {
                    forward: true,
                    sprint: rng.below(2) == 0,
                    jump: true,
                    camera: [
                        rng.range_f64(-1.5, 1.5) as f32,
                        rng.range_f64(-6.0, 6.0) as f32,
                    ],
                    ..Action::noop()
                };
            }
            env.step(&act);
            let view = voxel_sim::render::View::of_body(&env.player.body);
            r.render(&env.world, &view, &env.mobs, &mut rgb, &mut ids);
        }
    };
    run(100, &mut env, &mut r);
    let steps = 3000;
    let t = Instant::now();
    run(steps, &mut env, &mut r);
    let dt = t.elapsed().as_secs_f64();
    println!(
        "224x224 RGB+ID, {} mobs, render distance {} chunks: {:.0} env steps/s on one core",
        env.mobs.len(),
        r.render_distance,
        steps as f64 / dt
    );
}
