//! The setup of a chunk's block faces eight at a time: eye-relative plane and rectangle,
//! view-space corners, projection and the screen rectangle of pixel centres, the per-face
//! work of [`Renderer::draw_face`] before its depth test. A frame sets up ~8,000 faces for
//! ~1,400 that win a pixel (most are far and cover less than a pixel centre), and one at a
//! time that setup was a third of a frame.
//!
//! Exactness: every lane does [`Renderer::draw_face`]'s operations in its order (the
//! corner sums keep the face's axis order, `(axis term + u term) + v term`, by computing all
//! three orders and selecting), and the faces are then depth-tested one by one in the mesh's
//! order, so the same pixels win with the same face numbers. Faces the batch does not do
//! (inset boxes, corners behind the near plane, which need clipping) go through
//! [`Renderer::draw_face`] in their place in that order.
// Only the AVX2 path uses the batch.
#![cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]

use super::*;

/// Up to eight front-facing full-cube faces of one chunk mesh, as columns.
#[derive(Debug, Default)]
pub(super) struct FaceBatch {
    pub n: usize,
    /// Index into the mesh's face list.
    pub idx: [u32; 8],
    pub axis: [i32; 8],
    pub plane: [f32; 8],
    pub u: [[f32; 8]; 2],
    pub v: [[f32; 8]; 2],
}

/// What the batch found for one face.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Setup {
    /// No pixel centre in its rectangle: nothing to draw.
    Empty,
    /// Depth-test these pixels `(px0, px1, py0, py1)`.
    Rect([usize; 4]),
    /// A corner lies behind the near plane: [`Renderer::draw_face`] clips it.
    Clip,
}

impl FaceBatch {
    /// Adds the full-cube face `mf` (already found front-facing): its plane and rectangle
    /// relative to the eye, as [`Renderer::draw_face`] computes them from the cell's bounds.
    #[inline(always)]
    pub fn push(&mut self, idx: usize, mf: &MeshFace, eye: [f64; 3]) {
        let axis = (mf.dir / 2) as usize;
        let (ua, va) = ((axis + 1) % 3, (axis + 2) % 3);
        let lo = mf.pos.map(|x| x as f64);
        let rel = |a: usize, x: f64| (x - eye[a]) as f32;
        let plane_w = if mf.dir & 1 == 1 {
            lo[axis] + 1.0
        } else {
            lo[axis]
        };
        let n = self.n;
        self.idx[n] = idx as u32;
        self.axis[n] = axis as i32;
        self.plane[n] = rel(axis, plane_w);
        self.u[0][n] = rel(ua, lo[ua]);
        self.u[1][n] = rel(ua, lo[ua] + 1.0);
        self.v[0][n] = rel(va, lo[va]);
        self.v[1][n] = rel(va, lo[va] + 1.0);
        self.n = n + 1;
    }

    /// The setup of the batch's faces, in eight lanes.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub unsafe fn setup_avx2(
        &self,
        basis: &[[f32; 3]; 3],
        th: f32,
        tv: f32,
        (w, h): (f32, f32),
    ) -> [Setup; 8] {
        use std::arch::x86_64::*;
        let ld = |a: &[f32; 8]| _mm256_loadu_ps(a.as_ptr());
        let axis = _mm256_loadu_si256(self.axis.as_ptr().cast());
        let is0 = _mm256_castsi256_ps(_mm256_cmpeq_epi32(axis, _mm256_setzero_si256()));
        let is1 = _mm256_castsi256_ps(_mm256_cmpeq_epi32(axis, _mm256_set1_epi32(1)));
        // Per lane, the basis entry of world axis `(axis + r) % 3` in view row `i`.
        let pick = |i: usize, r: usize| {
            let s = |a: usize| _mm256_set1_ps(basis[i][(a + r) % 3]);
            _mm256_blendv_ps(_mm256_blendv_ps(s(2), s(1), is1), s(0), is0)
        };
        let (plane, u0, u1, v0, v1) = (
            ld(&self.plane),
            ld(&self.u[0]),
            ld(&self.u[1]),
            ld(&self.v[0]),
            ld(&self.v[1]),
        );
        let (su, sv) = (_mm256_sub_ps(u1, u0), _mm256_sub_ps(v1, v0));
        let mut c0 = [_mm256_setzero_ps(); 3];
        let mut eu = c0;
        let mut ev = c0;
        for i in 0..3 {
            let (ba, bu, bv) = (pick(i, 0), pick(i, 1), pick(i, 2));
            c0[i] = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(plane, ba), _mm256_mul_ps(u0, bu)),
                _mm256_mul_ps(v0, bv),
            );
            eu[i] = _mm256_mul_ps(su, bu);
            ev[i] = _mm256_mul_ps(sv, bv);
        }
        let c1 = [0, 1, 2].map(|i| _mm256_add_ps(c0[i], eu[i]));
        let c2 = [0, 1, 2].map(|i| _mm256_add_ps(c1[i], ev[i]));
        let c3 = [0, 1, 2].map(|i| _mm256_add_ps(c0[i], ev[i]));
        let near = _mm256_set1_ps(NEAR);
        let mut front = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
        for c in [&c0, &c1, &c2, &c3] {
            front = _mm256_and_ps(front, _mm256_cmp_ps::<_CMP_GE_OQ>(c[2], near));
        }
        let front = _mm256_movemask_ps(front);
        let (kx, ky) = (_mm256_set1_ps(0.5 * w / th), _mm256_set1_ps(0.5 * h / tv));
        let (hw, hh) = (_mm256_set1_ps(0.5 * w), _mm256_set1_ps(0.5 * h));
        let one = _mm256_set1_ps(1.0);
        let project = |c: &[__m256; 3]| {
            let iz = _mm256_div_ps(one, c[2]);
            (
                _mm256_add_ps(hw, _mm256_mul_ps(_mm256_mul_ps(c[0], iz), kx)),
                _mm256_sub_ps(hh, _mm256_mul_ps(_mm256_mul_ps(c[1], iz), ky)),
            )
        };
        let (sx0, sy0) = project(&c0);
        let (sx1, sy1) = project(&c1);
        let (sx2, sy2) = project(&c2);
        let (sx3, sy3) = project(&c3);
        let min4 = |a, b, c, d| _mm256_min_ps(_mm256_min_ps(a, b), _mm256_min_ps(c, d));
        let max4 = |a, b, c, d| _mm256_max_ps(_mm256_max_ps(a, b), _mm256_max_ps(c, d));
        let (x0, x1) = (min4(sx0, sx1, sx2, sx3), max4(sx0, sx1, sx2, sx3));
        let (y0, y1) = (min4(sy0, sy1, sy2, sy3), max4(sy0, sy1, sy2, sy3));
        // `ceil_to_index` and `floor_to_index`: clamp to [0, hi], truncate, and for the
        // ceiling add one where the truncation fell below.
        let (half, eps, zero) = (
            _mm256_set1_ps(0.5),
            _mm256_set1_ps(0.01),
            _mm256_setzero_ps(),
        );
        let clamp = |x, hi| _mm256_min_ps(_mm256_max_ps(x, zero), hi);
        let ceil = |x, hi| {
            let x = clamp(x, hi);
            let i = _mm256_cvttps_epi32(x);
            let below = _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_cvtepi32_ps(i), x);
            _mm256_sub_epi32(i, _mm256_castps_si256(below))
        };
        let floor = |x, hi| _mm256_cvttps_epi32(clamp(x, hi));
        let (wv, hv) = (_mm256_set1_ps(w), _mm256_set1_ps(h));
        let sub_eps = |x| _mm256_sub_ps(_mm256_sub_ps(x, half), eps);
        let add_eps = |x| _mm256_add_ps(_mm256_add_ps(x, half), eps);
        let mut r = [[0i32; 8]; 4];
        _mm256_storeu_si256(r[0].as_mut_ptr().cast(), ceil(sub_eps(x0), wv));
        _mm256_storeu_si256(r[1].as_mut_ptr().cast(), floor(add_eps(x1), wv));
        _mm256_storeu_si256(r[2].as_mut_ptr().cast(), ceil(sub_eps(y0), hv));
        _mm256_storeu_si256(r[3].as_mut_ptr().cast(), floor(add_eps(y1), hv));
        let mut out = [Setup::Empty; 8];
        for (l, o) in out.iter_mut().enumerate().take(self.n) {
            *o = if front >> l & 1 == 0 {
                Setup::Clip
            } else if r[0][l] >= r[1][l] || r[2][l] >= r[3][l] {
                Setup::Empty
            } else {
                Setup::Rect([r[0][l], r[1][l], r[2][l], r[3][l]].map(|x| x as usize))
            };
        }
        out
    }
}
