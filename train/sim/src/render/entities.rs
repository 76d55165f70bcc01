//! Mobs and arrows: posed multi-part models drawn as oriented quads into the z-buffer.

use super::*;

impl Renderer {
    /// Draws `mob` as its posed model, every pixel with id `id`; nothing when the model's
    /// bounding box is outside the frustum or beyond [`Renderer::far`].
    pub(super) fn draw_mob(
        &mut self,
        eye: [f64; 3],
        mob: &Mob,
        id: u32,
        basis: &[[f32; 3]; 3],
        th: f32,
        tv: f32,
    ) {
        let pose = Pose::new(mob.kind, &mob.body);
        let (lo, hi) = pose.bounds();
        let (lo, hi) = (
            [0, 1, 2].map(|a| lo[a] - eye[a]),
            [0, 1, 2].map(|a| hi[a] - eye[a]),
        );
        let gap = [0, 1, 2].map(|a| lo[a].max(-hi[a]).max(0.0));
        let far = self.far() as f64;
        if gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2] > far * far
            || box_outside_frustum(lo, hi, basis, th, tv)
        {
            return;
        }
        let kind_seed = (mob.kind as u32) << 8;
        for (pi, part) in pose.model.parts.iter().enumerate() {
            let placed = pose.place(part);
            let look = BoxLook {
                size: part.size,
                tex: part.tex,
                front: part.front,
                seed: kind_seed | (pi as u32) << 3,
                id,
            };
            self.draw_box(eye, &placed, &look, basis, th, tv);
        }
    }

    /// Draws an oriented box (`placed`: a corner and three edge vectors, world coordinates)
    /// as six oriented quads with `look`'s texture and id.
    pub(super) fn draw_box(
        &mut self,
        eye: [f64; 3],
        placed: &PlacedPart,
        look: &BoxLook,
        basis: &[[f32; 3]; 3],
        th: f32,
        tv: f32,
    ) {
        {
            let o = [0, 1, 2].map(|a| (placed.corner[a] - eye[a]) as f32);
            let e = placed.edges.map(|v| v.map(|x| x as f32));
            for dir in 0..6u8 {
                let axis = (dir / 2) as usize;
                // Texel axes: horizontal then up on the sides, x then z on top and bottom.
                let (ua, va) = match axis {
                    0 => (2, 1),
                    1 => (0, 2),
                    _ => (0, 1),
                };
                let positive = dir & 1 == 1;
                let p0 = if positive {
                    [0, 1, 2].map(|i| o[i] + e[axis][i])
                } else {
                    o
                };
                let sign = if positive { 1.0 } else { -1.0 };
                let n = e[axis].map(|x| sign * x);
                let Some((a, c)) = self.draw_quad(p0, [e[ua], e[va]], n, basis, th, tv) else {
                    continue;
                };
                let nl = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                let tex = match look.front {
                    Some(f) if dir == 5 => f,
                    _ => look.tex,
                };
                self.quads.push(QuadFace {
                    a,
                    c,
                    size: [look.size[ua], look.size[va]],
                    shade: shade_of(n.map(|x| x / nl)),
                    tex,
                    seed: mix32(look.seed | dir as u32),
                    id: look.id,
                });
            }
        }
    }

    /// Draws an arrow: a shaft along its facing with a grey head and white fletching, each an
    /// oriented box, all with the arrow's id.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn draw_arrow(
        &mut self,
        eye: [f64; 3],
        arrow: &Projectile,
        id: u32,
        basis: &[[f32; 3]; 3],
        th: f32,
        tv: f32,
    ) {
        let f = arrow.facing;
        let gap = [0, 1, 2].map(|a| arrow.pos[a] - eye[a]);
        let far = self.far() as f64;
        if gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2] > (far - 1.0).powi(2) {
            return;
        }
        // Two unit vectors across the shaft.
        let up = if f[1].abs() > 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let s = cross(up, f);
        let sn = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
        let s = s.map(|x| x / sn);
        let u = cross(f, s);
        // (start, end) along the facing from the arrow's position, and thickness, blocks:
        // the position is the tip's end, the shaft trails behind it.
        const PARTS: [(f64, f64, f64, &Tex); 3] = [
            (-0.5, -0.08, 0.05, &ARROW_SHAFT),
            (-0.08, 0.0, 0.08, &ARROW_HEAD),
            (-0.5, -0.38, 0.11, &ARROW_FLETCH),
        ];
        for (k, &(a, b, w, tex)) in PARTS.iter().enumerate() {
            let corner = [0, 1, 2].map(|i| arrow.pos[i] + f[i] * a - (s[i] + u[i]) * w / 2.0);
            let placed = PlacedPart {
                corner,
                edges: [s.map(|x| x * w), u.map(|x| x * w), f.map(|x| x * (b - a))],
            };
            let look = BoxLook {
                size: [1.0, 1.0, ((b - a) * 16.0) as f32],
                tex,
                front: None,
                seed: 0xa770_0000 | (k as u32) << 3,
                id,
            };
            self.draw_box(eye, &placed, &look, basis, th, tv);
        }
    }

    /// Draws the parallelogram `p0 + s·e[0] + r·e[1]` (`s, r ∈ [0, 1]`, eye-relative, edges
    /// at right angles) with outward normal `n` into the z-buffer as oriented face number
    /// `self.quads.len()`: per pixel `t = (n·p0)/(n·d)`, inside when both edge coordinates
    /// of the hit are in `[0, 1]`. Back faces are culled. Returns the texel mapping of
    /// [`QuadFace`] if it won any pixel; the caller then pushes the face.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn draw_quad(
        &mut self,
        p0: [f32; 3],
        e: [[f32; 3]; 2],
        n: [f32; 3],
        basis: &[[f32; 3]; 3],
        th: f32,
        tv: f32,
    ) -> Option<([[f32; 3]; 2], [f32; 2])> {
        let dot3 = |a: [f32; 3], b: [f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let np = dot3(n, p0);
        // The eye (the origin) must be on the outer side of the plane.
        if np >= 0.0 {
            return None;
        }
        let view = |p: [f32; 3]| [dot3(basis[0], p), dot3(basis[1], p), dot3(basis[2], p)];
        let add = |a: [f32; 3], b: [f32; 3]| [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
        let p1 = add(p0, e[0]);
        let corners = [view(p0), view(p1), view(add(p1, e[1])), view(add(p0, e[1]))];
        let (px0, px1, py0, py1) = self.screen_rect(&corners, th, tv)?;
        let a = e.map(|v| {
            let k = 1.0 / dot3(v, v);
            v.map(|x| x * k)
        });
        let c = [dot3(a[0], p0), dot3(a[1], p0)];
        // Inclusive bounds with a little slack, so edges shared by two faces of a part leave
        // no crack whatever the rounding.
        const LO: f32 = -1e-4;
        const HI: f32 = 1.0 + 1e-4;
        let k = QUAD_BIT | self.quads.len() as u32;
        let wu = self.camera.width;
        let mut hit = false;
        for py in py0..py1 {
            let row = py * wu;
            for px in px0..px1 {
                let i = row + px;
                let d = self.ray(py, px);
                let t = np / dot3(n, d);
                if t > NEAR && t < self.depth[i] {
                    let h = d.map(|x| x * t);
                    let u = dot3(h, a[0]) - c[0];
                    let v = dot3(h, a[1]) - c[1];
                    if (LO..=HI).contains(&u) && (LO..=HI).contains(&v) {
                        self.depth[i] = t;
                        self.face_of[i] = k;
                        hit = true;
                    }
                }
            }
        }
        hit.then_some((a, c))
    }
}

/// The eight corners of the eye-relative box `[lo, hi]` in view space (right, up, forward).
#[inline(always)]
pub(super) fn box_corners_in_view(
    lo: [f64; 3],
    hi: [f64; 3],
    basis: &[[f32; 3]; 3],
) -> [[f32; 3]; 8] {
    std::array::from_fn(|k| {
        let p = [
            if k & 1 == 0 { lo[0] } else { hi[0] } as f32,
            if k & 2 == 0 { lo[1] } else { hi[1] } as f32,
            if k & 4 == 0 { lo[2] } else { hi[2] } as f32,
        ];
        [0, 1, 2].map(|b| p[0] * basis[b][0] + p[1] * basis[b][1] + p[2] * basis[b][2])
    })
}

/// Whether the eye-relative box `[lo, hi]` lies wholly outside one frustum plane.
pub(super) fn box_outside_frustum(
    lo: [f64; 3],
    hi: [f64; 3],
    basis: &[[f32; 3]; 3],
    th: f32,
    tv: f32,
) -> bool {
    let mut out = [true; 5];
    for v in box_corners_in_view(lo, hi, basis) {
        let inside = [
            v[2] >= NEAR,
            v[0] <= v[2] * th,
            -v[0] <= v[2] * th,
            v[1] <= v[2] * tv,
            -v[1] <= v[2] * tv,
        ];
        for (o, i) in out.iter_mut().zip(inside) {
            *o &= !i;
        }
    }
    out.iter().any(|&o| o)
}
