//! The shading pass: each pixel once from the face that won it (texture, flat shade, sky
//! light, fog), the sky, and the translucent water blended over the opaque scene.

use super::*;

impl Renderer {
    /// Colours every pixel once from the face that won its depth test, or the sky.
    pub(crate) fn shade(&self, rgb: &mut [u8], ids: &mut [u32]) {
        let (w, h) = (self.camera.width, self.camera.height);
        let atlas = &texture::atlas().texels[..];
        let fog_end = self.far();
        let fog_start = 0.6 * fog_end;
        let fog_k = 1.0 / (fog_end - fog_start);
        for j in 0..h {
            let row = j * w..(j + 1) * w;
            let base = [0, 1, 2].map(|a| self.row_base[a][j]);
            let [cx, cy, cz] = &self.col_k;
            // Sky colour by the elevation of the row's centre ray.
            let sky_f = sky_colour(self.ray(j, w / 2));
            let sky = sky_f.map(|c| c as u8);
            let pixels = rgb[3 * row.start..3 * row.end]
                .chunks_exact_mut(3)
                .zip(&mut ids[row.clone()])
                .zip(&self.face_of[row.clone()])
                .zip(&self.depth[row.clone()]);
            for (i, (((out, id), &k), &t)) in pixels.enumerate() {
                // One compare for block faces: sky and oriented faces both have the high bit.
                if k >= QUAD_BIT {
                    if k == NO_FACE {
                        *id = 0;
                        out.copy_from_slice(&sky);
                    } else {
                        let q = &self.quads[(k & !QUAD_BIT) as usize];
                        let d = [base[0] + cx[i], base[1] + cy[i], base[2] + cz[i]];
                        let fog = ((t * ray_len(d) - fog_start) * fog_k).clamp(0.0, 1.0);
                        *id = q.id;
                        shade_quad(q, d, t, fog, &sky_f, out);
                    }
                    continue;
                }
                let fc = &self.faces[k as usize];
                *id = fc.id;
                let a = fc.axis as usize;
                let (ua, va) = ((a + 1) % 3, (a + 2) % 3);
                let d = [base[0] + cx[i], base[1] + cy[i], base[2] + cz[i]];
                let tu = ((t * d[ua] - fc.origin[0]) * 16.0) as i32 & 15;
                let tv = ((t * d[va] - fc.origin[1]) * 16.0) as i32 & 15;
                let lit = fc.colour(atlas, tu, tv);
                let fog = ((t * ray_len(d) - fog_start) * fog_k).clamp(0.0, 1.0);
                for c in 0..3 {
                    out[c] = (lit[c] + (sky_f[c] - lit[c]) * fog) as u8;
                }
            }
        }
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
        for (k, &wf) in self.wface.iter().enumerate() {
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
            let a = fc.axis as usize;
            let (ua, va) = ((a + 1) % 3, (a + 2) % 3);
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

/// Minecraft's flat shade for a unit normal, blended by its squared components so that
/// axis-aligned normals get exactly [`SHADE`] and a turning face changes smoothly.
pub(super) fn shade_of(n: [f32; 3]) -> f32 {
    let y = if n[1] > 0.0 { SHADE[3] } else { SHADE[2] };
    n[0] * n[0] * SHADE[0] + n[1] * n[1] * y + n[2] * n[2] * SHADE[4]
}

/// The colour of oriented face `q` at ray parameter `t` along `d` (out of line: mobs cover
/// few pixels, and the block loop stays small).
#[inline(never)]
pub(super) fn shade_quad(
    q: &QuadFace,
    d: [f32; 3],
    t: f32,
    fog: f32,
    sky: &[f32; 3],
    out: &mut [u8],
) {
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
    for c in 0..3 {
        let l = (q.tex.pal[p][c] as f32 * lit).min(255.0);
        out[c] = (l + (sky[c] - l) * fog) as u8;
    }
}

pub(super) const HORIZON: [f32; 3] = [192.0, 216.0, 255.0];

pub(super) const ZENITH: [f32; 3] = [120.0, 167.0, 255.0];

/// The sky's colour along ray `d`: horizon to zenith by its elevation.
#[inline]
pub(super) fn sky_colour(d: [f32; 3]) -> [f32; 3] {
    let e = (d[1] / ray_len(d)).clamp(0.0, 1.0);
    [0, 1, 2].map(|c| HORIZON[c] + (ZENITH[c] - HORIZON[c]) * e)
}
