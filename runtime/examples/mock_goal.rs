//! Writes the demo goal: the mock room seen from a goal viewpoint (as if the car were held up
//! across the room, like the paper's top-down goal photos), and the ball's exact mask, from the
//! same renderer the `mock` camera uses. Output: `configs/demo/goal.png`, `goal_mask.png`.
//!
//! `cargo run -p runtime --example mock_goal [-- OUT_DIR]`

use runtime::camera::MockCamera;
use std::path::PathBuf;

fn main() {
    let out = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("configs/demo"));
    std::fs::create_dir_all(&out).unwrap();
    let mut cam = MockCamera::new(640, 360);
    // From the far corner, looking back at the ball, camera tilted down.
    let [bx, by, _] = cam.scene.ball;
    let (gx, gy) = (bx + 1.2, by - 0.8);
    let yaw = (by - gy).atan2(bx - gx);
    cam.set_pose(gx, gy, yaw, (-10f32).to_radians());
    let mut with_ball = Vec::new();
    cam.render_into(&mut with_ball);
    // The mask: the pixels that change when the ball is taken away.
    cam.scene.ball = [100.0, 100.0, -100.0];
    let mut without = Vec::new();
    cam.render_into(&mut without);
    let mask: Vec<u8> = with_ball
        .chunks_exact(3)
        .zip(without.chunks_exact(3))
        .map(|(a, b)| if a != b { 255 } else { 0 })
        .collect();
    let on = mask.iter().filter(|&&m| m != 0).count();
    assert!(on > 50, "the ball must be in the goal view ({on} pixels)");
    image::RgbImage::from_raw(640, 360, with_ball)
        .unwrap()
        .save(out.join("goal.png"))
        .unwrap();
    image::GrayImage::from_raw(640, 360, mask)
        .unwrap()
        .save(out.join("goal_mask.png"))
        .unwrap();
    println!(
        "wrote {} and goal_mask.png ({on} target pixels)",
        out.join("goal.png").display()
    );
}
