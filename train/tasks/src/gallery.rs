//! Contact sheets of a task store, one PNG per family × difficulty: each row is one task —
//! the goal view O_g with its mask M_g tinted and outlined, the start view O₁ (the target
//! outlined where it shows), and a top-down map marking p₀, the goal camera, the start and
//! the target — under a caption with the task's id, biome, distance and target.

use crate::font::{draw_text, text_width};
use crate::names::biome_name;
use crate::scene::{self, GoalRenderer, GoalView};
use crate::store::TaskStore;
use crate::task::{Difficulty, Family, Target, Task, ViewKind};
use crate::TaskError;
use image::{Rgb, RgbImage};
use std::path::{Path, PathBuf};
use voxel_sim::{Block, World, WorldGen};

/// Layout of a sheet.
const VIEW_W: u32 = 320;
const VIEW_H: u32 = 180;
const MAP: u32 = 180;
const PAD: u32 = 8;
const CAPTION: u32 = 20;
const HEADER: u32 = 34;
const BG: [u8; 3] = [24, 26, 30];
const INK: [u8; 3] = [230, 232, 236];
const DIM: [u8; 3] = [150, 156, 166];
const MASK: [u8; 3] = [255, 64, 64];
const OUTLINE: [u8; 3] = [255, 230, 40];

#[derive(Debug, thiserror::Error)]
pub enum GalleryError {
    #[error(transparent)]
    Task(#[from] TaskError),
    #[error("{}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Draws a packed `size × size` RGB frame (HWC, u8) into `dst` with its top-left at `(x, y)`.
pub fn blit_frame(dst: &mut RgbImage, rgb: &[u8], size: usize, x: u32, y: u32) {
    for (k, p) in rgb.chunks_exact(3).take(size * size).enumerate() {
        dst.put_pixel(
            x + (k % size) as u32,
            y + (k / size) as u32,
            image::Rgb([p[0], p[1], p[2]]),
        );
    }
}

fn blit(dst: &mut RgbImage, src: &RgbImage, x: u32, y: u32) {
    for (sx, sy, p) in src.enumerate_pixels() {
        if x + sx < dst.width() && y + sy < dst.height() {
            dst.put_pixel(x + sx, y + sy, *p);
        }
    }
}

fn view_image(v: &GoalView) -> RgbImage {
    RgbImage::from_raw(v.width as u32, v.height as u32, v.rgb.clone()).expect("rgb is W·H·3")
}

/// Tints the mask and outlines it (`tint` false: outline only).
fn overlay_mask(img: &mut RgbImage, mask: &[u8], tint: bool) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let at = |x: usize, y: usize| mask[y * w + x] != 0;
    for y in 0..h {
        for x in 0..w {
            if !at(x, y) {
                continue;
            }
            let edge = x == 0
                || y == 0
                || x + 1 == w
                || y + 1 == h
                || !at(x - 1, y)
                || !at(x + 1, y)
                || !at(x, y - 1)
                || !at(x, y + 1);
            let p = img.get_pixel_mut(x as u32, y as u32);
            if edge {
                p.0 = OUTLINE;
            } else if tint {
                for (v, m) in p.0.iter_mut().zip(MASK) {
                    *v = ((*v as u16 + m as u16) / 2) as u8;
                }
            }
        }
    }
}

/// Map colour of a top block.
fn block_colour(b: Block) -> [u8; 3] {
    match b {
        Block::Grass => [96, 150, 60],
        Block::Sand => [219, 207, 163],
        Block::Water => [52, 92, 180],
        Block::Stone | Block::Cobblestone | Block::Gravel => [125, 125, 125],
        Block::Snow => [240, 244, 248],
        Block::Leaves => [48, 102, 40],
        Block::Log | Block::Planks => [140, 104, 60],
        Block::Dirt => [134, 96, 67],
        Block::Cactus => [80, 130, 50],
        Block::Lava => [230, 100, 20],
        Block::Dandelion => [240, 220, 40],
        Block::Poppy => [220, 40, 40],
        Block::Bedrock => [60, 60, 60],
        b if b.is_interactive() => [170, 120, 70],
        _ => [200, 200, 220],
    }
}

fn disc(img: &mut RgbImage, cx: f64, cy: f64, r: f64, ring: bool, colour: [u8; 3]) {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let ri = r.ceil() as i64 + 1;
    for y in (cy as i64 - ri)..=(cy as i64 + ri) {
        for x in (cx as i64 - ri)..=(cx as i64 + ri) {
            let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
            let on = if ring { (d - r).abs() < 1.0 } else { d <= r };
            if on && (0..w).contains(&x) && (0..h).contains(&y) {
                img.put_pixel(x as u32, y as u32, Rgb(colour));
            }
        }
    }
}

fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), colour: [u8; 3]) {
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        if x >= 0.0 && y >= 0.0 && (x as u32) < img.width() && (y as u32) < img.height() {
            img.put_pixel(x as u32, y as u32, Rgb(colour));
        }
    }
}

/// The top-down map: terrain (with the task's blocks) hill-shaded, north up, and markers.
fn map_image(task: &Task) -> RgbImage {
    let target = task.target_entity().map(|e| e.centre()).unwrap_or(task.p0);
    let pts = [task.p0, task.goal.pose.pos, task.start.pos, target];
    let (mut x0, mut x1, mut z0, mut z1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in pts {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        z0 = z0.min(p[2]);
        z1 = z1.max(p[2]);
    }
    let side = ((x1 - x0).max(z1 - z0) + 16.0).max(40.0);
    let (cx, cz) = ((x0 + x1) / 2.0, (z0 + z1) / 2.0);
    let scale = side / MAP as f64; // blocks per pixel
    let mut world = World::new(WorldGen::new(task.seed));
    // A map has no use for the undo list.
    let _ = scene::place_blocks(&mut world, &task.entities);
    let mut img = RgbImage::new(MAP, MAP);
    let mut heights = vec![0i32; (MAP * MAP) as usize];
    let to_world = |px: u32, py: u32| {
        (
            (cx - side / 2.0 + (px as f64 + 0.5) * scale).floor() as i32,
            (cz - side / 2.0 + (py as f64 + 0.5) * scale).floor() as i32,
        )
    };
    for py in 0..MAP {
        for px in 0..MAP {
            let (x, z) = to_world(px, py);
            let y = world.top_y(x, z);
            heights[(py * MAP + px) as usize] = y;
            img.put_pixel(px, py, Rgb(block_colour(world.get(x, y, z))));
        }
    }
    for py in 0..MAP {
        for px in 0..MAP {
            let h = heights[(py * MAP + px) as usize];
            let up = heights[(py.saturating_sub(1) * MAP + px) as usize];
            let left = heights[(py * MAP + px.saturating_sub(1)) as usize];
            let shade = (1.0 + 0.12 * ((h - up) + (h - left)) as f64).clamp(0.6, 1.35);
            let p = img.get_pixel_mut(px, py);
            for c in 0..3 {
                p.0[c] = (p.0[c] as f64 * shade).min(255.0) as u8;
            }
        }
    }
    let to_px = |p: [f64; 3]| {
        (
            (p[0] - (cx - side / 2.0)) / scale,
            (p[2] - (cz - side / 2.0)) / scale,
        )
    };
    let arrow = |img: &mut RgbImage, p: [f64; 3], yaw: f64, colour| {
        let (x, y) = to_px(p);
        let (s, c) = yaw.to_radians().sin_cos();
        // Facing: (−sin yaw, cos yaw) in (x, z); z grows downwards on the map.
        line(img, (x, y), (x - 14.0 * s, y + 14.0 * c), colour);
    };
    let (gx, gy) = to_px(task.goal.pose.pos);
    arrow(
        &mut img,
        task.goal.pose.pos,
        task.goal.pose.yaw,
        [90, 170, 255],
    );
    disc(&mut img, gx, gy, 3.5, false, [90, 170, 255]);
    let (sx, sy) = to_px(task.start.pos);
    arrow(&mut img, task.start.pos, task.start.yaw, [80, 240, 120]);
    disc(&mut img, sx, sy, 3.5, false, [80, 240, 120]);
    let (px, py) = to_px(task.p0);
    disc(&mut img, px, py, 4.0, true, [255, 255, 255]);
    let (tx, ty) = to_px(target);
    disc(&mut img, tx, ty, 5.0, true, [255, 60, 60]);
    disc(&mut img, tx, ty, 1.5, false, [255, 60, 60]);
    for (label, (x, y), colour) in [
        ("G", (gx, gy), [90, 170, 255]),
        ("S", (sx, sy), [80, 240, 120]),
        ("T", (tx, ty), [255, 90, 90]),
    ] {
        draw_text(&mut img, x as i64 + 6, y as i64 - 3, label, 1, colour);
    }
    // Scale bar: 10 blocks.
    let bar = 10.0 / scale;
    line(
        &mut img,
        (6.0, MAP as f64 - 8.0),
        (6.0 + bar, MAP as f64 - 8.0),
        INK,
    );
    draw_text(&mut img, (10.0 + bar) as i64, MAP as i64 - 11, "10", 1, INK);
    img
}

fn target_label(t: &Target) -> String {
    match t {
        Target::Block { block, .. } => block.name().to_string(),
        Target::Mob { mob, .. } => mob.name().to_string(),
    }
}

/// Writes one sheet per family × difficulty present in the store, with up to `per_sheet`
/// tasks each (evenly spaced through the store); returns the files written.
pub fn contact_sheets(
    store: &TaskStore,
    out: &Path,
    per_sheet: usize,
) -> Result<Vec<PathBuf>, GalleryError> {
    std::fs::create_dir_all(out).map_err(|source| GalleryError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let mut renderer = GoalRenderer::new();
    let mut written = Vec::new();
    let row_h = CAPTION + VIEW_H + PAD;
    let width = PAD * 4 + VIEW_W * 2 + MAP;
    for family in Family::ALL {
        for difficulty in Difficulty::ALL {
            let tasks: Vec<&Task> = store
                .tasks
                .iter()
                .filter(|t| t.family == family && t.difficulty == difficulty)
                .collect();
            if tasks.is_empty() {
                continue;
            }
            // Spread over the store (evenly spaced ids), so a sheet shows many sites.
            let k = tasks.len().min(per_sheet.max(1));
            let shown: Vec<&Task> = (0..k).map(|i| tasks[i * tasks.len() / k]).collect();
            let height = HEADER + 14 + shown.len() as u32 * row_h + PAD;
            let mut sheet = RgbImage::from_pixel(width, height, Rgb(BG));
            let title = format!(
                "{} / {}   {} of {} tasks",
                family.name(),
                difficulty.name(),
                shown.len(),
                tasks.len()
            );
            draw_text(&mut sheet, PAD as i64, 8, &title, 2, INK);
            let (lo, hi) = difficulty.band();
            let sub = format!("start-target distance in ({lo}, {hi}]   goal view (mask)   start view   map: T target, G goal camera, S start, ring p0");
            draw_text(&mut sheet, PAD as i64, HEADER as i64 - 6, &sub, 1, DIM);
            for (row, task) in shown.iter().enumerate() {
                let y = HEADER + 14 + row as u32 * row_h;
                let view = match task.goal.view {
                    ViewKind::EyeLevel => "eye level",
                    ViewKind::BirdsEye => "birds eye",
                };
                let caption = format!(
                    "#{}  {}  target {}  d={:.1}  {}  {} px",
                    task.id,
                    biome_name(task.biome),
                    target_label(&task.target),
                    task.distance,
                    view,
                    task.goal.pixels
                );
                draw_text(&mut sheet, PAD as i64, y as i64 + 5, &caption, 1, INK);
                let y = y + CAPTION;
                let goal = renderer.goal(task, VIEW_W as usize, VIEW_H as usize)?;
                let mut gi = view_image(&goal);
                overlay_mask(&mut gi, &goal.mask, true);
                blit(&mut sheet, &gi, PAD, y);
                let start =
                    renderer.view(task, &task.start.view(), VIEW_W as usize, VIEW_H as usize)?;
                let mut si = view_image(&start);
                overlay_mask(&mut si, &start.mask, false);
                blit(&mut sheet, &si, PAD * 2 + VIEW_W, y);
                let map = map_image(task);
                blit(&mut sheet, &map, PAD * 3 + VIEW_W * 2, y);
                let note = if start.stats.is_some() {
                    "target in view"
                } else {
                    ""
                };
                let nx = (PAD * 2 + VIEW_W * 2) as i64 - text_width(note, 1) as i64 - 4;
                draw_text(&mut sheet, nx, y as i64 + 4, note, 1, OUTLINE);
            }
            let path = out.join(format!("{}_{}.png", family.name(), difficulty.name()));
            let tmp = path.with_extension("png.tmp");
            sheet
                .save_with_format(&tmp, image::ImageFormat::Png)
                .map_err(|source| GalleryError::Write {
                    path: tmp.clone(),
                    source,
                })?;
            std::fs::rename(&tmp, &path).map_err(|source| GalleryError::Io {
                path: path.clone(),
                source,
            })?;
            written.push(path);
        }
    }
    Ok(written)
}
