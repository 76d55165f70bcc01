//! The depth test of one axis-aligned face over its screen rectangle, the renderer's
//! hottest loop: for each pixel, the ray parameter `t` where the pixel's ray meets the
//! face's plane, and a win when the hit lies in the face rectangle, beyond the near plane
//! and nearer than the z-buffer.
//!
//! Two forms with the same IEEE operations in the same order per pixel, so the same pixels
//! win bit for bit (the render digest is unchanged by which one runs):
//!
//! - [`scan_scalar`]: portable; the compiler vectorises it four lanes wide on x86-64's SSE2
//!   baseline, with a scalar tail for the last `len % 4` pixels of each row.
//! - `scan_avx2`: eight lanes with explicit intrinsics, chosen at run time where the CPU
//!   has AVX2. A face covers about 22 pixels (5 or so a row), so the tail dominated the
//!   scalar form; here each row is whole 8-lane blocks whose lanes past the row's end are
//!   masked out. A masked lane stores back the value it loaded, so the buffers must have
//!   [`PAD`] elements of slack past the last pixel (and the column tables past the last
//!   column); the renderer allocates them so. No FMA: a fused multiply-add would round
//!   differently from the scalar form.

/// Slack, in elements, that the z-buffer, the face buffer and the per-column ray tables
/// carry past their last pixel, so that an 8-lane block starting at any pixel stays inside.
pub(crate) const PAD: usize = 8;

/// One face's depth test: its plane and rectangle in eye-relative coordinates (the plane on
/// the face's axis, the rectangle on its two in-plane axes `u` and `v`), and its face index.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FaceTest {
    pub plane: f32,
    pub u: [f32; 2],
    pub v: [f32; 2],
    pub k: u32,
    pub near: f32,
}

/// The pixels of one frame the test reads and writes, and the separable ray tables of the
/// face's three axes (`[axis, u, v]`): the ray of pixel `(i, j)` on axis `a` is
/// `rows[a][j] + cols[a][i]`.
pub(crate) struct ScanTarget<'a> {
    pub depth: &'a mut [f32],
    pub face_of: &'a mut [u32],
    pub width: usize,
    pub rows: [&'a [f32]; 3],
    pub cols: [&'a [f32]; 3],
}

/// Runs the test over pixels `px0..px1 × py0..py1`; true if the face won any pixel.
#[inline]
pub(crate) fn scan(
    target: ScanTarget<'_>,
    test: &FaceTest,
    (px0, px1, py0, py1): (usize, usize, usize, usize),
) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        let w = target.width;
        // The last block of the last row reads up to PAD − 1 elements past the rectangle.
        let room = py1 > py0
            && px1 > px0
            && target.depth.len() >= (py1 - 1) * w + px1 + PAD - 1
            && target.face_of.len() >= (py1 - 1) * w + px1 + PAD - 1
            && target.cols.iter().all(|c| c.len() >= px1 + PAD - 1)
            && target.rows.iter().all(|r| r.len() >= py1);
        if room && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present (checked above), and every load and store stays inside
            // the slices (the bounds just checked).
            return unsafe { scan_avx2(target, test, (px0, px1, py0, py1)) };
        }
    }
    scan_scalar(target, test, (px0, px1, py0, py1))
}

/// The portable form (see the module docs).
pub(crate) fn scan_scalar(
    target: ScanTarget<'_>,
    test: &FaceTest,
    (px0, px1, py0, py1): (usize, usize, usize, usize),
) -> bool {
    let ScanTarget {
        depth,
        face_of,
        width,
        rows,
        cols,
    } = target;
    let FaceTest {
        plane,
        u,
        v,
        k,
        near,
    } = *test;
    let span = px0..px1;
    let (ka, ku, kv) = (
        &cols[0][span.clone()],
        &cols[1][span.clone()],
        &cols[2][span],
    );
    let mut hit = false;
    #[allow(clippy::needless_range_loop)]
    for py in py0..py1 {
        let (ba, bu, bv) = (rows[0][py], rows[1][py], rows[2][py]);
        let span = py * width + px0..py * width + px1;
        let (depth, face_of) = (&mut depth[span.clone()], &mut face_of[span]);
        // Branch-free (selects, not branches) so that it vectorises.
        let pixels = depth.iter_mut().zip(face_of.iter_mut());
        for ((d, f), ((&ca, &cu), &cv)) in pixels.zip(ka.iter().zip(ku).zip(kv)) {
            let t = plane * (1.0 / (ba + ca));
            let hu = t * (bu + cu);
            let hv = t * (bv + cv);
            let win =
                (t > near) & (t < *d) & (hu >= u[0]) & (hu <= u[1]) & (hv >= v[0]) & (hv <= v[1]);
            *d = if win { t } else { *d };
            *f = if win { k } else { *f };
            hit |= win;
        }
    }
    hit
}

/// The 8-lane form (see the module docs).
///
/// # Safety
/// The CPU must have AVX2, and the slices must hold `(py1 − 1)·width + px1 + PAD − 1`
/// elements (`depth`, `face_of`), `px1 + PAD − 1` (each of `cols`) and `py1` (each of
/// `rows`), with `px0 < px1`, `py0 < py1`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn scan_avx2(
    target: ScanTarget<'_>,
    test: &FaceTest,
    (px0, px1, py0, py1): (usize, usize, usize, usize),
) -> bool {
    use std::arch::x86_64::*;
    let ScanTarget {
        depth,
        face_of,
        width,
        rows,
        cols,
    } = target;
    let splat = _mm256_set1_ps;
    let (plane, near, one) = (splat(test.plane), splat(test.near), splat(1.0));
    let (u0, u1, v0, v1) = (
        splat(test.u[0]),
        splat(test.u[1]),
        splat(test.v[0]),
        splat(test.v[1]),
    );
    let k = _mm256_castsi256_ps(_mm256_set1_epi32(test.k as i32));
    let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let (dp, fp) = (depth.as_mut_ptr(), face_of.as_mut_ptr().cast::<f32>());
    let (ca, cu, cv) = (cols[0].as_ptr(), cols[1].as_ptr(), cols[2].as_ptr());
    let mut any = _mm256_setzero_ps();
    // The per-lane test, the same for both layouts below.
    let test = |t: __m256, hu: __m256, hv: __m256, d: __m256, valid: __m256| {
        // Ordered comparisons: false with a NaN, as Rust's `<`, `>=`… are.
        let mut win = _mm256_and_ps(valid, _mm256_cmp_ps::<_CMP_GT_OQ>(t, near));
        win = _mm256_and_ps(win, _mm256_cmp_ps::<_CMP_LT_OQ>(t, d));
        win = _mm256_and_ps(win, _mm256_cmp_ps::<_CMP_GE_OQ>(hu, u0));
        win = _mm256_and_ps(win, _mm256_cmp_ps::<_CMP_LE_OQ>(hu, u1));
        win = _mm256_and_ps(win, _mm256_cmp_ps::<_CMP_GE_OQ>(hv, v0));
        _mm256_and_ps(win, _mm256_cmp_ps::<_CMP_LE_OQ>(hv, v1))
    };
    if px1 - px0 <= 4 {
        // A narrow face (most are: far faces span a few pixels): two rows a vector, the
        // low four lanes row `py`, the high four row `py + 1`.
        let pair = |lo: f32, hi: f32| _mm256_set_m128(_mm_set1_ps(hi), _mm_set1_ps(lo));
        let half = |p: *const f32| {
            let q = _mm_loadu_ps(p);
            _mm256_set_m128(q, q)
        };
        let quad = _mm256_setr_epi32(0, 1, 2, 3, 0, 1, 2, 3);
        let left = _mm256_set1_epi32((px1 - px0) as i32);
        let in_row = _mm256_castsi256_ps(_mm256_cmpgt_epi32(left, quad));
        let low_only = _mm256_castsi256_ps(_mm256_setr_epi32(-1, -1, -1, -1, 0, 0, 0, 0));
        let (cav, cuv, cvv) = (half(ca.add(px0)), half(cu.add(px0)), half(cv.add(px0)));
        let mut py = py0;
        while py < py1 {
            let two = py + 1 < py1;
            // Without a second row the high lanes redo row `py`, masked out.
            let q = if two { py + 1 } else { py };
            let (ba, bu, bv) = (
                pair(rows[0][py], rows[0][q]),
                pair(rows[1][py], rows[1][q]),
                pair(rows[2][py], rows[2][q]),
            );
            let (r0, r1) = (py * width + px0, q * width + px0);
            let valid = if two {
                in_row
            } else {
                _mm256_and_ps(in_row, low_only)
            };
            let t = _mm256_mul_ps(plane, _mm256_div_ps(one, _mm256_add_ps(ba, cav)));
            let hu = _mm256_mul_ps(t, _mm256_add_ps(bu, cuv));
            let hv = _mm256_mul_ps(t, _mm256_add_ps(bv, cvv));
            let d = _mm256_set_m128(_mm_loadu_ps(dp.add(r1)), _mm_loadu_ps(dp.add(r0)));
            let f = _mm256_set_m128(_mm_loadu_ps(fp.add(r1)), _mm_loadu_ps(fp.add(r0)));
            let win = test(t, hu, hv, d, valid);
            let (nd, nf) = (_mm256_blendv_ps(d, t, win), _mm256_blendv_ps(f, k, win));
            _mm_storeu_ps(dp.add(r0), _mm256_castps256_ps128(nd));
            _mm_storeu_ps(fp.add(r0), _mm256_castps256_ps128(nf));
            if two {
                _mm_storeu_ps(dp.add(r1), _mm256_extractf128_ps::<1>(nd));
                _mm_storeu_ps(fp.add(r1), _mm256_extractf128_ps::<1>(nf));
            }
            any = _mm256_or_ps(any, win);
            py += 2;
        }
        return _mm256_movemask_ps(any) != 0;
    }
    // An index loop: `enumerate().skip(py0)` would step through the rows above.
    #[allow(clippy::needless_range_loop)]
    for py in py0..py1 {
        let (ba, bu, bv) = (splat(rows[0][py]), splat(rows[1][py]), splat(rows[2][py]));
        let row = py * width;
        let mut x = px0;
        while x < px1 {
            // Lanes x .. min(x + 8, px1) are this row's pixels.
            let left = _mm256_set1_epi32((px1 - x) as i32);
            let valid = _mm256_castsi256_ps(_mm256_cmpgt_epi32(left, lane));
            let t = _mm256_mul_ps(
                plane,
                _mm256_div_ps(one, _mm256_add_ps(ba, _mm256_loadu_ps(ca.add(x)))),
            );
            let hu = _mm256_mul_ps(t, _mm256_add_ps(bu, _mm256_loadu_ps(cu.add(x))));
            let hv = _mm256_mul_ps(t, _mm256_add_ps(bv, _mm256_loadu_ps(cv.add(x))));
            let d = _mm256_loadu_ps(dp.add(row + x));
            let f = _mm256_loadu_ps(fp.add(row + x));
            let win = test(t, hu, hv, d, valid);
            _mm256_storeu_ps(dp.add(row + x), _mm256_blendv_ps(d, t, win));
            // The face indices as float bit patterns: a select moves bits, it never rounds.
            _mm256_storeu_ps(fp.add(row + x), _mm256_blendv_ps(f, k, win));
            any = _mm256_or_ps(any, win);
            x += 8;
        }
    }
    _mm256_movemask_ps(any) != 0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tiny deterministic generator for the test's inputs.
    fn lcg(s: &mut u64) -> f32 {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*s >> 40) as f32) / (1u64 << 24) as f32
    }

    /// Both forms, over random faces, rectangles and z-buffers (with NaN and infinite rays
    /// among them), write the same depth and face bits and report the same hit. The tables
    /// are on a dyadic grid (ray components multiples of 1/8 with a power-of-two axis term,
    /// bounds multiples of 1/8), so hits fall exactly on face edges and on the z-buffer's
    /// value often: the inclusive and strict comparisons are exercised at equality.
    #[test]
    fn the_avx2_form_matches_the_scalar_form_bit_for_bit() {
        let (w, h) = (37usize, 23usize);
        let mut s = 7u64;
        let grid = |s: &mut u64, n: f32| ((lcg(s) * n) as i32) as f32 / 8.0;
        let mut cols: [Vec<f32>; 3] =
            [0, 1, 2].map(|_| (0..w + PAD).map(|_| grid(&mut s, 17.0) - 1.0).collect());
        cols[0].iter_mut().for_each(|c| *c = 0.0);
        let mut rows: [Vec<f32>; 3] =
            [0, 1, 2].map(|_| (0..h).map(|_| grid(&mut s, 17.0) - 1.0).collect());
        rows[0] = (0..h).map(|j| [0.5, 1.0, 2.0][j % 3]).collect();
        cols[0][3] = f32::NAN;
        cols[1][5] = f32::INFINITY;
        cols[0][9] = -1.0; // a ray parallel to the plane in rows with axis term 1: t infinite
        let n = w * h + PAD;
        let depth0: Vec<f32> = (0..n).map(|_| 0.5 + grid(&mut s, 32.0)).collect();
        let face0: Vec<u32> = (0..n as u32).collect();
        let mut wins = 0;
        for trial in 0..400 {
            let x0 = (lcg(&mut s) * w as f32) as usize;
            let x1 = (x0 + 1 + (lcg(&mut s) * 20.0) as usize).min(w);
            let y0 = (lcg(&mut s) * h as f32) as usize;
            let y1 = (y0 + 1 + (lcg(&mut s) * 9.0) as usize).min(h);
            let u = [grid(&mut s, 8.0) - 1.0, grid(&mut s, 8.0)];
            let v = [grid(&mut s, 8.0) - 1.0, grid(&mut s, 8.0)];
            let test = FaceTest {
                plane: [0.5, 1.0, 2.0, 3.0][trial as usize % 4],
                u,
                v,
                k: 0x8000_0000 | trial,
                near: 0.05,
            };
            let run = |avx: bool| {
                let (mut d, mut f) = (depth0.clone(), face0.clone());
                let target = ScanTarget {
                    depth: &mut d,
                    face_of: &mut f,
                    width: w,
                    rows: [&rows[0][..], &rows[1], &rows[2]],
                    cols: [&cols[0][..], &cols[1], &cols[2]],
                };
                let hit = if avx {
                    scan(target, &test, (x0, x1, y0, y1))
                } else {
                    scan_scalar(target, &test, (x0, x1, y0, y1))
                };
                (hit, d.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), f)
            };
            let (a, b) = (run(true), run(false));
            assert_eq!(a, b, "trial {trial}: rect {x0}..{x1} × {y0}..{y1}");
            wins += b.0 as usize;
        }
        // The inputs exercise both outcomes.
        assert!(wins > 50 && wins < 390, "{wins} of 400 faces won a pixel");
    }
}
