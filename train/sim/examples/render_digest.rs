//! A digest of many rendered frames, to check that a renderer change is bit-exact: run it
//! before and after (`cargo run -p voxel-sim --release --example render_digest`) and compare
//! the printed lines. It covers generated worlds at 224×224 and 64×64 (terrain, trees, water,
//! passive and hostile mobs, arrows, block edits, looking up, level and down, turning) and
//! the car's room at 640×360 (the ball is a sphere drawn per pixel). Every frame's RGB and
//! ids go into one FNV-1a hash per part.
use voxel_sim::render::{Camera, Renderer, View};
use voxel_sim::rng::Rng;
use voxel_sim::room::{car_camera, CarPose, Layout, Room};
use voxel_sim::{Action, Block, Env, EnvConfig, Item};

fn fnv(h: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *h ^= b as u64;
        *h = h.wrapping_mul(0x0100_0000_01b3);
    }
}

fn ids_bytes(ids: &[u32]) -> Vec<u8> {
    ids.iter().flat_map(|i| i.to_le_bytes()).collect()
}

fn worlds(w: usize, h: usize, seeds: u64, steps: usize) -> u64 {
    let mut digest = 0xcbf2_9ce4_8422_2325u64;
    let config = EnvConfig {
        mobs: 12,
        hostile_mobs: 3,
        ..EnvConfig::default()
    };
    for seed in 0..seeds {
        let mut env = Env::new(seed, config);
        env.give(Item::Bow, 1);
        env.give(Item::Block(Block::Planks), 64);
        env.give(Item::Arrow, 64);
        let mut r = Renderer::new(Camera::minerl(w, h));
        let (mut rgb, mut ids) = (vec![0u8; 3 * w * h], vec![0u32; w * h]);
        let mut rng = Rng::new(seed ^ 0x5eed);
        for i in 0..steps {
            let mut hotbar = [false; 9];
            hotbar[(i / 40) % 2] = i % 40 == 0;
            let a = Action {
                forward: rng.below(4) != 0,
                jump: rng.below(8) == 0,
                attack: rng.below(4) == 0,
                use_: rng.below(6) == 0,
                hotbar,
                camera: [
                    rng.range_f64(-8.0, 8.0) as f32,
                    rng.range_f64(-20.0, 20.0) as f32,
                ],
                ..Action::noop()
            };
            env.step(&a);
            let view = View::of_body(&env.player.body);
            r.render_with_arrows(
                &env.world,
                &view,
                &env.mobs,
                env.projectiles(),
                &mut rgb,
                &mut ids,
            );
            fnv(&mut digest, &rgb);
            fnv(&mut digest, &ids_bytes(&ids));
        }
    }
    digest
}

fn rooms() -> u64 {
    let mut digest = 0xcbf2_9ce4_8422_2325u64;
    let (w, h) = (640, 360);
    let mut r = Renderer::new(car_camera(w, h));
    let (mut rgb, mut ids) = (vec![0u8; 3 * w * h], vec![0u32; w * h]);
    let rooms = [Room::new(Layout::Easy), Room::new(Layout::Hard)];
    for i in 0..60 {
        let pose = CarPose {
            x: 0.5 * (i % 7) as f64,
            y: 0.3 * (i % 5) as f64 - 0.6,
            yaw: 0.37 * i as f64,
            pitch: 0.05 * (i % 4) as f64 - 0.1,
        };
        r.render_room(&rooms[i % 2], &pose, &mut rgb, &mut ids);
        fnv(&mut digest, &rgb);
        fnv(&mut digest, &ids_bytes(&ids));
    }
    digest
}

fn main() {
    println!("worlds 224x224: {:016x}", worlds(224, 224, 6, 150));
    println!("worlds 64x64:   {:016x}", worlds(64, 64, 6, 300));
    println!("rooms 640x360:  {:016x}", rooms());
}
