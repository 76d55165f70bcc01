//! Helpers shared by the runtime's integration tests (each test binary includes this module).
#![allow(dead_code)]

pub mod alloc;

use export::graph::{Precision, Weights};
use export::model_config::ModelConfig;
use export::package::export_policy;
use std::path::Path;

/// `frames/0000.png …` (320×180, a different pattern each), `goal.png` and a round `mask.png`.
pub fn write_inputs(dir: &Path, frames: usize) {
    let cam = dir.join("frames");
    std::fs::create_dir_all(&cam).unwrap();
    for i in 0..frames {
        let img = image::RgbImage::from_fn(320, 180, |x, y| {
            image::Rgb([
                ((x * 3 + y + 17 * i as u32) % 256) as u8,
                ((y * 2 + 5 * i as u32) % 256) as u8,
                ((x ^ y) % 256) as u8,
            ])
        });
        img.save(cam.join(format!("{i:04}.png"))).unwrap();
    }
    image::RgbImage::from_fn(320, 180, |x, y| {
        image::Rgb([(x % 256) as u8, (y % 256) as u8, 90])
    })
    .save(dir.join("goal.png"))
    .unwrap();
    image::GrayImage::from_fn(320, 180, |x, y| {
        image::Luma([if (x as i32 - 160).pow(2) + (y as i32 - 90).pow(2) < 900 {
            255
        } else {
            0
        }])
    })
    .save(dir.join("mask.png"))
    .unwrap();
}

/// A temp dir holding `model/`: the cpu-small preset exported with the fixture weights.
pub fn exported_small_model() -> tempfile::TempDir {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = ModelConfig::preset("rocket2-cpu-small").unwrap();
    export_policy(
        &cfg,
        &Weights::r2fix(&cfg),
        Precision::F32,
        &tmp.path().join("model"),
        "r2fix",
    )
    .unwrap();
    tmp
}
