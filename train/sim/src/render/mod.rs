//! Headless CPU renderer: RGB and a per-pixel instance-ID buffer from one pass, drawn
//! directly at the target size.
//!
//! # Projection
//!
//! View basis from the camera angles (see [`crate::physics`]: yaw 0 faces +z, yaw 90 faces
//! −x, positive pitch looks down):
//!
//! ```text
//! forward f = (−sin yaw · cos pitch, −sin pitch, cos yaw · cos pitch)
//! right   r = (−cos yaw, 0, −sin yaw)          (facing +z, +x is on the left, as in Minecraft)
//! up      u = r × f
//! view    (vx, vy, vz) = ((p − eye)·r, (p − eye)·u, (p − eye)·f)
//! ndc     x = vx / (vz · tan(hfov/2)),  y = vy / (vz · tan(vfov/2))
//! pixel   px = (ndc_x + 1)/2 · W,  py = (1 − ndc_y)/2 · H     (pixel (i, j) has centre i+½, j+½)
//! ```
//!
//! `vfov` is 70°. The horizontal extent comes from [`Camera::aspect`], which need not be
//! `W/H`: `tan(hfov/2) = tan(35°) · aspect`. [`Camera::minerl`] uses aspect 16/9 at any pixel
//! size, so a 224×224 frame shows exactly what a 640×360 frame resized to 224×224 shows
//! (hfov = 2·atan(tan 35° · 16/9) ≈ 102.1°), rendered at 224×224 without the resize.
//! The eye is the feet position plus [`EYE_HEIGHT`].
//!
//! # Method
//!
//! A face rasterizer with exact per-pixel ray–plane depth:
//!
//! - Per chunk, a list of the block faces that touch a transparent neighbour (air, water,
//!   leaves, flowers…) is built once and cached with the edit stamps of the chunk and of its
//!   four neighbours' facing edges ([`World::chunk_stamp`], [`World::edge_stamp`]); an edit
//!   invalidates its chunk's mesh, and a neighbour's only when it is within
//!   [`crate::world::EDGE`] columns of their shared side. Chunks the
//!   world has not generated yet are generated into a private cache from the world's
//!   generator (identical content, since unedited chunks are a pure function of the seed).
//! - Each frame: chunks that come within [`Renderer::far`] of the eye, front to back, frustum
//!   culled by their box; faces back-face culled; each face's bounding rectangle on screen
//!   (after clipping to the near plane) is scanned, and a pixel takes the face if the pixel's
//!   ray meets the face's plane inside the face rectangle, nearer than the z-buffer. Faces
//!   that share an edge share the exact float bound, and bounds are inclusive, so no cracks.
//! - A second pass shades each pixel once from the winning face: the block's 16×16 texture
//!   ([`crate::texture`]: ore specks, grass fringes, bark, planks, the crafting table's
//!   grid…), a per-face shade (top 1.0, ±z 0.8, ±x 0.6, bottom 0.5, as Minecraft's flat
//!   lighting), the face's sky light (1 under open sky; covered cells 0.45 + 0.1 per open
//!   horizontal neighbour: tree shade, overhangs and caves darken; computed with the chunk's
//!   mesh) and linear fog to the sky colour from 60% to 100% of the view distance
//!   (Euclidean). Beyond the view distance nothing is drawn: sky in RGB and id 0, so RGB and
//!   ids agree. Faces that are not blocks (the car's room) take a colour with 16×16 texel
//!   noise instead of a texture.
//! - Mobs are textured multi-part models ([`crate::model`]) rotated by their body yaw: each
//!   part's faces are oriented quads drawn into the same z-buffer (per-pixel ray–plane
//!   intersection and an edge test) and shaded from the part's texture; every pixel of a
//!   mob gets its entity id. A mob whose model box is outside the frustum is skipped whole.
//! - Water is translucent: its faces are kept in a separate list per chunk and drawn after
//!   the opaque scene into a second z-buffer seeded with the opaque depth, so only surfaces
//!   in front of it win; shading then blends the water face over the shaded pixel behind with
//!   an opacity that grows with the distance through the water (see `shade_water`). Such a
//!   pixel's id is the water block's: the first surface the ray meets.
//!
//! # Pixel ids
//!
//! See [`PixelId`]: `0` sky, bit 31 set for entities (low bits: index into `mobs`; with bit 30
//! also set, index into the arrows), else a
//! block packed as `type | y << 5 | (x & 511) << 12 | (z & 511) << 21`.
//!
//! Output is deterministic: only `f32` arithmetic in a fixed order, no threads, no clock.

use crate::block::Block;
use crate::mob::Mob;
use crate::model::{self, Pattern, PlacedPart, Pose, Tex};
use crate::physics::{Body, EYE_HEIGHT};
use crate::player::Player;
use crate::projectile::Projectile;
use crate::texture::{self, Atlas, Tile};
use crate::world::{Chunk, World, CHUNK, HEIGHT};
use crate::worldgen::WorldGen;
use std::collections::HashMap;

mod batch;
mod entities;
mod mesh;
mod scan;
mod shade;
mod wide;

use entities::box_outside_frustum;
use shade::shade_of;

/// Near plane in view depth (Minecraft's is 0.05).
pub const NEAR: f32 = 0.05;
pub(crate) const NO_FACE: u32 = u32::MAX;
const ENTITY_BIT: u32 = 1 << 31;
/// With [`ENTITY_BIT`]: an arrow.
const PROJECTILE_BIT: u32 = 1 << 30;
/// Set in a `face_of` entry that indexes `quads` (oriented faces) instead of `faces`.
const QUAD_BIT: u32 = 1 << 30;

/// Pinhole camera: output size, vertical field of view and horizontal extent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub width: usize,
    pub height: usize,
    pub vfov_deg: f64,
    /// `tan(hfov/2) / tan(vfov/2)`; the width/height of the frame this one stands for.
    pub aspect: f64,
}

impl Camera {
    /// Square pixels: aspect `width / height`, 70° vertical field of view.
    pub fn new(width: usize, height: usize) -> Self {
        Camera {
            width,
            height,
            vfov_deg: 70.0,
            aspect: width as f64 / height as f64,
        }
    }
    /// The MineRL/VPT view (640×360, 70° vertical) drawn at `width × height`: for 224×224
    /// the same picture as resizing the 640×360 frame.
    pub fn minerl(width: usize, height: usize) -> Self {
        Camera {
            aspect: 16.0 / 9.0,
            ..Camera::new(width, height)
        }
    }
    /// `(tan(hfov/2), tan(vfov/2))`.
    pub fn tan_half(&self) -> (f64, f64) {
        let tv = (self.vfov_deg.to_radians() / 2.0).tan();
        (tv * self.aspect, tv)
    }
    /// Continuous pixel coordinates of a world point, or `None` behind the near plane.
    pub fn project(&self, view: &View, p: [f64; 3]) -> Option<[f64; 2]> {
        let (r, u, f) = view.basis();
        let d = [p[0] - view.eye[0], p[1] - view.eye[1], p[2] - view.eye[2]];
        let (vx, vy, vz) = (dot(d, r), dot(d, u), dot(d, f));
        if vz < NEAR as f64 {
            return None;
        }
        let (th, tv) = self.tan_half();
        let (nx, ny) = (vx / (vz * th), vy / (vz * tv));
        Some([
            (nx + 1.0) / 2.0 * self.width as f64,
            (1.0 - ny) / 2.0 * self.height as f64,
        ])
    }
}

/// Where the camera is and where it looks (degrees, [`crate::physics`] convention).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    pub eye: [f64; 3],
    pub yaw: f64,
    pub pitch: f64,
}

impl View {
    /// The view from a body's eyes (feet + [`EYE_HEIGHT`]).
    pub fn of_body(b: &Body) -> View {
        View {
            eye: [b.pos[0], b.pos[1] + EYE_HEIGHT, b.pos[2]],
            yaw: b.yaw,
            pitch: b.pitch,
        }
    }
    /// `(right, up, forward)` unit vectors.
    pub fn basis(&self) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let (sy, cy) = self.yaw.to_radians().sin_cos();
        let (sp, cp) = self.pitch.to_radians().sin_cos();
        let f = [-sy * cp, -sp, cy * cp];
        let r = [-cy, 0.0, -sy];
        let u = [
            r[1] * f[2] - r[2] * f[1],
            r[2] * f[0] - r[0] * f[2],
            r[0] * f[1] - r[1] * f[0],
        ];
        (r, u, f)
    }
}

/// The length of a ray direction (distance along it = `t · len`).
#[inline(always)]
pub(crate) fn ray_len(d: [f32; 3]) -> f32 {
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// What a pixel shows, decoded from its `u32` id.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelId {
    Sky,
    /// A block; `x` and `z` are the world coordinates modulo 512 (ids are unique within any
    /// 512×512 window, far beyond the render distance).
    Block {
        block: Block,
        x: u32,
        y: u32,
        z: u32,
    },
    /// Index into the `mobs` slice given to the renderer.
    Entity(u32),
    /// Index into the arrows given to [`Renderer::render_with_arrows`].
    Projectile(u32),
}

/// The id of block `b` at `(x, y, z)`: never 0, bit 31 clear.
#[inline]
pub fn block_id(b: Block, x: i32, y: i32, z: i32) -> u32 {
    (b as u32) | ((y as u32 & 127) << 5) | ((x as u32 & 511) << 12) | ((z as u32 & 511) << 21)
}

/// The id of `mobs[index]` (`index` < 2³⁰).
#[inline]
pub fn entity_id(index: usize) -> u32 {
    ENTITY_BIT | index as u32
}

/// The id of `arrows[index]` (`index` < 2³⁰).
#[inline]
pub fn projectile_id(index: usize) -> u32 {
    ENTITY_BIT | PROJECTILE_BIT | index as u32
}

impl PixelId {
    pub fn decode(id: u32) -> PixelId {
        if id == 0 {
            PixelId::Sky
        } else if id & ENTITY_BIT != 0 {
            if id & PROJECTILE_BIT != 0 {
                PixelId::Projectile(id & !(ENTITY_BIT | PROJECTILE_BIT))
            } else {
                PixelId::Entity(id & !ENTITY_BIT)
            }
        } else {
            PixelId::Block {
                block: Block::from_u8((id & 31) as u8),
                y: (id >> 5) & 127,
                x: (id >> 12) & 511,
                z: (id >> 21) & 511,
            }
        }
    }
}

/// One cached block face: block position, direction (`axis * 2 + positive`), block type.
#[derive(Clone, Copy, Debug)]
struct MeshFace {
    pos: [i32; 3],
    dir: u8,
    block: Block,
    /// Drawn as an [`Block::shape`] box, not a full cube.
    small: bool,
    /// Sky light on the face, 0–255 (see [`mesh::build_mesh`]).
    light: u8,
}

#[derive(Debug)]
struct Mesh {
    /// Stamps of the chunk and of the facing edges of its −x, +x, −z, +z neighbours when
    /// built.
    stamps: [u64; 5],
    faces: Vec<MeshFace>,
    /// Water faces, drawn in a second, translucent pass.
    water: Vec<MeshFace>,
    y_range: (i32, i32),
    /// `faces` and `water` in runs of [`SECTION`] block levels (contiguous, since the lists
    /// are built level by level), culled one by one against the frustum and the z-buffer.
    sections: Vec<Section>,
    wsections: Vec<Section>,
}

/// Block levels per mesh section.
const SECTION: i32 = 8;

/// Faces `start..end` of a mesh list, on block levels `ylo..=yhi`.
#[derive(Clone, Copy, Debug)]
struct Section {
    start: u32,
    end: u32,
    ylo: i32,
    yhi: i32,
}

/// A face ready to draw, coordinates relative to the eye.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DrawFace {
    /// The two in-plane axes of a face on axis `a`: `(a + 1) % 3` and `(a + 2) % 3`.
    ua: u8,
    va: u8,
    /// Texel origin along u and v (the box's min corner), for the noise pattern.
    origin: [f32; 2],
    /// Shaded colour at noise 0 and its gain per noise step (see [`DrawFace::new`]).
    base: [f32; 3],
    gain: [f32; 3],
    seed: u32,
    id: u32,
    /// Offset of its tile in the block texture atlas ([`crate::texture`]), or `NO_TEX` for
    /// the colour-and-noise look ([`DrawFace::new`]).
    tex: u32,
    /// Flat shade of its direction (for textured faces).
    shade: f32,
}

const NO_TEX: u32 = u32::MAX;

impl DrawFace {
    /// A block face with the block's texture, lit by `light` (0–1) on top of the flat shade.
    pub(crate) fn block(dir: u8, origin: [f32; 2], block: Block, light: f32, id: u32) -> Self {
        DrawFace {
            ua: (dir / 2 + 1) % 3,
            va: (dir / 2 + 2) % 3,
            origin,
            base: [0.0; 3],
            gain: [0.0; 3],
            seed: 0,
            id,
            tex: Atlas::offset(block, Tile::of_dir(dir)),
            shade: SHADE[dir as usize] * light,
        }
    }

    /// The lit colour at texel `(tu, tv)` (each in 0..16).
    #[inline]
    fn colour(&self, atlas: &[[u8; 3]], tu: i32, tv: i32) -> [f32; 3] {
        let k = (tu | tv << 4) as usize;
        if self.tex != NO_TEX {
            let c = atlas[self.tex as usize + k];
            [0, 1, 2].map(|i| c[i] as f32 * self.shade)
        } else {
            let noise = NOISE[(self.seed as usize).wrapping_add(k) & 255] as f32;
            [0, 1, 2].map(|i| (self.base[i] + self.gain[i] * noise).min(255.0))
        }
    }

    pub(crate) fn new(dir: u8, origin: [f32; 2], colour: [u8; 3], seed: u32, id: u32) -> Self {
        // Flat shade × texel brightness in [0.9, 1.1) (noise byte / 255 · 0.2 + 0.9).
        let s = SHADE[dir as usize];
        DrawFace {
            ua: (dir / 2 + 1) % 3,
            va: (dir / 2 + 2) % 3,
            origin,
            base: colour.map(|c| c as f32 * s * 0.9),
            gain: colour.map(|c| c as f32 * s * (0.2 / 255.0)),
            seed,
            id,
            tex: NO_TEX,
            shade: s,
        }
    }
}

/// An oriented face ready to shade (a mob part's side): the texel coordinates of a hit at
/// ray parameter `t` along eye-relative direction `d` are `u = t·(d·a[0]) − c[0]`,
/// `v = t·(d·a[1]) − c[1]`, each in `[0, 1]` across the face, times `size` texels.
#[derive(Clone, Copy, Debug)]
struct QuadFace {
    a: [[f32; 3]; 2],
    c: [f32; 2],
    size: [f32; 2],
    /// Flat shade of the face's direction (see [`shade_of`]).
    shade: f32,
    tex: &'static Tex,
    seed: u32,
    id: u32,
}

/// How an oriented box is textured: texel counts along its three edges, the texture (and one
/// for its `+z` face), a seed for the texel noise and the pixel id.
struct BoxLook {
    size: [f32; 3],
    tex: &'static Tex,
    front: Option<&'static Tex>,
    seed: u32,
    id: u32,
}

static ARROW_SHAFT: Tex = Tex {
    pattern: Pattern::Plain,
    pal: [[125, 95, 60], [0; 3], [0; 3], [0; 3]],
};
static ARROW_HEAD: Tex = Tex {
    pattern: Pattern::Plain,
    pal: [[150, 150, 155], [0; 3], [0; 3], [0; 3]],
};
static ARROW_FLETCH: Tex = Tex {
    pattern: Pattern::Speckle,
    pal: [[235, 235, 235], [200, 200, 200], [0; 3], [0; 3]],
};

/// 256 noise bytes for the texel pattern; a face picks its pattern by an offset from its
/// seed (a table lookup costs less than hashing each texel).
const NOISE: [u8; 256] = {
    let mut t = [0u8; 256];
    let mut i = 0;
    while i < 256 {
        let mut x = i as u32 ^ 0x9e37_79b9;
        x ^= x >> 16;
        x = x.wrapping_mul(0x7feb_352d);
        x ^= x >> 15;
        x = x.wrapping_mul(0x846c_a68b);
        t[i] = (x ^ (x >> 16)) as u8;
        i += 1;
    }
    t
};

/// Flat shading per direction `axis * 2 + positive`: −x, +x, −y (bottom), +y (top), −z, +z.
const SHADE: [f32; 6] = [0.6, 0.6, 0.5, 1.0, 0.8, 0.8];

#[inline]
pub(crate) fn mix32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^ (x >> 16)
}

/// The renderer: camera, settings, mesh caches and per-frame scratch buffers. Reuse one per
/// env; after the first frames it does not allocate unless the view moves to new chunks.
#[derive(Debug)]
pub struct Renderer {
    pub camera: Camera,
    /// View distance in chunks ([`Renderer::far`] = 16 blocks each).
    pub render_distance: i32,
    gen: Option<WorldGen>,
    meshes: HashMap<(i32, i32), Mesh>,
    generated: HashMap<(i32, i32), Chunk>,
    /// The pixel rays, separably: the ray of pixel (column `i`, row `j`) is
    /// `row_base[a][j] + col_k[a][i]` on axis `a` (see [`Renderer::ray`]). Two short tables
    /// instead of per-pixel direction, reciprocal and length buffers keep a renderer's
    /// per-frame memory to its z-buffer and face buffer (many renderers share a cache).
    /// (`col_k` has [`scan::PAD`] entries of slack past the last column.)
    row_base: [Vec<f32>; 3],
    col_k: [Vec<f32>; 3],
    /// z-buffer (ray parameter, = view depth) and winning face per pixel, row-major, each
    /// with [`scan::PAD`] elements of slack past the last pixel.
    pub(crate) depth: Vec<f32>,
    pub(crate) face_of: Vec<u32>,
    pub(crate) faces: Vec<DrawFace>,
    /// The nearest water surface in front of the opaque scene: ray parameter and face (an
    /// index into `faces`, or `NO_FACE`), filled by the water pass.
    wdepth: Vec<f32>,
    wface: Vec<u32>,
    /// Whether this frame's water pass drew anything.
    water_drawn: bool,
    /// Oriented faces of this frame (mob parts); `face_of` holds `QUAD_BIT | index`.
    quads: Vec<QuadFace>,
    /// Chunks of the current frame, `(distance², cx, cz)`, and those with water faces.
    order: Vec<(i32, i32, i32)>,
    wet: Vec<(i32, i32)>,
    /// Row scratch of the shading pass: lit colour per channel and fog factor.
    lit_row: [Vec<f32>; 3],
    fog_row: Vec<f32>,
    /// Scratch of the batched face setup: the faces queued since the last flush.
    face_queue: Vec<u32>,
    /// This frame's faces as columns for the 8-lane shading path.
    face_lanes: shade::FaceLanes,
    /// Run the portable kernels even where the CPU has AVX2 ([`Renderer::set_portable`]).
    portable: bool,
    /// Skip mesh sections the z-buffer already hides ([`Renderer::set_cull_hidden`]), and
    /// how many the last frame skipped.
    cull_hidden: bool,
    hidden_sections: usize,
    /// Frame buffers filled by the [`crate::env::Observer`] implementation.
    pub rgb: Vec<u8>,
    pub ids: Vec<u32>,
}

impl Renderer {
    pub fn new(camera: Camera) -> Self {
        let n = camera.width * camera.height;
        // The per-pixel buffers the face scan reads in 8-lane blocks carry its slack.
        let np = n + scan::PAD;
        Renderer {
            camera,
            render_distance: 4,
            gen: None,
            meshes: HashMap::new(),
            generated: HashMap::new(),
            row_base: [
                vec![0.0; camera.height],
                vec![0.0; camera.height],
                vec![0.0; camera.height],
            ],
            col_k: [
                vec![0.0; camera.width + scan::PAD],
                vec![0.0; camera.width + scan::PAD],
                vec![0.0; camera.width + scan::PAD],
            ],
            depth: vec![0.0; np],
            face_of: vec![0; np],
            faces: Vec::new(),
            wdepth: vec![0.0; np],
            wface: vec![NO_FACE; np],
            water_drawn: false,
            quads: Vec::new(),
            order: Vec::new(),
            wet: Vec::new(),
            lit_row: [Vec::new(), Vec::new(), Vec::new()],
            fog_row: Vec::new(),
            face_queue: Vec::new(),
            face_lanes: shade::FaceLanes::default(),
            portable: false,
            cull_hidden: true,
            hidden_sections: 0,
            rgb: vec![0; 3 * n],
            ids: vec![0; n],
        }
    }

    /// View distance in blocks: nothing farther is drawn (sky, id 0), and fog reaches the
    /// sky colour there.
    pub fn far(&self) -> f32 {
        (self.render_distance * CHUNK) as f32
    }

    /// Runs the portable kernels (face depth test and shading) even where the CPU has AVX2,
    /// or (`false`, the default) the 8-lane ones where it has. The frames are bit-identical
    /// either way; this is for tests that check so and for benchmarks of the difference.
    pub fn set_portable(&mut self, portable: bool) {
        self.portable = portable;
    }

    /// Skips (`true`, the default) the mesh sections (a chunk's faces on 8 block levels)
    /// whose box the z-buffer already hides wherever it projects, or draws them all
    /// (`false`). The frames are identical either way: the test is conservative.
    pub fn set_cull_hidden(&mut self, on: bool) {
        self.cull_hidden = on;
    }

    /// Mesh sections the last frame skipped as hidden (see [`Renderer::set_cull_hidden`]).
    pub fn hidden_sections(&self) -> usize {
        self.hidden_sections
    }

    /// Number of cached chunk meshes (for tests of the cache).
    pub fn cached_meshes(&self) -> usize {
        self.meshes.len()
    }

    /// Renders `world` and `mobs` seen from `view` into `rgb` (`W·H·3`, row-major, top row
    /// first) and `ids` (`W·H`, see [`PixelId`]).
    pub fn render(
        &mut self,
        world: &World,
        view: &View,
        mobs: &[Mob],
        rgb: &mut [u8],
        ids: &mut [u32],
    ) {
        self.render_with_arrows(world, view, mobs, &[], rgb, ids);
    }

    /// [`Renderer::render`] with arrows in flight or stuck (ids [`projectile_id`]).
    pub fn render_with_arrows(
        &mut self,
        world: &World,
        view: &View,
        mobs: &[Mob],
        arrows: &[Projectile],
        rgb: &mut [u8],
        ids: &mut [u32],
    ) {
        assert_eq!(rgb.len(), 3 * ids.len(), "rgb buffer is W·H·3");
        self.rasterize(world, view, mobs, arrows, ids);
        self.shade(rgb, ids);
        if self.water_drawn {
            self.shade_water(rgb, ids);
        }
    }

    /// The id buffer alone, exactly as [`Renderer::render_with_arrows`] writes it, without
    /// shading a colour: for callers that only need to know what each pixel shows (task
    /// synthesis checks its targets' masks this way and renders RGB on demand).
    pub fn render_ids(
        &mut self,
        world: &World,
        view: &View,
        mobs: &[Mob],
        arrows: &[Projectile],
        ids: &mut [u32],
    ) {
        self.rasterize(world, view, mobs, arrows, ids);
        for (id, &k) in ids.iter_mut().zip(&self.face_of) {
            *id = if k == NO_FACE {
                0
            } else if k >= QUAD_BIT {
                self.quads[(k & !QUAD_BIT) as usize].id
            } else {
                self.faces[k as usize].id
            };
        }
        if self.water_drawn {
            for (id, &wf) in ids.iter_mut().zip(&self.wface) {
                if wf != NO_FACE {
                    *id = self.faces[wf as usize].id;
                }
            }
        }
    }

    /// Everything before shading: the z-buffer and the winning face of every pixel (opaque
    /// scene, mobs, arrows, then the water pass), and the cache upkeep.
    fn rasterize(
        &mut self,
        world: &World,
        view: &View,
        mobs: &[Mob],
        arrows: &[Projectile],
        ids: &[u32],
    ) {
        let (basis, th, tv) = self.begin_frame(view, ids);
        if self.gen != Some(*world.generator()) {
            self.gen = Some(*world.generator());
            self.meshes.clear();
            self.generated.clear();
        }
        let far = self.far();
        let eye = view.eye;
        let ecx = (eye[0].floor() as i32).div_euclid(CHUNK);
        let ecz = (eye[2].floor() as i32).div_euclid(CHUNK);
        let rd = self.render_distance;

        // Chunks in the disc, nearest first so the z-buffer rejects most hidden faces early.
        let mut order = std::mem::take(&mut self.order);
        order.clear();
        // Every chunk whose column footprint comes within `far` of the eye, keyed by that
        // distance (squared, in 1/256 blocks², to sort as integers).
        for dz in -rd - 1..=rd + 1 {
            for dx in -rd - 1..=rd + 1 {
                let (cx, cz) = (ecx + dx, ecz + dz);
                let gap = |e: f64, c: i32| {
                    let (lo, hi) = ((c * CHUNK) as f64, ((c + 1) * CHUNK) as f64);
                    (lo - e).max(e - hi).max(0.0)
                };
                let (gx, gz) = (gap(eye[0], cx), gap(eye[2], cz));
                let d2 = gx * gx + gz * gz;
                if d2 <= (far * far) as f64 {
                    order.push(((d2 * 256.0) as i32, cx, cz));
                }
            }
        }
        order.sort_unstable();

        let mut wet = std::mem::take(&mut self.wet);
        wet.clear();
        for &(_, cx, cz) in &order {
            self.ensure_mesh(world, cx, cz);
            // Taken out of the map while drawing so `draw_face` may borrow `self` mutably.
            let mesh = self.meshes.remove(&(cx, cz)).expect("mesh just ensured");
            self.draw_mesh(&mesh, false, eye, cx, cz, &basis, th, tv);
            if !mesh.water.is_empty() {
                wet.push((cx, cz));
            }
            self.meshes.insert((cx, cz), mesh);
        }

        for (i, m) in mobs.iter().enumerate() {
            self.draw_mob(eye, m, entity_id(i), &basis, th, tv);
        }
        for (i, a) in arrows.iter().enumerate() {
            self.draw_arrow(eye, a, projectile_id(i), &basis, th, tv);
        }

        // Water: a second pass into its own z-buffer, seeded with the opaque depth so only
        // surfaces in front of the opaque scene win; blended over it when shading.
        if !wet.is_empty() {
            self.wdepth.copy_from_slice(&self.depth);
            std::mem::swap(&mut self.depth, &mut self.wdepth);
            std::mem::swap(&mut self.face_of, &mut self.wface);
            let before = self.faces.len();
            for &(cx, cz) in &wet {
                let mesh = self.meshes.remove(&(cx, cz)).expect("mesh just drawn");
                self.draw_mesh(&mesh, true, eye, cx, cz, &basis, th, tv);
                self.meshes.insert((cx, cz), mesh);
            }
            std::mem::swap(&mut self.depth, &mut self.wdepth);
            std::mem::swap(&mut self.face_of, &mut self.wface);
            self.water_drawn = self.faces.len() > before;
        }
        self.wet = wet;
        self.order = order;

        // Forget chunks well outside the view distance so the caches stay bounded.
        let keep = rd + 2;
        let near = |&(cx, cz): &(i32, i32)| (cx - ecx).abs() <= keep && (cz - ecz).abs() <= keep;
        if self.meshes.len() > ((2 * keep + 1) * (2 * keep + 1)) as usize {
            self.meshes.retain(|k, _| near(k));
        }
        if self.generated.len() > ((2 * keep + 3) * (2 * keep + 3)) as usize {
            self.generated.retain(|k, _| near(k));
        }
    }

    /// Starts a frame: checks the id buffer's size, resizes the scratch buffers to the camera,
    /// sets up the per-pixel rays for `view`, clears the z-buffer to [`Renderer::far`] and the
    /// face list. Returns the view basis (rows right, up, forward) and `tan` of the half
    /// fields of view, as the face drawing takes them.
    pub(crate) fn begin_frame(&mut self, view: &View, ids: &[u32]) -> ([[f32; 3]; 3], f32, f32) {
        let (w, h) = (self.camera.width, self.camera.height);
        let n = w * h;
        assert_eq!(ids.len(), n, "id buffer is W·H");
        if self.depth.len() != n + scan::PAD {
            *self = Renderer {
                render_distance: self.render_distance,
                portable: self.portable,
                cull_hidden: self.cull_hidden,
                ..Renderer::new(self.camera)
            };
        }
        self.setup_rays(view);
        // The far limit is a sphere of `far()` blocks: in ray-parameter units far / |d|.
        let far = self.far();
        for j in 0..h {
            let b = [0, 1, 2].map(|a| self.row_base[a][j]);
            let row = &mut self.depth[j * w..(j + 1) * w];
            wide::far_row(self.portable, row, b, &self.col_k, far);
        }
        self.face_of.fill(NO_FACE);
        self.hidden_sections = 0;
        if self.water_drawn {
            self.wface.fill(NO_FACE);
            self.water_drawn = false;
        }
        self.faces.clear();
        self.quads.clear();
        let (r, u, f) = view.basis();
        let basis = [
            r.map(|x| x as f32),
            u.map(|x| x as f32),
            f.map(|x| x as f32),
        ];
        let (th, tv) = self.camera.tan_half();
        (basis, th as f32, tv as f32)
    }

    #[allow(clippy::too_many_arguments)]
    fn draw_mesh(
        &mut self,
        mesh: &Mesh,
        water: bool,
        eye: [f64; 3],
        cx: i32,
        cz: i32,
        basis: &[[f32; 3]; 3],
        th: f32,
        tv: f32,
    ) {
        {
            let faces = if water { &mesh.water } else { &mesh.faces };
            if faces.is_empty() {
                return;
            }
            let lo = [
                (cx * CHUNK) as f64 - eye[0],
                mesh.y_range.0 as f64 - eye[1],
                (cz * CHUNK) as f64 - eye[2],
            ];
            let hi = [
                lo[0] + CHUNK as f64,
                (mesh.y_range.1 + 1) as f64 - eye[1],
                lo[2] + CHUNK as f64,
            ];
            if box_outside_frustum(lo, hi, basis, th, tv) {
                return;
            }
            let sections = if water {
                &mesh.wsections
            } else {
                &mesh.sections
            };
            for sec in sections {
                let (lo, hi) = (
                    [lo[0], sec.ylo as f64 - eye[1], lo[2]],
                    [hi[0], (sec.yhi + 1) as f64 - eye[1], hi[2]],
                );
                if box_outside_frustum(lo, hi, basis, th, tv) {
                    continue;
                }
                if self.cull_hidden && self.box_hidden(lo, hi, basis, th, tv) {
                    self.hidden_sections += 1;
                    continue;
                }
                let faces = &faces[sec.start as usize..sec.end as usize];
                #[cfg(target_arch = "x86_64")]
                if wide::avx2(self.portable) {
                    // SAFETY: AVX2 is present.
                    unsafe { self.draw_faces_avx2(faces, eye, basis, th, tv) };
                    continue;
                }
                for mf in faces {
                    // Cheap back-face test on the integer cell first (exact for full cubes;
                    // the few inset boxes are tested in `draw_face`).
                    if mf.small || front_facing(mf, eye) {
                        self.draw_mesh_face(mf, eye, basis, th, tv);
                    }
                }
            }
        }
    }

    /// Whether no face inside the eye-relative box `[lo, hi]` can win a pixel: the box lies
    /// in front of the near plane and its nearest corner is farther (with a margin far above
    /// the float error of a hit's depth) than the z-buffer everywhere on the pixels its
    /// corners span, or those hold no pixel centre. Then every face in it fails every depth
    /// test (`t < depth`), so skipping it changes nothing. Boxes spanning more than
    /// [`Renderer::HIDDEN_QUERY`] pixels are not tested (drawing them is the better bet).
    fn box_hidden(
        &self,
        lo: [f64; 3],
        hi: [f64; 3],
        basis: &[[f32; 3]; 3],
        th: f32,
        tv: f32,
    ) -> bool {
        let (w, h) = (self.camera.width as f32, self.camera.height as f32);
        let (kx, ky) = (0.5 * w / th, 0.5 * h / tv);
        let (mut x0, mut x1, mut y0, mut y1) =
            (f32::INFINITY, -f32::INFINITY, f32::INFINITY, -f32::INFINITY);
        let mut zmin = f32::INFINITY;
        for v in entities::box_corners_in_view(lo, hi, basis) {
            // (A NaN corner is not in front either.)
            if v[2].is_nan() || v[2] < 2.0 * NEAR {
                return false;
            }
            zmin = zmin.min(v[2]);
            let iz = 1.0 / v[2];
            let (sx, sy) = (0.5 * w + v[0] * iz * kx, 0.5 * h - v[1] * iz * ky);
            (x0, x1, y0, y1) = (x0.min(sx), x1.max(sx), y0.min(sy), y1.max(sy));
        }
        // A wider margin than `screen_rect`'s: the box's corners, not the face's, are
        // projected here.
        let Some((px0, px1, py0, py1)) = pixel_centres((x0, x1, y0, y1), 0.05, (w, h)) else {
            return true;
        };
        if (px1 - px0) * (py1 - py0) > Self::HIDDEN_QUERY {
            return false;
        }
        let wu = self.camera.width;
        let deepest = (py0..py1)
            .map(|py| wide::max_of(self.portable, &self.depth[py * wu + px0..py * wu + px1]))
            .fold(f32::NEG_INFINITY, f32::max);
        zmin > deepest * 1.001 + 1e-3
    }

    /// The most pixels [`Renderer::box_hidden`] reads for one box.
    const HIDDEN_QUERY: usize = 4096;

    /// [`Renderer::draw_face`] for a mesh face, and its [`DrawFace`] if it won a pixel.
    #[inline(always)]
    fn draw_mesh_face(
        &mut self,
        mf: &MeshFace,
        eye: [f64; 3],
        basis: &[[f32; 3]; 3],
        th: f32,
        tv: f32,
    ) {
        let (bmin, bmax) = mf.block.bounds_at(mf.pos[0], mf.pos[1], mf.pos[2]);
        if let Some(origin) = self.draw_face(eye, bmin, bmax, mf.dir, basis, th, tv) {
            self.push_mesh_face(mf, origin);
        }
    }

    /// The shading data of a mesh face that won a pixel (only those get it).
    #[inline(always)]
    fn push_mesh_face(&mut self, mf: &MeshFace, origin: [f32; 2]) {
        let id = block_id(mf.block, mf.pos[0], mf.pos[1], mf.pos[2]);
        let light = mf.light as f32 / 255.0;
        self.faces
            .push(DrawFace::block(mf.dir, origin, mf.block, light, id));
    }

    /// The faces of a chunk mesh with their setup done eight at a time ([`batch`]); each
    /// face is then depth-tested in the mesh's order, exactly as the one-at-a-time loop.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn draw_faces_avx2(
        &mut self,
        faces: &[MeshFace],
        eye: [f64; 3],
        basis: &[[f32; 3]; 3],
        th: f32,
        tv: f32,
    ) {
        let size = (self.camera.width as f32, self.camera.height as f32);
        let mut b = batch::FaceBatch::default();
        // The faces to draw since the last flush, in mesh order: the batch's lanes and the
        // inset boxes between them (`QUEUED_ALONE` set), which `draw_face` does alone.
        let mut queue = std::mem::take(&mut self.face_queue);
        queue.clear();
        for (i, mf) in faces.iter().enumerate() {
            if mf.small {
                queue.push(i as u32 | QUEUED_ALONE);
                continue;
            }
            if !front_facing(mf, eye) {
                continue;
            }
            b.push(i, mf, eye);
            queue.push(i as u32);
            if b.n == 8 {
                let setups = b.setup_avx2(basis, th, tv, size);
                self.draw_queue(faces, &queue, &b, &setups, eye, basis, th, tv);
                b.n = 0;
                queue.clear();
            }
        }
        if !queue.is_empty() {
            let setups = if b.n > 0 {
                b.setup_avx2(basis, th, tv, size)
            } else {
                [batch::Setup::Empty; 8]
            };
            self.draw_queue(faces, &queue, &b, &setups, eye, basis, th, tv);
        }
        self.face_queue = queue;
    }

    /// Draws the queued faces in order: a batch lane from its setup, an inset box
    /// ([`QUEUED_ALONE`] set) through `draw_face`.
    #[cfg(target_arch = "x86_64")]
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn draw_queue(
        &mut self,
        faces: &[MeshFace],
        queue: &[u32],
        b: &batch::FaceBatch,
        setups: &[batch::Setup; 8],
        eye: [f64; 3],
        basis: &[[f32; 3]; 3],
        th: f32,
        tv: f32,
    ) {
        let mut lane = 0;
        for &q in queue {
            let mf = &faces[(q & !QUEUED_ALONE) as usize];
            if q & QUEUED_ALONE != 0 {
                self.draw_mesh_face(mf, eye, basis, th, tv);
                continue;
            }
            let l = lane;
            lane += 1;
            match setups[l] {
                batch::Setup::Empty => {}
                batch::Setup::Clip => self.draw_mesh_face(mf, eye, basis, th, tv),
                batch::Setup::Rect(rect) => {
                    let test = scan::FaceTest {
                        plane: b.plane[l],
                        u: [b.u[0][l], b.u[1][l]],
                        v: [b.v[0][l], b.v[1][l]],
                        k: self.faces.len() as u32,
                        near: NEAR,
                    };
                    if self.scan_face((mf.dir / 2) as usize, &test, rect) {
                        self.push_mesh_face(mf, [test.u[0], test.v[0]]);
                    }
                }
            }
        }
    }

    /// The pixel rays `d` with `d · forward = 1`, so the ray parameter `t` of a hit is its
    /// view depth: per row and per column terms of [`Renderer::ray`].
    fn setup_rays(&mut self, view: &View) {
        let (w, h) = (self.camera.width, self.camera.height);
        let (r, u, f) = view.basis();
        let (th, tv) = self.camera.tan_half();
        for a in 0..3 {
            let k = (th * r[a]) as f32;
            self.col_k[a].clear();
            self.col_k[a].extend((0..w).map(|i| {
                let nx = (2.0 * (i as f64 + 0.5) / w as f64 - 1.0) as f32;
                nx * k
            }));
            // The face scan's slack past the last column (masked lanes read it).
            self.col_k[a].resize(w + scan::PAD, 0.0);
            self.row_base[a].clear();
            self.row_base[a].extend((0..h).map(|j| {
                let ny = 1.0 - 2.0 * (j as f64 + 0.5) / h as f64;
                (f[a] + ny * tv * u[a]) as f32
            }));
        }
    }

    /// The ray direction of the pixel in column `i` of row `j` (`d · forward = 1`).
    #[inline(always)]
    pub(crate) fn ray(&self, j: usize, i: usize) -> [f32; 3] {
        [
            self.row_base[0][j] + self.col_k[0][i],
            self.row_base[1][j] + self.col_k[1][i],
            self.row_base[2][j] + self.col_k[2][i],
        ]
    }

    /// Pixel range `(x0, x1, y0, y1)` (half-open) whose centres may lie in the quad with
    /// view-space corners `corners` (in order round it), clipped to the near plane; `None`
    /// when it is empty or wholly behind the near plane. Shared by [`Renderer::draw_face`]
    /// (the hot path, hence always inlined) and [`Renderer::draw_quad`].
    #[inline(always)]
    fn screen_rect(
        &self,
        corners: &[[f32; 3]; 4],
        th: f32,
        tv: f32,
    ) -> Option<(usize, usize, usize, usize)> {
        let (w, h) = (self.camera.width as f32, self.camera.height as f32);
        let (kx, ky) = (0.5 * w / th, 0.5 * h / tv);
        let (mut x0, mut x1, mut y0, mut y1) =
            (f32::INFINITY, -f32::INFINITY, f32::INFINITY, -f32::INFINITY);
        let mut add = |c: [f32; 3]| {
            let iz = 1.0 / c[2];
            let sx = 0.5 * w + c[0] * iz * kx;
            let sy = 0.5 * h - c[1] * iz * ky;
            x0 = x0.min(sx);
            x1 = x1.max(sx);
            y0 = y0.min(sy);
            y1 = y1.max(sy);
        };
        if let Some(r) = project4(corners, w, h, kx, ky) {
            (x0, x1, y0, y1) = r;
        } else if corners.iter().all(|c| c[2] >= NEAR) {
            corners.iter().for_each(|&c| add(c));
        } else {
            let mut any = false;
            for k in 0..4 {
                let (a, b) = (corners[k], corners[(k + 1) % 4]);
                if a[2] >= NEAR {
                    add(a);
                    any = true;
                }
                if (a[2] >= NEAR) != (b[2] >= NEAR) {
                    let s = (NEAR - a[2]) / (b[2] - a[2]);
                    add([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), NEAR]);
                }
            }
            if !any {
                return None;
            }
        }
        // Pixels whose centre (i + ½) lies in the rectangle, with a margin far above the
        // float error of the corner projection; the per-pixel test below is the exact one.
        pixel_centres((x0, x1, y0, y1), 0.01, (w, h))
    }

    /// Draws one face of the box `[bmin, bmax]` (world coordinates) into the z-buffer as
    /// face number `self.faces.len()`. Returns its texel origin if it won any pixel; the
    /// caller then pushes its [`DrawFace`].
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn draw_face(
        &mut self,
        eye: [f64; 3],
        bmin: [f64; 3],
        bmax: [f64; 3],
        dir: u8,
        basis: &[[f32; 3]; 3],
        th: f32,
        tv: f32,
    ) -> Option<[f32; 2]> {
        let axis = (dir / 2) as usize;
        let positive = dir & 1 == 1;
        let plane_w = if positive { bmax[axis] } else { bmin[axis] };
        // Back-face culling: the eye must be on the outer side of the face's plane.
        if positive != (eye[axis] > plane_w) || eye[axis] == plane_w {
            return None;
        }
        let (ua, va) = ((axis + 1) % 3, (axis + 2) % 3);
        let rel = |a: usize, x: f64| (x - eye[a]) as f32;
        let plane = rel(axis, plane_w);
        let u = [rel(ua, bmin[ua]), rel(ua, bmax[ua])];
        let v = [rel(va, bmin[va]), rel(va, bmax[va])];

        // Screen rectangle of the face, clipped to the near plane. Corners in view space: the
        // images of the world axes are the columns of `basis`. Written out lane by lane (an
        // array `map` here was an out-of-line call per face in the profile); the same
        // operations in the same order as `c0[i] = plane·ba[i] + u0·bu[i] + v0·bv[i]`.
        let col = |a: usize| [basis[0][a], basis[1][a], basis[2][a]];
        let (ba, bu, bv) = (col(axis), col(ua), col(va));
        let c0 = [
            plane * ba[0] + u[0] * bu[0] + v[0] * bv[0],
            plane * ba[1] + u[0] * bu[1] + v[0] * bv[1],
            plane * ba[2] + u[0] * bu[2] + v[0] * bv[2],
        ];
        let (su, sv) = (u[1] - u[0], v[1] - v[0]);
        let eu = [su * bu[0], su * bu[1], su * bu[2]];
        let ev = [sv * bv[0], sv * bv[1], sv * bv[2]];
        // Round the rectangle: (u0,v0) (u1,v0) (u1,v1) (u0,v1).
        let corners = [
            c0,
            [c0[0] + eu[0], c0[1] + eu[1], c0[2] + eu[2]],
            [
                c0[0] + eu[0] + ev[0],
                c0[1] + eu[1] + ev[1],
                c0[2] + eu[2] + ev[2],
            ],
            [c0[0] + ev[0], c0[1] + ev[1], c0[2] + ev[2]],
        ];
        let (px0, px1, py0, py1) = self.screen_rect(&corners, th, tv)?;

        let test = scan::FaceTest {
            plane,
            u,
            v,
            k: self.faces.len() as u32,
            near: NEAR,
        };
        let hit = self.scan_face(axis, &test, [px0, px1, py0, py1]);
        hit.then_some([u[0], v[0]])
    }

    /// The depth test of a face on `axis` over pixels `[px0, px1, py0, py1]`.
    #[inline(always)]
    fn scan_face(&mut self, axis: usize, test: &scan::FaceTest, rect: [usize; 4]) -> bool {
        let (ua, va) = ((axis + 1) % 3, (axis + 2) % 3);
        let target = scan::ScanTarget {
            depth: &mut self.depth,
            face_of: &mut self.face_of,
            width: self.camera.width,
            rows: [&self.row_base[axis], &self.row_base[ua], &self.row_base[va]],
            cols: [&self.col_k[axis], &self.col_k[ua], &self.col_k[va]],
        };
        let [px0, px1, py0, py1] = rect;
        if self.portable {
            scan::scan_scalar(target, test, (px0, px1, py0, py1))
        } else {
            scan::scan(target, test, (px0, px1, py0, py1))
        }
    }
}

/// In the batched face loop's queue: a face drawn alone through `draw_face` (an inset box).
#[cfg(target_arch = "x86_64")]
const QUEUED_ALONE: u32 = 1 << 31;

/// The back-face test of a full-cube mesh face: the eye strictly on the face's outer side
/// (what [`Renderer::draw_face`] requires of it; an eye on the plane sees it edge-on).
#[inline(always)]
fn front_facing(mf: &MeshFace, eye: [f64; 3]) -> bool {
    let a = (mf.dir / 2) as usize;
    let plane = (mf.pos[a] + (mf.dir & 1) as i32) as f64;
    (mf.dir & 1 == 1) == (eye[a] > plane) && eye[a] != plane
}

/// The screen bounds `(x0, x1, y0, y1)` of four view-space corners that all lie in front of
/// the near plane, four lanes at once on x86-64 (SSE2, part of the baseline): per corner the
/// same operations as [`Renderer::screen_rect`]'s scalar projection, one division for all
/// four. `None` when a corner is nearer than the near plane (or the target has no SSE2
/// path): the caller then takes the scalar route, which clips.
#[inline(always)]
fn project4(c: &[[f32; 3]; 4], w: f32, h: f32, kx: f32, ky: f32) -> Option<(f32, f32, f32, f32)> {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is always present on x86-64; only register operations.
        unsafe {
            let lane = |a: usize| _mm_set_ps(c[3][a], c[2][a], c[1][a], c[0][a]);
            let z = lane(2);
            if _mm_movemask_ps(_mm_cmpge_ps(z, _mm_set1_ps(NEAR))) != 0b1111 {
                return None;
            }
            let iz = _mm_div_ps(_mm_set1_ps(1.0), z);
            let sx = _mm_add_ps(
                _mm_set1_ps(0.5 * w),
                _mm_mul_ps(_mm_mul_ps(lane(0), iz), _mm_set1_ps(kx)),
            );
            let sy = _mm_sub_ps(
                _mm_set1_ps(0.5 * h),
                _mm_mul_ps(_mm_mul_ps(lane(1), iz), _mm_set1_ps(ky)),
            );
            // Horizontal min and max of four lanes.
            let hmin = |v: __m128| {
                let v = _mm_min_ps(v, _mm_movehl_ps(v, v));
                _mm_cvtss_f32(_mm_min_ss(v, _mm_shuffle_ps::<0b01>(v, v)))
            };
            let hmax = |v: __m128| {
                let v = _mm_max_ps(v, _mm_movehl_ps(v, v));
                _mm_cvtss_f32(_mm_max_ss(v, _mm_shuffle_ps::<0b01>(v, v)))
            };
            Some((hmin(sx), hmax(sx), hmin(sy), hmax(sy)))
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (c, w, h, kx, ky);
        None
    }
}

/// The pixels `(px0, px1, py0, py1)` (half-open) whose centres `i + ½` lie in the screen
/// rectangle `[x0, x1] × [y0, y1]` widened by `eps` pixels, clamped to the frame `(w, h)`;
/// `None` when there are none.
#[inline(always)]
fn pixel_centres(
    (x0, x1, y0, y1): (f32, f32, f32, f32),
    eps: f32,
    (w, h): (f32, f32),
) -> Option<(usize, usize, usize, usize)> {
    let px0 = ceil_to_index(x0 - 0.5 - eps, w);
    let px1 = floor_to_index(x1 + 0.5 + eps, w);
    let py0 = ceil_to_index(y0 - 0.5 - eps, h);
    let py1 = floor_to_index(y1 + 0.5 + eps, h);
    (px0 < px1 && py0 < py1).then_some((px0, px1, py0, py1))
}

/// `ceil(x)` clamped to `[0, hi]` (no libm call: `f32::ceil` is not inlined without SSE4.1).
#[inline]
fn ceil_to_index(x: f32, hi: f32) -> usize {
    let x = x.clamp(0.0, hi);
    let i = x as usize;
    i + ((i as f32) < x) as usize
}

/// `floor(x)` clamped to `[0, hi]`.
#[inline]
fn floor_to_index(x: f32, hi: f32) -> usize {
    x.clamp(0.0, hi) as usize
}

impl crate::env::Observer for Renderer {
    type Obs = ();
    /// Renders the player's view into [`Renderer::rgb`] and [`Renderer::ids`].
    fn observe(&mut self, world: &World, player: &Player, mobs: &[Mob], arrows: &[Projectile]) {
        let (mut rgb, mut ids) = (std::mem::take(&mut self.rgb), std::mem::take(&mut self.ids));
        let n = self.camera.width * self.camera.height;
        rgb.resize(3 * n, 0);
        ids.resize(n, 0);
        self.render_with_arrows(
            world,
            &View::of_body(&player.body),
            mobs,
            arrows,
            &mut rgb,
            &mut ids,
        );
        self.rgb = rgb;
        self.ids = ids;
    }
}
