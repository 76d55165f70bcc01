//! Env steps per second on one core with a 224×224 RGB + instance-id frame per step:
//! `cargo run -p voxel-sim --release --example render_rate`.
use std::time::Instant;
use voxel_sim::render::{Camera, Renderer, View};
use voxel_sim::worldgen::SEA_LEVEL;
use voxel_sim::{Action, Biome, Env, EnvConfig};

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
            let view = View::of_body(&env.player.body);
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

    // Render alone, turning on the spot at a dry column of each biome (meshes warm after
    // the first turn): the spread between biomes shows the cost of face count.
    for biome in Biome::ALL {
        let found = (0..200)
            .flat_map(|i| (0..200).map(move |j| (i * 16 - 1600, j * 16 - 1600)))
            .find(|&(x, z)| {
                env.world.biome_at(x, z) == biome && env.world.top_y(x, z) > SEA_LEVEL + 1
            });
        let Some((x, z)) = found else { continue };
        let y = env.world.top_y(x, z) as f64 + 1.0;
        env.teleport(x as f64 + 0.5, y, z as f64 + 0.5, 0.0, 5.0);
        let frames = 360;
        let mut view = View::of_body(&env.player.body);
        for _ in 0..frames / 4 {
            view.yaw += 4.0;
            r.render(&env.world, &view, &env.mobs, &mut rgb, &mut ids);
        }
        let t = Instant::now();
        for _ in 0..frames {
            view.yaw += 1.0;
            r.render(&env.world, &view, &env.mobs, &mut rgb, &mut ids);
        }
        let dt = t.elapsed().as_secs_f64();
        println!(
            "  render only, {biome:?}: {:.0} frames/s ({:.2} ms/frame)",
            frames as f64 / dt,
            1e3 * dt / frames as f64
        );
    }
}
