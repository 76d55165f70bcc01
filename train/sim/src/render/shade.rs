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
        let atlas = texture::atlas();
        let fog_end = self.far();
        let fog_start = 0.6 * fog_end;
        let fog_k = 1.0 / (fog_end - fog_start);
        let mut lit = std::mem::take(&mut self.lit_row);
        let mut fogs = std::mem::take(&mut self.fog_row);
        for l in lit.iter_mut() {
            l.resize(w, 0.0);
        }
        fogs.resize(w, 0.0);
        let mut lanes = std::mem::take(&mut self.face_lanes);
        let simd = wide::avx2(self.portable);
        if simd {
            lanes.fill(&self.faces);
        }
        for j in 0..h {
            let row = j * w..(j + 1) * w;
            let base = [0, 1, 2].map(|a| self.row_base[a][j]);
            // Sky colour by the elevation of the row's centre ray.
            let sky = sky_colour(self.ray(j, w / 2));
            let (depth, face_of) = (&self.depth[row.clone()], &self.face_of[row.clone()]);

            wide::fog_row(
                !simd,
                &mut fogs,
                depth,
                base,
                &self.col_k,
                (fog_start, fog_k),
            );

            let ctx = LitRow {
                r: self,
                atlas,
                base,
                sky,
                depth,
                face_of,
            };
            let ids = &mut ids[row.clone()];
            let mut done = 0;
            #[cfg(target_arch = "x86_64")]
            if simd {
                // SAFETY: `wide::avx2` checked for AVX2; the rows have `w` entries each.
                done = unsafe { ctx.blocks_avx2(&lanes, &mut lit, &mut fogs, ids) };
            }
            for i in done..w {
                let c = ctx.pixel(i, &mut ids[i], &mut fogs[i]);
                (lit[0][i], lit[1][i], lit[2][i]) = (c[0], c[1], c[2]);
            }

            let out = &mut rgb[3 * row.start..3 * row.end];
            #[cfg(target_arch = "x86_64")]
            if simd {
                // SAFETY: `wide::avx2` checked for AVX2 (which implies SSSE3).
                unsafe {
                    blend_row_ssse3(out, [&lit[0][..], &lit[1][..], &lit[2][..]], &fogs, sky)
                };
                continue;
            }
            blend_row(out, [&lit[0][..], &lit[1][..], &lit[2][..]], &fogs, sky);
        }
        self.lit_row = lit;
        self.fog_row = fogs;
        self.face_lanes = lanes;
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
    assert!(out.len() == 3 * n && lit.iter().all(|c| c.len() == n));
    let mut i = 0;
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is always present on x86-64; every load reads 4 floats at i < n − 3
        // of slices of length n, and the stores go through a bounds-checked slice.
        unsafe {
            while i + 4 <= n {
                let mut px = [0u8; 16];
                _mm_storeu_si128(px.as_mut_ptr().cast(), blend4(lit, fog, sky, i));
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
    blend_tail(out, lit, fog, sky, i);
}

/// Pixels `from..` of [`blend_row`], one at a time.
#[inline(always)]
fn blend_tail(out: &mut [u8], lit: [&[f32]; 3], fog: &[f32], sky: [f32; 3], from: usize) {
    let [r, g, b] = lit;
    for i in from..fog.len() {
        let f = fog[i];
        out[3 * i] = (r[i] + (sky[0] - r[i]) * f) as u8;
        out[3 * i + 1] = (g[i] + (sky[1] - g[i]) * f) as u8;
        out[3 * i + 2] = (b[i] + (sky[2] - b[i]) * f) as u8;
    }
}

/// Pixels `i..i + 4` of [`blend_row`] as bytes `[r0 r1 r2 r3 g0 g1 g2 g3 b0 b1 b2 b3 0 0 0 0]`.
///
/// # Safety
/// `i + 4` must be at most the length of `fog` and of each of `lit` (SSE2 is part of the
/// x86-64 baseline).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn blend4(
    lit: [&[f32]; 3],
    fog: &[f32],
    sky: [f32; 3],
    i: usize,
) -> std::arch::x86_64::__m128i {
    use std::arch::x86_64::*;
    let f = _mm_loadu_ps(fog.as_ptr().add(i));
    let ch = |c: &[f32], s: f32| {
        let l = _mm_loadu_ps(c.as_ptr().add(i));
        _mm_cvttps_epi32(_mm_add_ps(l, _mm_mul_ps(_mm_sub_ps(_mm_set1_ps(s), l), f)))
    };
    let (vr, vg, vb) = (ch(lit[0], sky[0]), ch(lit[1], sky[1]), ch(lit[2], sky[2]));
    let rg = _mm_packs_epi32(vr, vg);
    _mm_packus_epi16(rg, _mm_packs_epi32(vb, _mm_setzero_si128()))
}

/// [`blend_row`] with the bytes put in RGB order by one shuffle (SSSE3) and stored 12 at a
/// time, instead of twelve byte stores: the same arithmetic, so the same bytes.
///
/// # Safety
/// The CPU must have SSSE3.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "ssse3")]
unsafe fn blend_row_ssse3(out: &mut [u8], lit: [&[f32]; 3], fog: &[f32], sky: [f32; 3]) {
    use std::arch::x86_64::*;
    let n = fog.len();
    let [r, g, b] = lit;
    assert!(out.len() == 3 * n && r.len() == n && g.len() == n && b.len() == n);
    // From [r0 r1 r2 r3 g0 g1 g2 g3 b0 b1 b2 b3 · · · ·] to [r0 g0 b0 r1 g1 b1 …].
    let order = _mm_setr_epi8(0, 4, 8, 1, 5, 9, 2, 6, 10, 3, 7, 11, -1, -1, -1, -1);
    let mut i = 0;
    while i + 4 <= n {
        let px = _mm_shuffle_epi8(blend4(lit, fog, sky, i), order);
        // Twelve bytes: eight, then four.
        let o = out.as_mut_ptr().add(3 * i);
        _mm_storel_epi64(o.cast(), px);
        let hi = _mm_cvtsi128_si32(_mm_srli_si128::<8>(px));
        o.add(8).cast::<i32>().write_unaligned(hi);
        i += 4;
    }
    blend_tail(out, lit, fog, sky, i);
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

/// The faces of a frame as columns, what the 8-lane shading path gathers by face index:
/// `tex_axis` is the face's atlas offset times 4 plus its axis (or −1 for a face without a
/// texture, which that path leaves to [`LitRow::pixel`]), then its texel origin, flat shade
/// and id.
#[derive(Debug, Default)]
pub(super) struct FaceLanes {
    tex_axis: Vec<i32>,
    ou: Vec<f32>,
    ov: Vec<f32>,
    shade: Vec<f32>,
    id: Vec<u32>,
}

impl FaceLanes {
    /// The columns of `faces`; they grow only when the face list's capacity does (a
    /// renderer whose face list stopped growing allocates nothing here).
    fn fill(&mut self, faces: &Vec<DrawFace>) {
        let cap = faces.capacity();
        self.tex_axis.clear();
        self.tex_axis.reserve(cap);
        for c in [&mut self.ou, &mut self.ov, &mut self.shade] {
            c.clear();
            c.reserve(cap);
        }
        self.id.clear();
        self.id.reserve(cap);
        for f in faces {
            // `ua = (axis + 1) % 3`.
            let axis = (f.ua as i32 + 2) % 3;
            let textured = f.tex != NO_TEX && f.tex < (1 << 29);
            self.tex_axis.push(if textured {
                (f.tex as i32) << 2 | axis
            } else {
                -1
            });
            self.ou.push(f.origin[0]);
            self.ov.push(f.origin[1]);
            self.shade.push(f.shade);
            self.id.push(f.id);
        }
    }
}

/// One row of the shading pass: what every pixel's colour reads.
struct LitRow<'a> {
    r: &'a Renderer,
    atlas: &'a Atlas,
    base: [f32; 3],
    sky: [f32; 3],
    depth: &'a [f32],
    face_of: &'a [u32],
}

impl LitRow<'_> {
    /// The lit colour of pixel `i` of the row (before fog), setting its id (and its fog to
    /// 0 for the sky): the portable form, and the reference the 8-lane path equals.
    #[inline(always)]
    fn pixel(&self, i: usize, id: &mut u32, fog: &mut f32) -> [f32; 3] {
        let (k, t, base) = (self.face_of[i], self.depth[i], self.base);
        let col_k = &self.r.col_k;
        if k == NO_FACE {
            *id = 0;
            *fog = 0.0;
            self.sky
        } else if k >= QUAD_BIT {
            let q = &self.r.quads[(k & !QUAD_BIT) as usize];
            *id = q.id;
            let d = [
                base[0] + col_k[0][i],
                base[1] + col_k[1][i],
                base[2] + col_k[2][i],
            ];
            quad_colour(q, d, t)
        } else {
            let fc = &self.r.faces[k as usize];
            *id = fc.id;
            let (ua, va) = (fc.ua as usize, fc.va as usize);
            let (du, dv) = (base[ua] + col_k[ua][i], base[va] + col_k[va][i]);
            let tu = ((t * du - fc.origin[0]) * 16.0) as i32 & 15;
            let tv = ((t * dv - fc.origin[1]) * 16.0) as i32 & 15;
            fc.colour(&self.atlas.texels, tu, tv)
        }
    }

    /// The row's whole 8-pixel blocks; returns how many pixels it did (the caller does the
    /// rest with [`LitRow::pixel`]). A block whose pixels all show textured block faces is
    /// done in eight lanes: the face's columns and the texel gathered by index, then the
    /// operations of [`LitRow::pixel`] in the same order (the truncating conversion equals
    /// `as i32` for every texel coordinate a frame can hold: they are within the view
    /// distance, far below 2³¹). An all-sky block is filled; any other block (mob parts,
    /// untextured faces, a mix with the sky) goes pixel by pixel.
    ///
    /// # Safety
    /// The CPU must have AVX2; `lit`, `fogs` and `ids` must hold the row (`face_of.len()`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn blocks_avx2(
        &self,
        lanes: &FaceLanes,
        lit: &mut [Vec<f32>; 3],
        fogs: &mut [f32],
        ids: &mut [u32],
    ) -> usize {
        use std::arch::x86_64::*;
        let w = self.face_of.len();
        assert!(
            self.depth.len() == w
                && ids.len() == w
                && fogs.len() == w
                && lit.iter().all(|l| l.len() == w)
                && self.r.col_k.iter().all(|c| c.len() >= w)
        );
        let nfaces = lanes.tex_axis.len() as i32;
        let ntex = self.atlas.packed.len() as i32;
        let (ta_p, ou_p, ov_p) = (
            lanes.tex_axis.as_ptr(),
            lanes.ou.as_ptr(),
            lanes.ov.as_ptr(),
        );
        let (sh_p, id_p) = (lanes.shade.as_ptr(), lanes.id.as_ptr().cast::<i32>());
        let atlas_p = self.atlas.packed.as_ptr().cast::<i32>();
        let col = [0, 1, 2].map(|a| self.r.col_k[a].as_ptr());
        let base = self.base.map(|b| _mm256_set1_ps(b));
        let (none, sixteen, fifteen, byte) = (
            _mm256_set1_epi32(-1),
            _mm256_set1_ps(16.0),
            _mm256_set1_epi32(15),
            _mm256_set1_epi32(255),
        );
        let (zero, one) = (_mm256_setzero_si256(), _mm256_set1_epi32(1));
        let mut i = 0;
        while i + 8 <= w {
            let k = _mm256_loadu_si256(self.face_of.as_ptr().add(i).cast());
            let hi = _mm256_srli_epi32::<30>(k);
            let block = _mm256_testz_si256(hi, hi) == 1
                && _mm256_movemask_epi8(_mm256_cmpgt_epi32(k, _mm256_set1_epi32(nfaces - 1))) == 0;
            // A block inside one face (common near the eye) reads its columns once.
            let k0 = _mm256_cvtsi256_si32(k);
            let uniform =
                block && _mm256_movemask_epi8(_mm256_cmpeq_epi32(k, _mm256_set1_epi32(k0))) == -1;
            let k0 = k0 as usize;
            let gi = |p: *const i32| {
                if uniform {
                    _mm256_set1_epi32(*p.add(k0))
                } else {
                    _mm256_i32gather_epi32::<4>(p, k)
                }
            };
            let gf = |p: *const f32| {
                if uniform {
                    _mm256_set1_ps(*p.add(k0))
                } else {
                    _mm256_i32gather_ps::<4>(p, k)
                }
            };
            let ta = if block { gi(ta_p) } else { none };
            if !block || _mm256_movemask_epi8(_mm256_cmpeq_epi32(ta, none)) != 0 {
                let sky = _mm256_movemask_epi8(_mm256_cmpeq_epi32(k, none)) == -1;
                for p in i..i + 8 {
                    let c = if sky {
                        (ids[p], fogs[p]) = (0, 0.0);
                        self.sky
                    } else {
                        self.pixel(p, &mut ids[p], &mut fogs[p])
                    };
                    (lit[0][p], lit[1][p], lit[2][p]) = (c[0], c[1], c[2]);
                }
                i += 8;
                continue;
            }
            let axis = _mm256_and_si256(ta, _mm256_set1_epi32(3));
            let tex = _mm256_srli_epi32::<2>(ta);
            let t = _mm256_loadu_ps(self.depth.as_ptr().add(i));
            let d = [0, 1, 2].map(|a| _mm256_add_ps(base[a], _mm256_loadu_ps(col[a].add(i))));
            let is0 = _mm256_castsi256_ps(_mm256_cmpeq_epi32(axis, zero));
            let is1 = _mm256_castsi256_ps(_mm256_cmpeq_epi32(axis, one));
            // (ua, va) = (1, 2), (2, 0), (0, 1) for axes 0, 1, 2.
            let du = _mm256_blendv_ps(_mm256_blendv_ps(d[0], d[2], is1), d[1], is0);
            let dv = _mm256_blendv_ps(_mm256_blendv_ps(d[1], d[0], is1), d[2], is0);
            let ou = gf(ou_p);
            let ov = gf(ov_p);
            let texel = |d: __m256, o: __m256| {
                let x = _mm256_mul_ps(_mm256_sub_ps(_mm256_mul_ps(t, d), o), sixteen);
                _mm256_and_si256(_mm256_cvttps_epi32(x), fifteen)
            };
            let (tu, tv) = (texel(du, ou), texel(dv, ov));
            let at = _mm256_add_epi32(tex, _mm256_or_si256(tu, _mm256_slli_epi32::<4>(tv)));
            if _mm256_movemask_epi8(_mm256_cmpgt_epi32(at, _mm256_set1_epi32(ntex - 1))) != 0 {
                // Never for a face the renderer built; the checked path then reports it.
                for p in i..i + 8 {
                    let c = self.pixel(p, &mut ids[p], &mut fogs[p]);
                    (lit[0][p], lit[1][p], lit[2][p]) = (c[0], c[1], c[2]);
                }
                i += 8;
                continue;
            }
            let c = _mm256_i32gather_epi32::<4>(atlas_p, at);
            let shade = gf(sh_p);
            let channel = |c: __m256i| _mm256_mul_ps(_mm256_cvtepi32_ps(c), shade);
            let r = channel(_mm256_and_si256(c, byte));
            let g = channel(_mm256_and_si256(_mm256_srli_epi32::<8>(c), byte));
            let b = channel(_mm256_srli_epi32::<16>(c));
            _mm256_storeu_ps(lit[0].as_mut_ptr().add(i), r);
            _mm256_storeu_ps(lit[1].as_mut_ptr().add(i), g);
            _mm256_storeu_ps(lit[2].as_mut_ptr().add(i), b);
            let id = gi(id_p);
            _mm256_storeu_si256(ids.as_mut_ptr().add(i).cast(), id);
            i += 8;
        }
        i
    }
}
