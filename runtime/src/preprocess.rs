//! Camera frame → policy input (S×S RGB u8, HWC; S = 224), and the goal inputs: the goal image,
//! its object mask from a PNG, or a mask from a box (`--goal-box`).
//!
//! # Resize parity with OpenCV
//!
//! Training saw frames that MinecraftSim resized with `cv2.resize(..., INTER_LINEAR)`, and the
//! reference `launch.py` resizes the goal image *and the 0/1 mask* the same way, so [`Resizer`]
//! reproduces OpenCV's 8-bit bilinear path, integer for integer:
//!
//! * Source coordinate of a destination pixel, with half-pixel centres, computed in `f64` and
//!   rounded to `f32` as OpenCV does: `f = (f32)((d + 0.5) * scale - 0.5)`, `s = floor(f)`,
//!   `t = f - s`, where `scale = 1 / (dst / src)`.
//! * Columns clamp: `s < 0` → `s = 0, t = 0`; `s >= W - 1` → `s = W - 1, t = 0`. Rows do not
//!   clamp `t`; they clip the two row indices into `[0, H - 1]` instead (so at the top and
//!   bottom both taps read the same row with weights that sum to one).
//! * Weights are 11-bit fixed point: `a0 = round_even((1 - t) * 2048)`, `a1 = round_even(t * 2048)`.
//! * Horizontal pass, exact in `i32`: `h = S[s] * a0 + S[s + 1] * a1`.
//! * Vertical pass, with OpenCV's truncations (its `VResizeLinear` specialisation for `u8`, SIMD
//!   and scalar alike): `v = ((b0 * (h0 >> 4)) >> 16) + ((b1 * (h1 >> 4)) >> 16)`, then
//!   `(v + 2) >> 2`, saturated to `u8`.
//!
//! Checked against `cv2.resize` of opencv-python-headless 4.14 on x86-64: bit-identical for
//! random images of 1 and 3 channels from 1×1 up to 1000×17 and 640×480, to 224×224 and odd
//! sizes (the golden values in the tests come from it). OpenCV turns an exact 2× downscale
//! into `INTER_AREA`, which gives the same integers as this formula (the weights are 1024 and
//! 1024, so both are `(a + b + c + d + 2) >> 2`). Builds of OpenCV that route `resize` through a
//! vendor HAL (IPP, Carotene) may differ by ±1 in some pixels; the simpler exact formula
//! `(h0 * b0 + h1 * b1 + 2^21) >> 22` also differs from this one by at most 1.
//!
//! [`Resizer`] keeps its coefficient tables and two row buffers, so resizing a stream of frames
//! of one size allocates nothing after the first call.

use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageReader};

/// The policy's input side, in pixels.
pub const POLICY_SIZE: u32 = 224;

/// Fixed-point scale of the interpolation weights (OpenCV `INTER_RESIZE_COEF_SCALE`).
const COEF_SCALE: f32 = 2048.0;

/// Errors of the per-frame resize. Small and `Copy`: this is on the hot path.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ResizeError {
    #[error("cannot resize an image with a zero dimension ({width}x{height})")]
    ZeroSize { width: usize, height: usize },
    #[error("channel count {0} is not 1..=4")]
    Channels(usize),
    #[error("{what} buffer has {got} bytes, expected {expected}")]
    BufferSize {
        what: &'static str,
        expected: usize,
        got: usize,
    },
}

/// Errors while loading the goal image and mask; they name the file.
#[derive(Debug, thiserror::Error)]
pub enum GoalError {
    #[error("cannot read goal {what} {path}")]
    Read {
        what: &'static str,
        path: PathBuf,
        #[source]
        source: image::ImageError,
    },
    #[error(
        "goal mask {path} is {}x{} but the goal image is {}x{}; \
         the mask must have the goal image's size",
        mask.0, mask.1, goal.0, goal.1
    )]
    MaskSizeMismatch {
        path: PathBuf,
        mask: (u32, u32),
        goal: (u32, u32),
    },
    #[error("goal box: {field} = {value} {reason}")]
    BadBox {
        field: &'static str,
        value: i64,
        reason: String,
    },
    #[error("goal mask from {source_of_mask} has no object pixels at {size}x{size}")]
    EmptyMask { source_of_mask: String, size: u32 },
    #[error("goal box {text:?} is not four integers \"x0,y0,x1,y1\"")]
    BoxSyntax { text: String },
    #[error("cannot resize the goal {what}")]
    Resize {
        what: &'static str,
        #[source]
        source: ResizeError,
    },
}

/// One interpolation tap pair along an axis: indices of the two source samples and their
/// fixed-point weights.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Tap {
    i0: usize,
    i1: usize,
    w0: i32,
    w1: i32,
}

/// OpenCV's `saturate_cast<short>(float)`: round half to even, then clamp.
fn fixed_weight(w: f32) -> i32 {
    (w * COEF_SCALE)
        .round_ties_even()
        .clamp(i16::MIN as f32, i16::MAX as f32) as i32
}

/// Taps for one axis. `clamp_fraction` is true for columns (OpenCV zeroes the fraction at the
/// borders) and false for rows (OpenCV keeps it and clips the row indices).
fn axis_taps(dst: usize, src: usize, clamp_fraction: bool) -> Vec<Tap> {
    let inv_scale = dst as f64 / src as f64;
    let scale = 1.0 / inv_scale;
    let last = src as i64 - 1;
    (0..dst)
        .map(|d| {
            let f = ((d as f64 + 0.5) * scale - 0.5) as f32;
            let mut s = f.floor() as i64;
            let mut t = f - s as f32;
            if clamp_fraction {
                if s < 0 {
                    s = 0;
                    t = 0.0;
                }
                if s >= last {
                    s = last;
                    t = 0.0;
                }
            }
            Tap {
                i0: s.clamp(0, last) as usize,
                i1: (s + 1).clamp(0, last) as usize,
                w0: fixed_weight(1.0 - t),
                w1: fixed_weight(t),
            }
        })
        .collect()
}

/// The vertical pass of OpenCV's `u8` bilinear resize, with its truncations.
#[inline]
fn vertical(h0: i32, h1: i32, b0: i32, b1: i32) -> u8 {
    let v = ((b0 * (h0 >> 4)) >> 16) + ((b1 * (h1 >> 4)) >> 16);
    ((v + 2) >> 2).clamp(0, 255) as u8
}

/// Bilinear resize from one fixed size to another, OpenCV `INTER_LINEAR` exact for `u8`
/// (see the module header). Interleaved channels (HWC), rows packed without padding.
#[derive(Clone, Debug)]
pub struct Resizer {
    src_w: usize,
    src_h: usize,
    dst_w: usize,
    dst_h: usize,
    channels: usize,
    xtaps: Vec<Tap>,
    ytaps: Vec<Tap>,
    /// Horizontally resized source rows, `dst_w * channels` each, scaled by 2048.
    rows: [Vec<i32>; 2],
}

impl Resizer {
    pub fn new(
        src_w: usize,
        src_h: usize,
        dst_w: usize,
        dst_h: usize,
        channels: usize,
    ) -> Result<Self, ResizeError> {
        for (width, height) in [(src_w, src_h), (dst_w, dst_h)] {
            if width == 0 || height == 0 {
                return Err(ResizeError::ZeroSize { width, height });
            }
        }
        if !(1..=4).contains(&channels) {
            return Err(ResizeError::Channels(channels));
        }
        Ok(Self {
            src_w,
            src_h,
            dst_w,
            dst_h,
            channels,
            xtaps: axis_taps(dst_w, src_w, true),
            ytaps: axis_taps(dst_h, src_h, false),
            rows: [vec![0; dst_w * channels], vec![0; dst_w * channels]],
        })
    }

    pub fn src_size(&self) -> (usize, usize) {
        (self.src_w, self.src_h)
    }

    pub fn dst_size(&self) -> (usize, usize) {
        (self.dst_w, self.dst_h)
    }

    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Resize `src` (`src_h × src_w × channels`) into `dst` (`dst_h × dst_w × channels`).
    /// Allocates nothing.
    pub fn resize(&mut self, src: &[u8], dst: &mut [u8]) -> Result<(), ResizeError> {
        let cn = self.channels;
        let src_row = self.src_w * cn;
        let dst_row = self.dst_w * cn;
        check_len("source", src.len(), src_row * self.src_h)?;
        check_len("destination", dst.len(), dst_row * self.dst_h)?;

        // Which source row each buffer holds; consecutive output rows share source rows.
        let mut held = [usize::MAX; 2];
        for (dy, out) in dst.chunks_exact_mut(dst_row).enumerate() {
            let ty = self.ytaps[dy];
            if held[0] != ty.i0 {
                if held[1] == ty.i0 {
                    self.rows.swap(0, 1);
                    held.swap(0, 1);
                } else {
                    hresize(
                        &src[ty.i0 * src_row..][..src_row],
                        &self.xtaps,
                        cn,
                        &mut self.rows[0],
                    );
                    held[0] = ty.i0;
                }
            }
            let r1 = if ty.i1 == ty.i0 {
                0
            } else {
                if held[1] != ty.i1 {
                    hresize(
                        &src[ty.i1 * src_row..][..src_row],
                        &self.xtaps,
                        cn,
                        &mut self.rows[1],
                    );
                    held[1] = ty.i1;
                }
                1
            };
            let (h0, h1) = (&self.rows[0], &self.rows[r1]);
            for ((o, &a), &b) in out.iter_mut().zip(h0).zip(h1) {
                *o = vertical(a, b, ty.w0, ty.w1);
            }
        }
        Ok(())
    }
}

/// Horizontal pass over one source row into `out` (`xtaps.len() * cn` values scaled by 2048).
fn hresize(src_row: &[u8], xtaps: &[Tap], cn: usize, out: &mut [i32]) {
    for (o, t) in out.chunks_exact_mut(cn).zip(xtaps) {
        let p0 = &src_row[t.i0 * cn..][..cn];
        let p1 = &src_row[t.i1 * cn..][..cn];
        for c in 0..cn {
            o[c] = i32::from(p0[c]) * t.w0 + i32::from(p1[c]) * t.w1;
        }
    }
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), ResizeError> {
    if got == expected {
        Ok(())
    } else {
        Err(ResizeError::BufferSize {
            what,
            expected,
            got,
        })
    }
}

/// One-shot resize (builds the tables each call; use [`Resizer`] or [`Preprocessor`] in a loop).
pub fn resize_bilinear(
    src: &[u8],
    src_w: usize,
    src_h: usize,
    channels: usize,
    dst: &mut [u8],
    dst_w: usize,
    dst_h: usize,
) -> Result<(), ResizeError> {
    Resizer::new(src_w, src_h, dst_w, dst_h, channels)?.resize(src, dst)
}

/// Frame → S×S×3 policy input. Keeps a [`Resizer`] for the last frame size, so a camera that
/// keeps its size costs no allocation per frame.
#[derive(Clone, Debug)]
pub struct Preprocessor {
    size: usize,
    resizer: Option<Resizer>,
}

impl Preprocessor {
    pub fn new(size: u32) -> Self {
        Self {
            size: size as usize,
            resizer: None,
        }
    }

    pub fn size(&self) -> u32 {
        self.size as u32
    }

    /// Bytes of one output image, `S * S * 3`.
    pub fn output_len(&self) -> usize {
        self.size * self.size * 3
    }

    /// Resize an RGB `width × height` image into `out` (`S × S × 3`).
    pub fn run(
        &mut self,
        rgb: &[u8],
        width: u32,
        height: u32,
        out: &mut [u8],
    ) -> Result<(), ResizeError> {
        let (w, h) = (width as usize, height as usize);
        if self
            .resizer
            .as_ref()
            .is_some_and(|r| r.src_size() != (w, h))
        {
            self.resizer = None;
        }
        let resizer = match &mut self.resizer {
            Some(r) => r,
            none => none.insert(Resizer::new(w, h, self.size, self.size, 3)?),
        };
        resizer.resize(rgb, out)
    }
}

/// The goal image as the policy sees it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GoalImage {
    /// `S × S × 3` RGB.
    pub rgb: Vec<u8>,
    /// S.
    pub size: u32,
    /// Width and height of the file, which a goal mask must match.
    pub source_size: (u32, u32),
}

fn open_image(what: &'static str, path: &Path) -> Result<DynamicImage, GoalError> {
    let read = |source| GoalError::Read {
        what,
        path: path.to_owned(),
        source,
    };
    ImageReader::open(path)
        .map_err(|e| read(image::ImageError::IoError(e)))?
        .with_guessed_format()
        .map_err(|e| read(image::ImageError::IoError(e)))?
        .decode()
        .map_err(read)
}

/// Load a goal image (PNG or JPEG, any colour type) and resize it to `size × size` RGB.
pub fn load_goal_image(path: &Path, size: u32) -> Result<GoalImage, GoalError> {
    let img = open_image("image", path)?.into_rgb8();
    let (w, h) = img.dimensions();
    let s = size as usize;
    let mut rgb = vec![0; s * s * 3];
    resize_bilinear(img.as_raw(), w as usize, h as usize, 3, &mut rgb, s, s).map_err(|source| {
        GoalError::Resize {
            what: "image",
            source,
        }
    })?;
    Ok(GoalImage {
        rgb,
        size,
        source_size: (w, h),
    })
}

/// Load a goal mask PNG of the goal image's size (`goal_size`, from [`GoalImage::source_size`]):
/// a pixel whose colour channels are not all zero is 1 (alpha is ignored). The 0/1 mask is then
/// resized to `size × size` with the same bilinear resize as the image (as the reference does),
/// which keeps it 0/1. A mask with no 1 left at `size × size` is an error.
pub fn load_goal_mask(path: &Path, goal_size: (u32, u32), size: u32) -> Result<Vec<u8>, GoalError> {
    let img = open_image("mask", path)?;
    let mask_size = (img.width(), img.height());
    if mask_size != goal_size {
        return Err(GoalError::MaskSizeMismatch {
            path: path.to_owned(),
            mask: mask_size,
            goal: goal_size,
        });
    }
    let full: Vec<u8> = match img {
        DynamicImage::ImageLuma8(l) => l.into_raw().into_iter().map(|v| u8::from(v != 0)).collect(),
        other => other
            .into_rgb16()
            .pixels()
            .map(|p| u8::from(p.0 != [0, 0, 0]))
            .collect(),
    };
    resize_mask(&full, goal_size, size, || path.display().to_string())
}

/// Resize a full-size 0/1 mask; an object that vanishes (empty file, or a box too small to
/// survive the downscale) is an error rather than a goal the policy cannot see.
fn resize_mask(
    full: &[u8],
    (w, h): (u32, u32),
    size: u32,
    describe: impl FnOnce() -> String,
) -> Result<Vec<u8>, GoalError> {
    let s = size as usize;
    let mut out = vec![0; s * s];
    resize_bilinear(full, w as usize, h as usize, 1, &mut out, s, s).map_err(|source| {
        GoalError::Resize {
            what: "mask",
            source,
        }
    })?;
    if out.iter().all(|&v| v == 0) {
        return Err(GoalError::EmptyMask {
            source_of_mask: describe(),
            size,
        });
    }
    Ok(out)
}

/// A mask from a box in goal-image pixels, for `--goal-box x0,y0,x1,y1`. The box is half-open:
/// pixel `(x, y)` is inside when `x0 <= x < x1` and `y0 <= y < y1`, so `0,0,W,H` is the whole
/// image. Resized to `size × size` like [`load_goal_mask`].
///
/// ```text
///   x0      x1
/// y0 +-------+        1 inside, 0 outside
///    |  1 1  |
/// y1 +-------+
/// ```
pub fn mask_from_box(
    x0: i64,
    y0: i64,
    x1: i64,
    y1: i64,
    image_w: u32,
    image_h: u32,
    size: u32,
) -> Result<Vec<u8>, GoalError> {
    let bad = |field, value, reason: String| {
        Err(GoalError::BadBox {
            field,
            value,
            reason,
        })
    };
    for (field, value) in [("x0", x0), ("y0", y0)] {
        if value < 0 {
            return bad(field, value, "is negative".into());
        }
    }
    for (field, value, limit, name) in [("x1", x1, image_w, "width"), ("y1", y1, image_h, "height")]
    {
        if value > i64::from(limit) {
            return bad(field, value, format!("is past the image {name} {limit}"));
        }
    }
    if x1 <= x0 {
        return bad("x1", x1, format!("must be greater than x0 = {x0}"));
    }
    if y1 <= y0 {
        return bad("y1", y1, format!("must be greater than y0 = {y0}"));
    }
    let (w, h) = (image_w as usize, image_h as usize);
    let mut full = vec![0u8; w * h];
    for row in full.chunks_exact_mut(w).take(y1 as usize).skip(y0 as usize) {
        row[x0 as usize..x1 as usize].fill(1);
    }
    resize_mask(&full, (image_w, image_h), size, || {
        format!("--goal-box {x0},{y0},{x1},{y1}")
    })
}

/// Parse `"x0,y0,x1,y1"` (integers, spaces allowed) for [`mask_from_box`].
pub fn parse_goal_box(text: &str) -> Result<[i64; 4], GoalError> {
    let syntax = || GoalError::BoxSyntax { text: text.into() };
    let mut out = [0i64; 4];
    let mut parts = text.split(',');
    for v in &mut out {
        *v = parts
            .next()
            .and_then(|p| p.trim().parse().ok())
            .ok_or_else(syntax)?;
    }
    if parts.next().is_some() {
        return Err(syntax());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The deterministic test pattern the golden values were made from (same formula in numpy).
    fn pattern(w: usize, h: usize, c: usize) -> Vec<u8> {
        let mut v = Vec::with_capacity(w * h * c);
        for y in 0..h {
            for x in 0..w {
                for ch in 0..c {
                    v.push(
                        ((x * x * 7 + y * y * 3 + x * y * 5 + ch * 101 + x * 13 + y * 17) % 256)
                            as u8,
                    );
                }
            }
        }
        v
    }

    fn fnv1a(bytes: &[u8]) -> u64 {
        bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        })
    }

    /// 2×2 → 4×4, scale 0.5, source [[0, 100], [200, 255]]. Taps (same f on both axes):
    ///   d=0: f = -0.25 → s=-1, t=0.75. Columns clamp: (0, 0) weights 2048, 0.
    ///        Rows keep t: rows (0, 0) after clipping, weights 512, 1536.
    ///   d=1: f = 0.25 → (0, 1), weights 1536, 512.   d=2: f = 0.75 → (0, 1), weights 512, 1536.
    ///   d=3: f = 1.25 → s=1, t=0.25. Columns: (1, 1) weights 2048, 0. Rows: (1, 1), 1536, 512.
    /// Horizontal pass h, then h >> 4, per column:
    ///   row 0: h = 0, 51200, 153600, 204800      → 0, 3200, 9600, 12800
    ///   row 1: h = 409600, 437760, 494080, 522240 → 25600, 27360, 30880, 32640
    /// Vertical: v = ((b0*a0) >> 16) + ((b1*a1) >> 16), out = (v + 2) >> 2. Products >> 16:
    ///   512*[row 0]:  0, 25, 75, 100     1536*[row 0]: 0, 75, 225, 300
    ///   512*[row 1]:  200, 213, 241, 255 1536*[row 1]: 600, 641, 723, 765
    ///   out row 0 = (512·r0 + 1536·r0): 0, 100, 300, 400 → 0, 25, 75, 100
    ///   out row 1 = (1536·r0 + 512·r1): 200, 288, 466, 555 → 50, 72, 117, 139
    ///   out row 2 = (512·r0 + 1536·r1): 600, 666, 798, 865 → 150, 167, 200, 216
    ///   out row 3 = (1536·r1 + 512·r1): 800, 854, 964, 1020 → 200, 214, 241, 255
    /// (cv2.resize gives the same table.)
    #[test]
    fn upscale_2x2_to_4x4_matches_hand_values() {
        let src = [0u8, 100, 200, 255];
        let mut dst = [0u8; 16];
        resize_bilinear(&src, 2, 2, 1, &mut dst, 4, 4).unwrap();
        #[rustfmt::skip]
        let expected = [
              0,  25,  75, 100,
             50,  72, 117, 139,
            150, 167, 200, 216,
            200, 214, 241, 255,
        ];
        assert_eq!(dst, expected);
    }

    /// 4×4 → 2×2, scale 2: f = (d+0.5)*2-0.5 = 2d+0.5 → s = 2d, t = 0.5, weights 1024/1024 on
    /// both axes, so each output is (a + b + c + d + 2) >> 2 of its 2×2 block:
    /// h = (a+b)*1024, h>>4 = (a+b)*64, (1024*(a+b)*64)>>16 = a+b exactly.
    /// Source value at (x, y) = 16*(4y + x) + 3:
    ///   top-left block 3, 19, 67, 83 → 172 + 2 = 174 >> 2 = 43
    ///   top-right 35, 51, 99, 115 → 300 + 2 >> 2 = 75
    ///   bottom-left 131, 147, 195, 211 → 684 + 2 >> 2 = 171
    ///   bottom-right 163, 179, 227, 243 → 812 + 2 >> 2 = 203
    #[test]
    fn downscale_4x4_to_2x2_matches_hand_values() {
        let src: Vec<u8> = (0..16u8).map(|i| i * 16 + 3).collect();
        let mut dst = [0u8; 4];
        resize_bilinear(&src, 4, 4, 1, &mut dst, 2, 2).unwrap();
        assert_eq!(dst, [43, 75, 171, 203]);
    }

    /// Odd sizes, 3 channels: values from `cv2.resize(pattern(7, 5, 3), (11, 9), INTER_LINEAR)`
    /// (opencv-python-headless 4.14, x86-64).
    #[test]
    fn odd_upscale_equals_opencv() {
        #[rustfmt::skip]
        let expected: [u8; 297] = [
            0, 101, 202, 9, 110, 211, 23, 124, 202, 45, 146, 60, 71, 172, 17, 102, 203, 48, 141,
            79, 87, 185, 30, 131, 233, 78, 179, 149, 134, 95, 74, 175, 20, 7, 108, 209, 16, 117,
            218, 31, 132, 210, 54, 155, 70, 82, 183, 28, 113, 215, 59, 154, 92, 100, 175, 43, 144,
            170, 93, 194, 126, 150, 111, 91, 192, 37, 18, 119, 220, 29, 130, 231, 46, 147, 224,
            70, 171, 86, 100, 201, 46, 133, 234, 79, 175, 113, 121, 159, 66, 167, 66, 117, 218,
            88, 176, 138, 118, 219, 64, 31, 132, 233, 44, 145, 194, 62, 163, 138, 89, 190, 73,
            120, 180, 66, 155, 142, 101, 199, 96, 145, 177, 92, 162, 67, 145, 143, 105, 144, 115,
            149, 136, 95, 46, 147, 248, 60, 161, 145, 80, 181, 26, 108, 209, 54, 141, 149, 87,
            178, 23, 124, 224, 69, 170, 204, 118, 150, 95, 173, 41, 135, 96, 81, 180, 25, 126, 64,
            165, 123, 78, 180, 87, 101, 189, 47, 130, 128, 76, 165, 83, 111, 204, 49, 150, 161,
            97, 197, 130, 148, 179, 114, 204, 73, 168, 129, 114, 214, 59, 160, 82, 183, 28, 98,
            186, 44, 122, 174, 68, 154, 61, 100, 180, 35, 136, 202, 76, 177, 107, 125, 208, 77,
            170, 189, 136, 211, 102, 186, 150, 132, 221, 95, 167, 103, 204, 49, 121, 144, 67, 146,
            69, 92, 180, 48, 126, 156, 63, 164, 90, 105, 206, 86, 156, 149, 110, 165, 118, 170,
            116, 124, 145, 122, 91, 116, 132, 63, 116, 217, 62, 134, 119, 80, 161, 6, 107, 195,
            40, 141, 141, 80, 181, 22, 123, 224, 74, 175, 113, 130, 161, 76, 191, 59, 137, 120,
            105, 66, 54, 155, 0,
        ];
        let mut dst = [0u8; 297];
        resize_bilinear(&pattern(7, 5, 3), 7, 5, 3, &mut dst, 11, 9).unwrap();
        assert_eq!(dst, expected);
    }

    #[test]
    fn odd_downscale_equals_opencv() {
        #[rustfmt::skip]
        let expected: [u8; 36] = [
            16, 117, 218, 106, 207, 52, 169, 121, 136, 47, 149, 186, 152, 157, 98, 80, 149, 133,
            88, 189, 66, 207, 52, 153, 150, 166, 96, 137, 89, 83, 47, 116, 217, 154, 95, 100,
        ];
        let mut dst = [0u8; 36];
        resize_bilinear(&pattern(7, 5, 3), 7, 5, 3, &mut dst, 3, 4).unwrap();
        assert_eq!(dst, expected);
    }

    /// Camera-sized inputs to 224×224: FNV-1a of `cv2.resize(pattern(w, h, c), (224, 224))`.
    #[test]
    fn camera_sizes_to_224_equal_opencv() {
        let cases: [(usize, usize, usize, u64); 4] = [
            (640, 360, 3, 0xae25_6338_edc9_d362),
            (640, 480, 3, 0x3796_6343_2da9_bf3f),
            (160, 120, 3, 0x5167_d88d_9e1d_0b0f),
            (300, 200, 1, 0xa3a4_ee71_ec8c_bfd2),
        ];
        for (w, h, c, hash) in cases {
            let mut dst = vec![0u8; 224 * 224 * c];
            resize_bilinear(&pattern(w, h, c), w, h, c, &mut dst, 224, 224).unwrap();
            assert_eq!(fnv1a(&dst), hash, "{w}x{h}x{c}");
        }
    }

    #[test]
    fn same_size_is_identity() {
        let src = pattern(13, 7, 3);
        let mut dst = vec![0; src.len()];
        resize_bilinear(&src, 13, 7, 3, &mut dst, 13, 7).unwrap();
        assert_eq!(dst, src);
    }

    #[test]
    fn preprocessor_reuses_tables_and_rebuilds_on_size_change() {
        let mut p = Preprocessor::new(8);
        let mut out = vec![0; p.output_len()];
        let a = pattern(20, 10, 3);
        p.run(&a, 20, 10, &mut out).unwrap();
        let first = out.clone();
        p.run(&a, 20, 10, &mut out).unwrap();
        assert_eq!(
            out, first,
            "a second run of the same frame gives the same output"
        );
        let b = pattern(9, 9, 3);
        p.run(&b, 9, 9, &mut out).unwrap();
        let mut direct = vec![0; 8 * 8 * 3];
        resize_bilinear(&b, 9, 9, 3, &mut direct, 8, 8).unwrap();
        assert_eq!(out, direct);
    }

    #[test]
    fn buffer_size_errors_name_the_buffer() {
        let err = resize_bilinear(&[0; 5], 2, 2, 1, &mut [0; 4], 2, 2).unwrap_err();
        assert_eq!(
            err,
            ResizeError::BufferSize {
                what: "source",
                expected: 4,
                got: 5
            }
        );
        let err = resize_bilinear(&[0; 4], 2, 2, 1, &mut [0; 3], 2, 2).unwrap_err();
        assert!(matches!(
            err,
            ResizeError::BufferSize {
                what: "destination",
                ..
            }
        ));
        assert!(matches!(
            Resizer::new(0, 2, 2, 2, 3),
            Err(ResizeError::ZeroSize { .. })
        ));
    }

    #[test]
    fn box_mask_is_zero_one_and_covers_the_box() {
        // A box over the right half of a 10×10 image, resized to 4×4: the right two columns.
        let m = mask_from_box(5, 0, 10, 10, 10, 10, 4).unwrap();
        #[rustfmt::skip]
        assert_eq!(m, [
            0, 0, 1, 1,
            0, 0, 1, 1,
            0, 0, 1, 1,
            0, 0, 1, 1,
        ]);
        let whole = mask_from_box(0, 0, 7, 3, 7, 3, 5).unwrap();
        assert!(whole.iter().all(|&v| v == 1));
    }

    #[test]
    fn box_validation_names_the_field() {
        let field = |r: Result<Vec<u8>, GoalError>| match r {
            Err(GoalError::BadBox { field, .. }) => field,
            other => panic!("expected BadBox, got {other:?}"),
        };
        assert_eq!(field(mask_from_box(-1, 0, 5, 5, 10, 10, 4)), "x0");
        assert_eq!(field(mask_from_box(0, -2, 5, 5, 10, 10, 4)), "y0");
        assert_eq!(field(mask_from_box(0, 0, 11, 5, 10, 10, 4)), "x1");
        assert_eq!(field(mask_from_box(0, 0, 5, 12, 10, 10, 4)), "y1");
        assert_eq!(field(mask_from_box(5, 0, 5, 5, 10, 10, 4)), "x1");
        assert_eq!(field(mask_from_box(0, 6, 5, 3, 10, 10, 4)), "y1");
        let msg = mask_from_box(0, 0, 11, 5, 10, 10, 4)
            .unwrap_err()
            .to_string();
        assert_eq!(msg, "goal box: x1 = 11 is past the image width 10");
    }

    #[test]
    fn a_box_too_small_to_survive_the_resize_is_refused() {
        // One pixel of a 64×64 image at 4×4: the taps on each axis are at 7-8, 23-24, 39-40
        // and 55-56 (f = (d + 0.5) * 16 - 0.5), so pixel 10 is never read.
        let err = mask_from_box(10, 10, 11, 11, 64, 64, 4).unwrap_err();
        assert!(
            matches!(err, GoalError::EmptyMask { size: 4, .. }),
            "{err:?}"
        );
        assert!(err.to_string().contains("--goal-box 10,10,11,11"), "{err}");
    }

    #[test]
    fn goal_box_parses() {
        assert_eq!(parse_goal_box("1, 2,30,40").unwrap(), [1, 2, 30, 40]);
        for bad in ["1,2,3", "1,2,3,4,5", "a,b,c,d", ""] {
            assert!(
                matches!(parse_goal_box(bad), Err(GoalError::BoxSyntax { .. })),
                "{bad}"
            );
        }
    }
}
