//! Frames per second of the car's room at the car camera's 640×360 (RGB + instance ids), the
//! mock camera's per-frame cost in `edge-run --camera mock`, over a sweep of poses through
//! both layouts: `cargo run -p voxel-sim --release --example room_rate`.
use std::time::Instant;
use voxel_sim::render::Renderer;
use voxel_sim::room::{car_camera, CarPose, Layout, Room};

fn main() {
    for (w, h) in [(640, 360), (224, 224)] {
        let mut r = Renderer::new(car_camera(w, h));
        let (mut rgb, mut ids) = (vec![0u8; 3 * w * h], vec![0u32; w * h]);
        let rooms = [Room::new(Layout::Easy), Room::new(Layout::Hard)];
        let pose = |i: usize| CarPose {
            x: 0.5 * (i % 7) as f64,
            y: 0.3 * (i % 5) as f64 - 0.6,
            yaw: 0.37 * i as f64,
            pitch: 0.05 * (i % 4) as f64 - 0.1,
        };
        for i in 0..20 {
            r.render_room(&rooms[i % 2], &pose(i), &mut rgb, &mut ids);
        }
        let n = 400;
        let t = Instant::now();
        for i in 0..n {
            r.render_room(&rooms[i % 2], &pose(i), &mut rgb, &mut ids);
        }
        let s = t.elapsed().as_secs_f64();
        println!(
            "room {w}x{h}: {:.0} frames/s ({:.2} ms/frame)",
            n as f64 / s,
            1e3 * s / n as f64
        );
    }
}
