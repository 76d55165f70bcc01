//! Training curves as PNG line charts (the `image` crate and the tasks' bitmap font; no font
//! files): `loss.png` (train and validation loss, BC and aux terms) and `accuracy.png` (button
//! and camera head accuracy, train and validation), redrawn whenever validation runs.

use super::Metrics;
use anyhow::{Context, Result};
use image::{Rgb, RgbImage};
use rocket_tasks::font::{draw_text, text_width};
use std::path::Path;

/// Reads a metrics JSONL file; missing or unreadable lines are skipped (a run being written).
pub fn read_history<T: serde::de::DeserializeOwned>(path: &Path) -> Vec<T> {
    std::fs::read_to_string(path)
        .map(|t| {
            t.lines()
                .filter_map(|l| serde_json::from_str(l).ok())
                .collect()
        })
        .unwrap_or_default()
}

/// One curve: name, colour, (x, y) points.
pub struct Series<'a> {
    pub name: &'a str,
    pub colour: [u8; 3],
    pub points: Vec<(f64, f64)>,
}

const W: u32 = 720;
const H: u32 = 420;
const LEFT: i64 = 70;
const RIGHT: i64 = 20;
const TOP: i64 = 34;
const BOTTOM: i64 = 44;

fn line(img: &mut RgbImage, (x0, y0): (i64, i64), (x1, y1): (i64, i64), c: [u8; 3]) {
    let n = (x1 - x0).abs().max((y1 - y0).abs()).max(1);
    for i in 0..=n {
        let x = x0 + (x1 - x0) * i / n;
        let y = y0 + (y1 - y0) * i / n;
        if (0..W as i64).contains(&x) && (0..H as i64).contains(&y) {
            img.put_pixel(x as u32, y as u32, Rgb(c));
        }
    }
}

/// Draws `series` on one chart (log-scale y when `log_y`) and writes it to `path` (temp file
/// + rename).
pub fn chart(
    path: &Path,
    title: &str,
    x_label: &str,
    series: &[Series],
    log_y: bool,
) -> Result<()> {
    let mut img = RgbImage::from_pixel(W, H, Rgb([255, 255, 255]));
    // On a log axis a value ≤ 0 has no place: it is left out of the range and not drawn
    // (a term that is zero throughout, such as BC in a perception stage, draws nothing
    // instead of stretching the axis down to 1e-12).
    let f = |y: f64| match log_y {
        true if y > 0.0 => y.log10(),
        true => f64::NAN,
        false => y,
    };
    let pts = series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts {
        let fy = f(y);
        if !(x.is_finite() && fy.is_finite()) {
            continue;
        }
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(fy);
        y1 = y1.max(fy);
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if x1 - x0 < 1e-9 {
        x1 = x0 + 1.0;
    }
    if y1 - y0 < 1e-9 {
        y1 = y0 + 1.0;
    }
    let (pw, ph) = (
        (W as i64 - LEFT - RIGHT) as f64,
        (H as i64 - TOP - BOTTOM) as f64,
    );
    let px = |x: f64| LEFT + ((x - x0) / (x1 - x0) * pw) as i64;
    let py = |y: f64| TOP + ((1.0 - (f(y) - y0) / (y1 - y0)) * ph) as i64;
    let grey = [200, 200, 200];
    let black = [0, 0, 0];
    for k in 0..=4 {
        let yy = TOP + (ph as i64) * k / 4;
        line(&mut img, (LEFT, yy), (W as i64 - RIGHT, yy), grey);
        let v = y1 - (y1 - y0) * k as f64 / 4.0;
        let v = if log_y { 10f64.powf(v) } else { v };
        let label = if v.abs() >= 100.0 {
            format!("{v:.0}")
        } else {
            format!("{v:.3}")
        };
        draw_text(&mut img, 4, yy - 3, &label, 1, black);
        let xx = LEFT + (pw as i64) * k / 4;
        let xv = x0 + (x1 - x0) * k as f64 / 4.0;
        draw_text(
            &mut img,
            xx - 10,
            H as i64 - BOTTOM + 8,
            &format!("{xv:.0}"),
            1,
            black,
        );
    }
    line(&mut img, (LEFT, TOP), (LEFT, H as i64 - BOTTOM), black);
    line(
        &mut img,
        (LEFT, H as i64 - BOTTOM),
        (W as i64 - RIGHT, H as i64 - BOTTOM),
        black,
    );
    draw_text(&mut img, LEFT, 8, title, 2, black);
    draw_text(
        &mut img,
        (W - text_width(x_label, 1)) as i64 / 2,
        H as i64 - 16,
        x_label,
        1,
        black,
    );
    let mut lx = LEFT + 10;
    for s in series {
        for w in s.points.windows(2) {
            let (a, b) = (w[0], w[1]);
            if f(a.1).is_finite() && f(b.1).is_finite() {
                line(&mut img, (px(a.0), py(a.1)), (px(b.0), py(b.1)), s.colour);
                line(
                    &mut img,
                    (px(a.0), py(a.1) + 1),
                    (px(b.0), py(b.1) + 1),
                    s.colour,
                );
            }
        }
        if let [(x, y)] = s.points[..] {
            if !f(y).is_finite() {
                continue;
            }
            for d in -2..=2 {
                line(
                    &mut img,
                    (px(x) + d, py(y) - 2),
                    (px(x) + d, py(y) + 2),
                    s.colour,
                );
            }
        }
        line(&mut img, (lx, TOP + 8), (lx + 16, TOP + 8), s.colour);
        draw_text(&mut img, lx + 20, TOP + 5, s.name, 1, black);
        lx += 40 + text_width(s.name, 1) as i64;
    }
    let tmp = path.with_extension("png.tmp");
    img.save_with_format(&tmp, image::ImageFormat::Png)
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming into {}", path.display()))
}

/// The run's two charts in `dir`.
pub fn training_plots(dir: &Path, train: &[Metrics], val: &[Metrics]) -> Result<()> {
    let pts = |h: &[Metrics], f: fn(&Metrics) -> f64| -> Vec<(f64, f64)> {
        h.iter().map(|m| (m.step as f64, f(m))).collect()
    };
    let mut loss = vec![
        Series {
            name: "TRAIN",
            colour: [31, 119, 180],
            points: pts(train, |m| m.loss),
        },
        Series {
            name: "VAL",
            colour: [214, 39, 40],
            points: pts(val, |m| m.loss),
        },
        Series {
            name: "BC/100",
            colour: [44, 160, 44],
            points: pts(train, |m| m.bc / 100.0),
        },
        Series {
            name: "POINT+BOX",
            colour: [148, 103, 189],
            points: pts(train, |m| m.point + m.bbox),
        },
    ];
    if train.iter().chain(val).any(|m| m.scene > 0.0) {
        loss.push(Series {
            name: "SCENE/100",
            colour: [140, 86, 75],
            points: pts(train, |m| m.scene / 100.0),
        });
    }
    chart(
        &dir.join("loss.png"),
        "IL LOSS (WEIGHTED TOTAL, BC NLL, AUX)",
        "STEP",
        &loss,
        true,
    )?;
    let mut acc = vec![
        Series {
            name: "BUTTONS",
            colour: [31, 119, 180],
            points: pts(train, |m| m.button_acc),
        },
        Series {
            name: "CAMERA",
            colour: [255, 127, 14],
            points: pts(train, |m| m.camera_acc),
        },
        Series {
            name: "VAL BUTTONS",
            colour: [23, 190, 207],
            points: pts(val, |m| m.button_acc),
        },
        Series {
            name: "VAL CAMERA",
            colour: [214, 39, 40],
            points: pts(val, |m| m.camera_acc),
        },
    ];
    if train.iter().chain(val).any(|m| m.patch > 0.0) {
        acc.push(Series {
            name: "VAL PATCH HIT",
            colour: [140, 86, 75],
            points: pts(val, |m| m.patch_hit),
        });
    }
    if train.iter().chain(val).any(|m| m.scene > 0.0) {
        acc.push(Series {
            name: "VAL SCENE F1",
            colour: [148, 103, 189],
            points: pts(val, |m| m.scene_f1),
        });
    }
    // The visibility head under the windows' own goals and under other tasks' goals (lines
    // written before `neg_vis_p` existed read 0 and are left out).
    let vis: Vec<&Metrics> = val
        .iter()
        .filter(|m| m.neg_frames > 0.0 || m.neg_vis_p > 0.0)
        .collect();
    if !vis.is_empty() {
        let p = |f: fn(&Metrics) -> f64| vis.iter().map(|m| (m.step as f64, f(m))).collect();
        acc.push(Series {
            name: "VAL VIS OWN GOAL",
            colour: [44, 160, 44],
            points: p(|m| m.vis_p),
        });
        acc.push(Series {
            name: "VAL VIS OTHER",
            colour: [188, 189, 34],
            points: p(|m| m.neg_vis_p),
        });
    }
    chart(
        &dir.join("accuracy.png"),
        "HEAD ACCURACY",
        "STEP",
        &acc,
        false,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pixels of colour `c` in `img`.
    fn count(img: &RgbImage, c: [u8; 3]) -> usize {
        img.pixels().filter(|p| p.0 == c).count()
    }

    #[test]
    fn a_log_axis_leaves_out_zeros_instead_of_stretching_to_them() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.png");
        let ramp: Vec<(f64, f64)> = (0..50).map(|i| (i as f64, 10.0 - 0.1 * i as f64)).collect();
        let zeros: Vec<(f64, f64)> = (0..50).map(|i| (i as f64, 0.0)).collect();
        let red = [214, 39, 40];
        let green = [44, 160, 44];
        let series = [
            Series {
                name: "A",
                colour: red,
                points: ramp,
            },
            Series {
                name: "Z",
                colour: green,
                points: zeros,
            },
        ];
        chart(&path, "T", "STEP", &series, true).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        // The ramp spans the plot's full height: from 10 to 5.1 over the axis, so its top
        // and bottom rows are within a few pixels of the plot area's edges.
        let rows: Vec<u32> = img
            .enumerate_pixels()
            .filter(|(x, _, p)| *x as i64 > LEFT && p.0 == red)
            .map(|(_, y, _)| y)
            .collect();
        let (top, bottom) = (*rows.iter().min().unwrap(), *rows.iter().max().unwrap());
        assert!(top as i64 <= TOP + 3, "ramp top at row {top}");
        assert!(
            bottom as i64 >= H as i64 - BOTTOM - 3,
            "ramp bottom at row {bottom}"
        );
        // The all-zero series draws only its legend swatch (16 px × 1 row).
        assert!(
            count(&img, green) <= 17,
            "{} green pixels",
            count(&img, green)
        );
    }
}
