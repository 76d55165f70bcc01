//! Writes the demo goal: the mock camera's room (the simulator's car room) seen as the paper's
//! goal photos are taken, the car held up in the air looking down at the ball, and the ball's
//! exact mask from the renderer's instance ids. Output: `OUT_DIR/goal.png`, `goal_mask.png`.
//!
//! `cargo run -p runtime --example mock_goal [-- OUT_DIR [easy|hard|open]]`
//! (defaults: `configs/demo`, `easy`, the layout `--camera mock` shows).

use runtime::camera::MockCamera;
use std::path::PathBuf;
use voxel_sim::room::Layout;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("configs/demo"));
    let layout: Layout = args.next().as_deref().unwrap_or("easy").parse()?;
    std::fs::create_dir_all(&out)?;
    let (w, h) = (640, 360);
    let mut cam = MockCamera::with_layout(w, h, layout);
    let mut rgb = Vec::new();
    let mask: Vec<u8> = cam
        .render_demo_goal(&mut rgb)
        .into_iter()
        .map(|on| if on { 255 } else { 0 })
        .collect();
    let on = cam.ball_pixels();
    if on < 50 {
        return Err(format!("the ball must be in the goal view ({on} pixels)").into());
    }
    image::RgbImage::from_raw(w, h, rgb)
        .ok_or("rgb buffer size")?
        .save(out.join("goal.png"))?;
    image::GrayImage::from_raw(w, h, mask)
        .ok_or("mask buffer size")?
        .save(out.join("goal_mask.png"))?;
    println!(
        "wrote {} and goal_mask.png ({layout} layout, {on} target pixels)",
        out.join("goal.png").display()
    );
    Ok(())
}
