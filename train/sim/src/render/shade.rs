//! The shading pass: each pixel once from the face that won it (texture, flat shade, sky
//! light, fog), the sky, and the translucent water blended over the opaque scene.

use super::*;

impl Renderer {
    /// Colours every pixel once from the face that won its depth test, or the sky.
    ///
    /// Row by row in three passes: the fog factor of every pixel (a plain map, vectorised),
    /// the lit colour of the face at each pixel (the texel lookups), and the blend to the
    /// sky colour with the conversion to bytes (vectorised). The colour of a sky pixel is the
    /// sky's with fog 0; each pixel's arithmetic is the one-pass form's, in the same order.
    pub(crate) fn shade(&mut self, rgb: &mut [u8], ids: &mut [u32]) {
        let (w, h) = (self.camera.width, self.camera.height);
        let atlas = &texture::atlas().texels[..];
        let fog_end = self.far();
        let fog_start = 0.6 * fog_end;
        let fog_k = 1.0 / (fog_end - fog_start);
        let mut lit = std::mem::take(&mut self.lit_row);
        let mut fogs = std::mem::take(&mut self.fog_row);
        for l in lit.iter_mut() {
            l.resize(w, 0.0);
        }
        fogs.resize(w, 0.0);
        let [cx, cy, cz] = &self.col_k;
        for j in 0..h {
            let row = j * w..(j + 1) * w;
            let base = [0, 1, 2].map(|a| self.row_base[a][j]);
            // Sky colour by the elevation of the row's centre ray.
            let sky = sky_colour(self.ray(j, w / 2));
            let (depth, face_of) = (&self.depth[row.clone()], &self.face_of[row.clone()]);

            let cols = cx.iter().zip(cy).zip(cz);
            for ((f, &t), ((&x, &y), &z)) in fogs.iter_mut().zip(depth).zip(cols) {
                let len = ray_len([base[0] + x, base[1] + y, base[2] + z]);
                *f = ((t * len - fog_start) * fog_k).clamp(0.0, 1.0);
            }

            let [lr, lg, lb] = &mut lit;
            let ids = &mut ids[row.clone()];
            for i in 0..w {
                let (k, t) = (face_of[i], depth[i]);
                let c = if k == NO_FACE {
                    ids[i] = 0;
                    fogs[i] = 0.0;
                    sky
                } else if k >= QUAD_BIT {
                    let q = &self.quads[(k & !QUAD_BIT) as usize];
                    ids[i] = q.id;
                    let d = [base[0] + cx[i], base[1] + cy[i], base[2] + cz[i]];
                    quad_colour(q, d, t)
                } else {
                    let fc = &self.faces[k as usize];
                    ids[i] = fc.id;
                    let (ua, va) = (fc.ua as usize, fc.va as usize);
                    let (du, dv) = (base[ua] + self.col_k[ua][i], base[va] + self.col_k[va][i]);
                    let tu = ((t * du - fc.origin[0]) * 16.0) as i32 & 15;
                    let tv = ((t * dv - fc.origin[1]) * 16.0) as i32 & 15;
                    fc.colour(atlas, tu, tv)
                };
                (lr[i], lg[i], lb[i]) = (c[0], c[1], c[2]);
            }

            blend_row(
                &mut rgb[3 * row.start..3 * row.end],
                [&lr[..], &lg[..], &lb[..]],
                &fogs,
                sky,
            );
        }
        self.lit_row = lit;
        self.fog_row = fogs;
    }

    /// Blends the water pass over the shaded frame: where a water surface lies in front of
    /// the opaque scene, the pixel takes the water's id and its colour becomes the water's
    /// (textured, shaded and fogged like a block face) over what lies behind, with an opacity
    /// that grows with the distance the ray travels through the water: `1 − (1 − 0.45) ·
    /// e^(−0.25 · d)` (d in blocks), so shallows show their floor and deep water reads blue.
    pub(super) fn shade_water(&self, rgb: &mut [u8], ids: &mut [u32]) {
        let w = self.camera.width;
        let atlas = &texture::atlas().texels[..];
        let fog_end = self.far();
        let fog_start = 0.6 * fog_end;
        let fog_k = 1.0 / (fog_end - fog_start);
        let mut sky_row = (usize::MAX, [0.0f32; 3]);
        for (k, &wf) in self.wface[..w * self.camera.height].iter().enumerate() {
            if wf == NO_FACE {
                continue;
            }
            let (j, i) = (k / w, k % w);
            if sky_row.0 != j {
                sky_row = (j, sky_colour(self.ray(j, w / 2)));
            }
            let sky = sky_row.1;
            let fc = &self.faces[wf as usize];
            let d = self.ray(j, i);
            let (t, behind, len) = (self.wdepth[k], self.depth[k], ray_len(d));
            let (ua, va) = (fc.ua as usize, fc.va as usize);
            let tu = ((t * d[ua] - fc.origin[0]) * 16.0) as i32 & 15;
            let tv = ((t * d[va] - fc.origin[1]) * 16.0) as i32 & 15;
            let lit = fc.colour(atlas, tu, tv);
            let fog = ((t * len - fog_start) * fog_k).clamp(0.0, 1.0);
            // Through the water to the opaque hit (or the far limit for sky pixels).
            let through = ((behind - t) * len).max(0.0);
            let alpha = 1.0 - 0.55 * (-0.25 * through).exp();
            let out = &mut rgb[3 * k..3 * k + 3];
            for c in 0..3 {
                let water = lit[c] + (sky[c] - lit[c]) * fog;
                out[c] = (water * alpha + out[c] as f32 * (1.0 - alpha)) as u8;
            }
            ids[k] = fc.id;
        }
    }
}

/// `out[3i + c] = (lit[c][i] + (sky[c] − lit[c][i]) · fog[i]) as u8` for a row. On x86-64
/// four pixels at a time in SSE2 (part of the x86-64 baseline): the same IEEE operations,
/// and a truncating conversion with saturating packs that equals `as u8` for every value
/// this blend can produce (finite, below 2³¹: lit and sky colours are at most 255 and
/// `fog` is in [0, 1]).
#[inline]
fn blend_row(out: &mut [u8], lit: [&[f32]; 3], fog: &[f32], sky: [f32; 3]) {
    let n = fog.len();
    let [r, g, b] = lit;
    let mut i = 0;
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is always present on x86-64; every load reads 4 floats at i < n − 3
        // of slices of length n, and the stores go through a bounds-checked slice.
        unsafe {
            let sv = sky.map(|c| _mm_set1_ps(c));
            while i + 4 <= n {
                let f = _mm_loadu_ps(fog.as_ptr().add(i));
                let ch = |c: &[f32], k: usize| {
                    let l = _mm_loadu_ps(c.as_ptr().add(i));
                    _mm_cvttps_epi32(_mm_add_ps(l, _mm_mul_ps(_mm_sub_ps(sv[k], l), f)))
                };
                let (vr, vg, vb) = (ch(r, 0), ch(g, 1), ch(b, 2));
                let rg = _mm_packs_epi32(vr, vg);
                let b0 = _mm_packs_epi32(vb, _mm_setzero_si128());
                let mut px = [0u8; 16];
                _mm_storeu_si128(px.as_mut_ptr().cast(), _mm_packus_epi16(rg, b0));
                let o = &mut out[3 * i..3 * i + 12];
                for k in 0..4 {
                    o[3 * k] = px[k];
                    o[3 * k + 1] = px[4 + k];
                    o[3 * k + 2] = px[8 + k];
                }
                i += 4;
            }
        }
    }
    for i in i..n {
        let f = fog[i];
        out[3 * i] = (r[i] + (sky[0] - r[i]) * f) as u8;
        out[3 * i + 1] = (g[i] + (sky[1] - g[i]) * f) as u8;
        out[3 * i + 2] = (b[i] + (sky[2] - b[i]) * f) as u8;
    }
}

/// Minecraft's flat shade for a unit normal, blended by its squared components so that
/// axis-aligned normals get exactly [`SHADE`] and a turning face changes smoothly.
pub(super) fn shade_of(n: [f32; 3]) -> f32 {
    let y = if n[1] > 0.0 { SHADE[3] } else { SHADE[2] };
    n[0] * n[0] * SHADE[0] + n[1] * n[1] * y + n[2] * n[2] * SHADE[4]
}

/// The lit colour (before fog) of oriented face `q` at ray parameter `t` along `d` (out of
/// line: mobs cover few pixels, and the block loop stays small).
#[inline(never)]
pub(super) fn quad_colour(q: &QuadFace, d: [f32; 3], t: f32) -> [f32; 3] {
    let h = d.map(|x| x * t);
    let uv = [0, 1].map(|e| {
        let x = h[0] * q.a[e][0] + h[1] * q.a[e][1] + h[2] * q.a[e][2] - q.c[e];
        // Truncation maps the slack just below 0 to texel 0.
        ((x * q.size[e]) as i32).min(q.size[e] as i32 - 1)
    });
    let [sw, sh] = q.size.map(|x| x as i32);
    let p = model::texel(&q.tex.pattern, uv[0], uv[1], sw, sh, q.seed);
    let noise = NOISE[(q.seed as usize).wrapping_add((uv[0] | uv[1] << 4) as usize) & 255] as f32;
    let lit = q.shade * (0.9 + noise * (0.2 / 255.0));
    [0, 1, 2].map(|c| (q.tex.pal[p][c] as f32 * lit).min(255.0))
}

pub(super) const HORIZON: [f32; 3] = [192.0, 216.0, 255.0];

pub(super) const ZENITH: [f32; 3] = [120.0, 167.0, 255.0];

/// The sky's colour along ray `d`: horizon to zenith by its elevation.
#[inline]
pub(super) fn sky_colour(d: [f32; 3]) -> [f32; 3] {
    let e = (d[1] / ray_len(d)).clamp(0.0, 1.0);
    [0, 1, 2].map(|c| HORIZON[c] + (ZENITH[c] - HORIZON[c]) * e)
}
