//! Per-pixel maps of a frame row compiled twice: for the x86-64 baseline (SSE2, four lanes)
//! and, chosen at run time, for AVX2 (eight lanes). The source is one `#[inline(always)]`
//! body; the AVX2 copy is the same IEEE operations in the same order (no FMA is enabled),
//! so both give the same bits.

use super::ray_len;

/// `row[i] = far · (1 / |d_i|)`, the z-buffer's start: the far limit in ray-parameter units
/// along pixel `i`'s ray `d_i = base + cols[·][i]`.
#[inline(always)]
fn far_row_body(row: &mut [f32], b: [f32; 3], cols: &[Vec<f32>; 3], far: f32) {
    let [cx, cy, cz] = cols;
    for (((d, &x), &y), &z) in row.iter_mut().zip(cx).zip(cy).zip(cz) {
        *d = far * (1.0 / ray_len([b[0] + x, b[1] + y, b[2] + z]));
    }
}

/// `fog[i] = clamp((t_i · |d_i| − start) · k, 0, 1)`: the fog factor of each pixel's hit.
#[inline(always)]
fn fog_row_body(
    fog: &mut [f32],
    depth: &[f32],
    b: [f32; 3],
    cols: &[Vec<f32>; 3],
    (start, k): (f32, f32),
) {
    let [cx, cy, cz] = cols;
    let cols = cx.iter().zip(cy).zip(cz);
    for ((f, &t), ((&x, &y), &z)) in fog.iter_mut().zip(depth).zip(cols) {
        let len = ray_len([b[0] + x, b[1] + y, b[2] + z]);
        *f = ((t * len - start) * k).clamp(0.0, 1.0);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn far_row_avx2(row: &mut [f32], b: [f32; 3], cols: &[Vec<f32>; 3], far: f32) {
    far_row_body(row, b, cols, far)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn fog_row_avx2(
    fog: &mut [f32],
    depth: &[f32],
    b: [f32; 3],
    cols: &[Vec<f32>; 3],
    fk: (f32, f32),
) {
    fog_row_body(fog, depth, b, cols, fk)
}

/// Whether the renderer's AVX2 kernels run: the CPU has AVX2 and the renderer was not
/// switched to its portable ones ([`super::Renderer::set_portable`]). The one check every
/// kernel's dispatch uses.
pub(super) fn avx2(portable: bool) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        !portable && std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = portable;
        false
    }
}

/// See [`far_row_body`]; the AVX2 copy unless `portable` or the CPU lacks it.
pub(super) fn far_row(
    portable: bool,
    row: &mut [f32],
    b: [f32; 3],
    cols: &[Vec<f32>; 3],
    far: f32,
) {
    #[cfg(target_arch = "x86_64")]
    if avx2(portable) {
        // SAFETY: AVX2 is present.
        return unsafe { far_row_avx2(row, b, cols, far) };
    }
    let _ = portable;
    far_row_body(row, b, cols, far)
}

/// See [`fog_row_body`]; the AVX2 copy unless `portable` or the CPU lacks it.
pub(super) fn fog_row(
    portable: bool,
    fog: &mut [f32],
    depth: &[f32],
    b: [f32; 3],
    cols: &[Vec<f32>; 3],
    fk: (f32, f32),
) {
    #[cfg(target_arch = "x86_64")]
    if avx2(portable) {
        // SAFETY: AVX2 is present.
        return unsafe { fog_row_avx2(fog, depth, b, cols, fk) };
    }
    let _ = portable;
    fog_row_body(fog, depth, b, cols, fk)
}

/// The largest value of `xs` (−∞ if empty; NaN is never the answer).
#[inline(always)]
fn max_of_body(xs: &[f32]) -> f32 {
    // Eight running maxima, so that the loop vectorises (a single `fold` is a serial
    // dependency chain the compiler must keep in order).
    let mut m = [f32::NEG_INFINITY; 8];
    let mut chunks = xs.chunks_exact(8);
    for c in &mut chunks {
        for (m, &x) in m.iter_mut().zip(c) {
            *m = if x > *m { x } else { *m };
        }
    }
    for &x in chunks.remainder() {
        m[0] = if x > m[0] { x } else { m[0] };
    }
    m.iter()
        .fold(f32::NEG_INFINITY, |a, &b| if b > a { b } else { a })
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn max_of_avx2(xs: &[f32]) -> f32 {
    max_of_body(xs)
}

/// See [`max_of_body`]; the AVX2 copy unless `portable` or the CPU lacks it.
pub(super) fn max_of(portable: bool, xs: &[f32]) -> f32 {
    #[cfg(target_arch = "x86_64")]
    if avx2(portable) {
        // SAFETY: AVX2 is present.
        return unsafe { max_of_avx2(xs) };
    }
    let _ = portable;
    max_of_body(xs)
}
