//! Minecraft-like mob models: boxes ("cuboids") in model pixels, each with a procedural
//! texture, posed from a mob's [`Body`] for the renderer.
//!
//! # Model space
//!
//! One unit is one Minecraft model pixel (1/16 block at full scale). Origin at the feet, on
//! the ground, in the middle of the body; `+y` up, `+z` the way the mob faces (its `+z` face
//! of the head is the face), `x` across. Proportions follow the Java Edition models
//! (`QuadrupedModel`, `CowModel`, `SheepModel`, `ChickenModel`, `LlamaModel`, `OcelotModel`,
//! `HorseModel`, `WolfModel`, `RabbitModel`, `HumanoidModel`, `SkeletonModel`, `SpiderModel`),
//! simplified to the parts that make a mob recognisable at 224×224.
//!
//! # Placement
//!
//! ```text
//! scale  s = body.height / model.height        (blocks per model pixel: the model's height
//!                                               fits the box; its length may overhang it,
//!                                               as in Minecraft)
//! part   q = Ry(yaw_p) · Rz(roll_p) · Rx(pitch_p + swing) · (p − pivot) + pivot
//! world  w = body.pos + s · Rmob(q),  Rmob(x, y, z) = (x cos θ − z sin θ, y, x sin θ + z cos θ)
//! ```
//!
//! with θ the body yaw ([`crate::physics`]: yaw 0 faces `+z`, 90 faces `−x`), so the model
//! turns continuously with the mob.
//!
//! # Walk animation
//!
//! Legs swing as a pure function of the [`Body`]: phase from the distance along the heading
//! (`pos · forward`, which grows by the distance walked while the heading holds), amplitude
//! from the horizontal speed, so a mob standing still has straight legs and equal bodies draw
//! equal frames.
//!
//! # Textures
//!
//! Each face of a part maps the texel grid of its size in model pixels (a head 8 wide and 8
//! high has 8×8 texels on its face) to a [`Pattern`], which picks one of the four colours of
//! the part's [`Tex`] palette per texel; the renderer adds flat shading and texel noise.

use crate::mob::MobKind;
use crate::physics::Body;

/// Which palette entry a texel takes (see [`texel`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pattern {
    /// Palette 0.
    Plain,
    /// Palette 0 with a quarter of the texels palette 1 (wool, fur, feathers).
    Speckle,
    /// Blobs of palette 1 on palette 0 (cow hide).
    Patches,
    /// Horizontal bands two texels high, palette 0 and 1 (tabby fur).
    Stripes,
    /// Skeleton torso: bone (0) ribs and spine with dark (1) gaps.
    Ribs,
    /// The bottom `n` rows palette 1 (hooves, shoes, hands, bare legs under wool).
    Split(u8),
    /// A face: eyes (white 2, pupil 3), mouth and muzzle (1) on skin (0).
    Face(Face),
    /// Spider's head front: eight red (1, 2) eyes on dark skin.
    SpiderEyes,
    /// A snout's front: two dark (1) nostrils, or one nose on the top row when narrow.
    Nostrils,
}

/// Layout of a [`Pattern::Face`]; rows count from the top, columns from the nearer side
/// edge, so faces are symmetric.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Face {
    pub eye_row: u8,
    pub eye_in: u8,
    /// Eye width in texels: the inner one is the pupil, any outer ones white.
    pub eye_w: u8,
    /// Row of a mouth across the middle four texels (`NONE` for none).
    pub mouth: u8,
    /// Rows of muzzle (palette 1) at the bottom.
    pub muzzle: u8,
}

impl Face {
    pub const NONE: u8 = u8::MAX;
}

/// A part's texture: a pattern and its palette.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tex {
    pub pattern: Pattern,
    pub pal: [[u8; 3]; 4],
}

/// How a part moves with the walk phase.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Swing {
    None,
    /// Pitch about the pivot by `sign · amplitude · cos(phase)` (legs, arms).
    Pitch(f32),
    /// Yaw about the pivot (spider legs).
    Yaw(f32),
}

/// One box of a model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Part {
    /// Min corner and size, model pixels.
    pub min: [f32; 3],
    pub size: [f32; 3],
    /// Centre of the part's rotation.
    pub pivot: [f32; 3],
    /// Static rotation `(pitch about x, yaw about y, roll about z)`, degrees.
    pub rot: [f32; 3],
    pub swing: Swing,
    pub tex: &'static Tex,
    /// Texture of the `+z` (front) face instead of `tex`.
    pub front: Option<&'static Tex>,
}

impl Part {
    const fn new(min: [f32; 3], size: [f32; 3], tex: &'static Tex) -> Part {
        Part {
            min,
            size,
            pivot: [0.0; 3],
            rot: [0.0; 3],
            swing: Swing::None,
            tex,
            front: None,
        }
    }
    const fn front(self, t: &'static Tex) -> Part {
        Part {
            front: Some(t),
            ..self
        }
    }
    const fn rot(self, pivot: [f32; 3], rot: [f32; 3]) -> Part {
        Part { pivot, rot, ..self }
    }
    /// A limb hanging from the middle of its top face that swings by `sign`.
    const fn limb(self, sign: f32) -> Part {
        Part {
            pivot: [
                self.min[0] + self.size[0] / 2.0,
                self.min[1] + self.size[1],
                self.min[2] + self.size[2] / 2.0,
            ],
            swing: Swing::Pitch(sign),
            ..self
        }
    }
}

/// A mob's model.
#[derive(Clone, Copy, Debug)]
pub struct Model {
    pub parts: &'static [Part],
    /// Top of the model in model pixels (the scale fits it to the box height).
    pub height: f32,
}

/// Index of the body (torso) part in every model's `parts`.
pub const BODY: usize = 0;

/// The model of `kind`.
pub fn model(kind: MobKind) -> &'static Model {
    match kind {
        MobKind::Sheep => &SHEEP,
        MobKind::Cow => &COW,
        MobKind::Pig => &PIG,
        MobKind::Chicken => &CHICKEN,
        MobKind::Llama => &LLAMA,
        MobKind::Cat => &CAT,
        MobKind::Horse => &HORSE,
        MobKind::Wolf => &WOLF,
        MobKind::Rabbit => &RABBIT,
        MobKind::Zombie => &ZOMBIE,
        MobKind::Skeleton => &SKELETON,
        MobKind::Spider => &SPIDER,
    }
}

/// A part placed in the world: a corner and the three edge vectors (the part's x, y, z
/// sides, scaled to blocks), world coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlacedPart {
    pub corner: [f64; 3],
    pub edges: [[f64; 3]; 3],
}

impl PlacedPart {
    /// The centre of the box.
    pub fn centre(&self) -> [f64; 3] {
        [0, 1, 2].map(|a| {
            self.corner[a] + 0.5 * (self.edges[0][a] + self.edges[1][a] + self.edges[2][a])
        })
    }
}

/// A model posed for one body: scale, heading and walk swing.
#[derive(Clone, Copy, Debug)]
pub struct Pose {
    pub model: &'static Model,
    pos: [f64; 3],
    /// Blocks per model pixel.
    pub scale: f64,
    sin: f64,
    cos: f64,
    /// Swing angle (radians) of a part with sign +1.
    swing: f64,
}

/// Radians of leg swing per model pixel walked (Minecraft's `limbSwing · 0.6662` at about
/// 4 units per block: 2.66 per block, 1/6 per model pixel).
const SWING_PER_PIXEL: f64 = 2.66 / 16.0;
/// Largest swing, radians, reached at a horizontal speed of [`FULL_SWING_SPEED`].
const MAX_SWING: f64 = 0.6;
/// Blocks per tick.
const FULL_SWING_SPEED: f64 = 0.08;

impl Pose {
    pub fn new(kind: MobKind, body: &Body) -> Pose {
        let model = model(kind);
        let scale = body.height / model.height as f64;
        let (sin, cos) = body.yaw.to_radians().sin_cos();
        // Forward is (−sin, 0, cos).
        let walked = (-body.pos[0] * sin + body.pos[2] * cos) / scale;
        let speed = body.vel[0].hypot(body.vel[2]);
        let amount = (speed / FULL_SWING_SPEED).min(1.0);
        let swing = if amount > 0.0 {
            MAX_SWING * amount * (walked * SWING_PER_PIXEL).cos()
        } else {
            0.0
        };
        Pose {
            model,
            pos: body.pos,
            scale,
            sin,
            cos,
            swing,
        }
    }

    /// Model pixels → world, for a point already rotated by its part.
    fn place_point(&self, q: [f64; 3]) -> [f64; 3] {
        let s = self.scale;
        [
            self.pos[0] + s * (q[0] * self.cos - q[2] * self.sin),
            self.pos[1] + s * q[1],
            self.pos[2] + s * (q[0] * self.sin + q[2] * self.cos),
        ]
    }

    /// Model pixels → world for a direction (no translation).
    fn dir_to_world(&self, q: [f64; 3]) -> [f64; 3] {
        let s = self.scale;
        [
            s * (q[0] * self.cos - q[2] * self.sin),
            s * q[1],
            s * (q[0] * self.sin + q[2] * self.cos),
        ]
    }

    /// `part` in world coordinates.
    pub fn place(&self, part: &Part) -> PlacedPart {
        let mut pitch = (part.rot[0] as f64).to_radians();
        let mut yaw = (part.rot[1] as f64).to_radians();
        match part.swing {
            Swing::None => {}
            Swing::Pitch(k) => pitch += k as f64 * self.swing,
            Swing::Yaw(k) => yaw += 0.5 * k as f64 * self.swing,
        }
        let roll = (part.rot[2] as f64).to_radians();
        let rotate = |v: [f64; 3]| -> [f64; 3] {
            // Rx(pitch), then Rz(roll), then Ry(yaw).
            let (s, c) = pitch.sin_cos();
            let v = [v[0], v[1] * c - v[2] * s, v[1] * s + v[2] * c];
            let (s, c) = roll.sin_cos();
            let v = [v[0] * c - v[1] * s, v[0] * s + v[1] * c, v[2]];
            let (s, c) = yaw.sin_cos();
            [v[0] * c + v[2] * s, v[1], -v[0] * s + v[2] * c]
        };
        let pv = part.pivot.map(|x| x as f64);
        let rel = [0, 1, 2].map(|a| part.min[a] as f64 - pv[a]);
        let r = rotate(rel);
        let corner = self.place_point([r[0] + pv[0], r[1] + pv[1], r[2] + pv[2]]);
        let edges = [0, 1, 2].map(|a| {
            let mut e = [0.0; 3];
            e[a] = part.size[a] as f64;
            self.dir_to_world(rotate(e))
        });
        PlacedPart { corner, edges }
    }

    /// A world box that holds every part in any swing: horizontal radius around the feet
    /// and a height range, each part bounded by a sphere about its pivot.
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let (mut r, mut lo, mut hi) = (0.0f64, 0.0f64, 0.0f64);
        for p in self.model.parts {
            let pv = p.pivot.map(|x| x as f64);
            let fixed = p.rot == [0.0; 3] && p.swing == Swing::None;
            let mut reach = 0.0f64;
            for k in 0..8 {
                let c = [0, 1, 2].map(|a| {
                    p.min[a] as f64
                        + if k >> a & 1 == 1 {
                            p.size[a] as f64
                        } else {
                            0.0
                        }
                });
                if fixed {
                    r = r.max(c[0].hypot(c[2]));
                    lo = lo.min(c[1]);
                    hi = hi.max(c[1]);
                } else {
                    let d = [0, 1, 2].map(|a| c[a] - pv[a]);
                    reach = reach.max((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt());
                }
            }
            if !fixed {
                r = r.max(pv[0].hypot(pv[2]) + reach);
                lo = lo.min(pv[1] - reach);
                hi = hi.max(pv[1] + reach);
            }
        }
        let (r, s) = (r * self.scale, self.scale);
        (
            [self.pos[0] - r, self.pos[1] + lo * s, self.pos[2] - r],
            [self.pos[0] + r, self.pos[1] + hi * s, self.pos[2] + r],
        )
    }
}

/// The centre of `kind`'s body part for `body`, world coordinates (a point that shows the
/// mob's id when nothing is in front: a model has gaps between its legs).
pub fn body_centre(kind: MobKind, body: &Body) -> [f64; 3] {
    let pose = Pose::new(kind, body);
    pose.place(&pose.model.parts[BODY]).centre()
}

#[inline]
fn hash(tu: i32, tv: i32, seed: u32) -> u32 {
    crate::render::mix32((tu as u32).wrapping_mul(0x9e37_79b9) ^ (tv as u32) << 16 ^ seed)
}

/// Palette index of texel `(tu, tv)` of a face `w × h` texels (`tv` from the bottom).
#[inline]
pub fn texel(p: &Pattern, tu: i32, tv: i32, w: i32, h: i32, seed: u32) -> usize {
    let row = h - 1 - tv;
    let col = tu.min(w - 1 - tu);
    match *p {
        Pattern::Plain => 0,
        Pattern::Speckle => (hash(tu, tv, seed) & 3 == 0) as usize,
        Pattern::Patches => {
            let cell = hash((tu + 2 * ((tv >> 2) & 1)) >> 2, tv >> 2, seed);
            (cell % 5 < 2) as usize
        }
        Pattern::Stripes => ((row >> 1) & 1) as usize,
        Pattern::Ribs => {
            let bone = row < 2 || row >= h - 3 || 2 * col + 2 >= w || row % 2 == 0;
            (!bone) as usize
        }
        Pattern::Split(n) => (tv < n as i32) as usize,
        Pattern::Face(f) => {
            let eye = col - f.eye_in as i32;
            if row == f.eye_row as i32 && (0..f.eye_w as i32).contains(&eye) {
                if eye == f.eye_w as i32 - 1 {
                    3
                } else {
                    2
                }
            } else if row == f.mouth as i32 && 2 * col + 4 >= w || tv < f.muzzle as i32 {
                1
            } else {
                0
            }
        }
        Pattern::SpiderEyes => {
            let big = row == 3 && (col == 1 || col == 2);
            let small = row == 2 && col == 3 || row == 4 && col == 0;
            if big {
                1
            } else if small {
                2
            } else {
                0
            }
        }
        Pattern::Nostrils => {
            if w <= 3 {
                (row == 0 && 2 * col + 1 >= w) as usize
            } else {
                (row == h / 2 && col == 0) as usize
            }
        }
    }
}

const fn tex(pattern: Pattern, pal: [[u8; 3]; 4]) -> Tex {
    Tex { pattern, pal }
}
const fn plain(c: [u8; 3]) -> Tex {
    tex(Pattern::Plain, [c; 4])
}
const fn face(eye_row: u8, eye_in: u8, eye_w: u8, mouth: u8, muzzle: u8) -> Pattern {
    Pattern::Face(Face {
        eye_row,
        eye_in,
        eye_w,
        mouth,
        muzzle,
    })
}
const NO: u8 = Face::NONE;
const WHITE: [u8; 3] = [235, 235, 235];
const BLACK: [u8; 3] = [20, 20, 22];

// ---- sheep ----
const WOOL_C: [u8; 3] = [232, 232, 228];
const SHEEP_SKIN: [u8; 3] = [214, 184, 150];
static WOOL: Tex = tex(Pattern::Speckle, [WOOL_C, [205, 205, 200], WOOL_C, WOOL_C]);
static SHEEP_FACE: Tex = tex(
    face(2, 0, 2, NO, 1),
    [SHEEP_SKIN, [196, 150, 130], WHITE, BLACK],
);
static SHEEP_LEG: Tex = tex(Pattern::Split(6), [WOOL_C, SHEEP_SKIN, WOOL_C, WOOL_C]);
static SHEEP: Model = Model {
    height: 22.0,
    parts: &[
        Part::new([-6.0, 11.0, -8.0], [12.0, 10.0, 17.0], &WOOL),
        Part::new([-3.0, 16.0, 7.0], [6.0, 6.0, 8.0], &WOOL).front(&SHEEP_FACE),
        Part::new([-5.0, 0.0, -7.0], [4.0, 11.0, 4.0], &SHEEP_LEG).limb(1.0),
        Part::new([1.0, 0.0, -7.0], [4.0, 11.0, 4.0], &SHEEP_LEG).limb(-1.0),
        Part::new([-5.0, 0.0, 4.0], [4.0, 11.0, 4.0], &SHEEP_LEG).limb(-1.0),
        Part::new([1.0, 0.0, 4.0], [4.0, 11.0, 4.0], &SHEEP_LEG).limb(1.0),
    ],
};

// ---- cow ----
const HIDE_DARK: [u8; 3] = [48, 38, 32];
static HIDE: Tex = tex(Pattern::Patches, [HIDE_DARK, WHITE, HIDE_DARK, HIDE_DARK]);
static COW_FACE: Tex = tex(
    face(2, 1, 2, NO, 2),
    [HIDE_DARK, [205, 165, 155], WHITE, BLACK],
);
static HORN: Tex = plain([222, 216, 200]);
static UDDER: Tex = plain([232, 160, 160]);
static COW: Model = Model {
    height: 25.0,
    parts: &[
        Part::new([-6.0, 12.0, -9.0], [12.0, 10.0, 18.0], &HIDE),
        Part::new([-4.0, 15.0, 9.0], [8.0, 8.0, 6.0], &HIDE).front(&COW_FACE),
        Part::new([-5.0, 22.0, 11.0], [1.0, 3.0, 1.0], &HORN),
        Part::new([4.0, 22.0, 11.0], [1.0, 3.0, 1.0], &HORN),
        Part::new([-2.0, 11.0, -6.0], [4.0, 1.0, 5.0], &UDDER),
        Part::new([-6.0, 0.0, -8.0], [4.0, 12.0, 4.0], &HIDE).limb(1.0),
        Part::new([2.0, 0.0, -8.0], [4.0, 12.0, 4.0], &HIDE).limb(-1.0),
        Part::new([-6.0, 0.0, 4.0], [4.0, 12.0, 4.0], &HIDE).limb(-1.0),
        Part::new([2.0, 0.0, 4.0], [4.0, 12.0, 4.0], &HIDE).limb(1.0),
    ],
};

// ---- pig ----
const PINK: [u8; 3] = [240, 165, 165];
static PIG_SKIN: Tex = tex(Pattern::Speckle, [PINK, [226, 146, 150], PINK, PINK]);
static PIG_FACE: Tex = tex(face(3, 0, 2, NO, 0), [PINK, PINK, WHITE, BLACK]);
static SNOUT: Tex = tex(
    Pattern::Nostrils,
    [[250, 184, 184], [120, 58, 70], PINK, PINK],
);
static PIG: Model = Model {
    height: 16.0,
    parts: &[
        Part::new([-5.0, 6.0, -8.0], [10.0, 8.0, 16.0], &PIG_SKIN),
        Part::new([-4.0, 8.0, 6.0], [8.0, 8.0, 8.0], &PIG_SKIN).front(&PIG_FACE),
        Part::new([-2.0, 9.0, 14.0], [4.0, 3.0, 1.0], &PIG_SKIN).front(&SNOUT),
        Part::new([-5.0, 0.0, -7.0], [4.0, 6.0, 4.0], &PIG_SKIN).limb(1.0),
        Part::new([1.0, 0.0, -7.0], [4.0, 6.0, 4.0], &PIG_SKIN).limb(-1.0),
        Part::new([-5.0, 0.0, 3.0], [4.0, 6.0, 4.0], &PIG_SKIN).limb(-1.0),
        Part::new([1.0, 0.0, 3.0], [4.0, 6.0, 4.0], &PIG_SKIN).limb(1.0),
    ],
};

// ---- chicken ----
const FEATHER_C: [u8; 3] = [250, 250, 244];
static FEATHER: Tex = tex(
    Pattern::Speckle,
    [FEATHER_C, [222, 222, 216], FEATHER_C, FEATHER_C],
);
static CHICKEN_FACE: Tex = tex(face(1, 0, 1, NO, 0), [FEATHER_C, FEATHER_C, BLACK, BLACK]);
static BEAK: Tex = plain([242, 178, 40]);
static WATTLE: Tex = plain([212, 30, 30]);
static CHICKEN_LEG: Tex = plain([236, 166, 40]);
static CHICKEN: Model = Model {
    height: 15.0,
    parts: &[
        Part::new([-3.0, 5.0, -4.0], [6.0, 6.0, 8.0], &FEATHER),
        Part::new([-2.0, 9.0, 3.0], [4.0, 6.0, 3.0], &FEATHER).front(&CHICKEN_FACE),
        Part::new([-2.0, 11.0, 6.0], [4.0, 2.0, 2.0], &BEAK),
        Part::new([-1.0, 9.0, 6.0], [2.0, 2.0, 1.0], &WATTLE),
        Part::new([-4.0, 7.0, -3.0], [1.0, 4.0, 6.0], &FEATHER),
        Part::new([3.0, 7.0, -3.0], [1.0, 4.0, 6.0], &FEATHER),
        Part::new([-2.0, 0.0, -0.5], [1.0, 5.0, 1.0], &CHICKEN_LEG).limb(1.0),
        Part::new([1.0, 0.0, -0.5], [1.0, 5.0, 1.0], &CHICKEN_LEG).limb(-1.0),
    ],
};

// ---- llama ----
const LLAMA_C: [u8; 3] = [226, 206, 162];
static LLAMA_WOOL: Tex = tex(
    Pattern::Speckle,
    [LLAMA_C, [204, 182, 138], LLAMA_C, LLAMA_C],
);
static LLAMA_FACE: Tex = tex(face(1, 0, 1, NO, 0), [LLAMA_C, LLAMA_C, BLACK, BLACK]);
static LLAMA_SNOUT: Tex = tex(
    Pattern::Nostrils,
    [[214, 192, 150], [80, 60, 50], LLAMA_C, LLAMA_C],
);
static LLAMA: Model = Model {
    height: 35.0,
    parts: &[
        Part::new([-6.0, 14.0, -9.0], [12.0, 10.0, 18.0], &LLAMA_WOOL),
        Part::new([-4.0, 16.0, 6.0], [8.0, 16.0, 6.0], &LLAMA_WOOL).front(&LLAMA_FACE),
        Part::new([-2.0, 28.0, 12.0], [4.0, 4.0, 5.0], &LLAMA_WOOL).front(&LLAMA_SNOUT),
        Part::new([-4.0, 32.0, 8.0], [3.0, 3.0, 2.0], &LLAMA_WOOL),
        Part::new([1.0, 32.0, 8.0], [3.0, 3.0, 2.0], &LLAMA_WOOL),
        Part::new([-6.0, 0.0, -8.0], [4.0, 14.0, 4.0], &LLAMA_WOOL).limb(1.0),
        Part::new([2.0, 0.0, -8.0], [4.0, 14.0, 4.0], &LLAMA_WOOL).limb(-1.0),
        Part::new([-6.0, 0.0, 4.0], [4.0, 14.0, 4.0], &LLAMA_WOOL).limb(-1.0),
        Part::new([2.0, 0.0, 4.0], [4.0, 14.0, 4.0], &LLAMA_WOOL).limb(1.0),
    ],
};

// ---- cat ----
const TABBY: [u8; 3] = [206, 146, 66];
static CAT_FUR: Tex = tex(Pattern::Stripes, [TABBY, [164, 104, 40], TABBY, TABBY]);
static CAT_FACE: Tex = tex(face(1, 0, 2, NO, 0), [TABBY, TABBY, [96, 190, 72], BLACK]);
static CAT_NOSE: Tex = plain([226, 150, 150]);
static CAT: Model = Model {
    height: 15.0,
    parts: &[
        Part::new([-2.5, 6.0, -7.0], [5.0, 5.0, 14.0], &CAT_FUR),
        Part::new([-2.5, 9.0, 7.0], [5.0, 4.0, 5.0], &CAT_FUR).front(&CAT_FACE),
        Part::new([-2.0, 13.0, 9.0], [1.0, 2.0, 2.0], &CAT_FUR),
        Part::new([1.0, 13.0, 9.0], [1.0, 2.0, 2.0], &CAT_FUR),
        Part::new([-1.5, 9.0, 12.0], [3.0, 2.0, 1.0], &CAT_NOSE),
        Part::new([-0.5, 10.0, -15.0], [1.0, 1.0, 8.0], &CAT_FUR)
            .rot([0.0, 10.5, -7.0], [30.0, 0.0, 0.0]),
        Part::new([-2.5, 0.0, -6.0], [2.0, 6.0, 2.0], &CAT_FUR).limb(1.0),
        Part::new([0.5, 0.0, -6.0], [2.0, 6.0, 2.0], &CAT_FUR).limb(-1.0),
        Part::new([-2.5, 0.0, 4.0], [2.0, 6.0, 2.0], &CAT_FUR).limb(-1.0),
        Part::new([0.5, 0.0, 4.0], [2.0, 6.0, 2.0], &CAT_FUR).limb(1.0),
    ],
};

// ---- horse ----
const COAT_C: [u8; 3] = [142, 92, 52];
const MANE_C: [u8; 3] = [62, 42, 26];
static COAT: Tex = tex(Pattern::Speckle, [COAT_C, [124, 80, 44], COAT_C, COAT_C]);
static HORSE_LEG: Tex = tex(Pattern::Split(2), [COAT_C, [70, 60, 54], COAT_C, COAT_C]);
static MANE: Tex = plain(MANE_C);
static HORSE_FACE: Tex = tex(face(0, 0, 1, NO, 2), [COAT_C, [110, 72, 44], BLACK, BLACK]);
static HORSE: Model = Model {
    height: 35.0,
    parts: &[
        Part::new([-5.0, 11.0, -11.0], [10.0, 10.0, 22.0], &COAT),
        Part::new([-3.0, 17.0, 8.0], [6.0, 12.0, 6.0], &COAT),
        Part::new([-1.0, 19.0, 7.0], [2.0, 12.0, 1.0], &MANE),
        Part::new([-3.0, 27.0, 8.0], [6.0, 5.0, 11.0], &COAT).front(&HORSE_FACE),
        Part::new([-2.5, 32.0, 9.0], [2.0, 3.0, 1.0], &COAT),
        Part::new([0.5, 32.0, 9.0], [2.0, 3.0, 1.0], &COAT),
        Part::new([-1.5, 17.0, -21.0], [3.0, 3.0, 10.0], &MANE)
            .rot([0.0, 18.5, -11.0], [-50.0, 0.0, 0.0]),
        Part::new([-5.0, 0.0, -10.0], [4.0, 11.0, 4.0], &HORSE_LEG).limb(1.0),
        Part::new([1.0, 0.0, -10.0], [4.0, 11.0, 4.0], &HORSE_LEG).limb(-1.0),
        Part::new([-5.0, 0.0, 6.0], [4.0, 11.0, 4.0], &HORSE_LEG).limb(-1.0),
        Part::new([1.0, 0.0, 6.0], [4.0, 11.0, 4.0], &HORSE_LEG).limb(1.0),
    ],
};

// ---- wolf ----
const WOLF_C: [u8; 3] = [214, 208, 202];
static WOLF_FUR: Tex = tex(Pattern::Speckle, [WOLF_C, [182, 176, 170], WOLF_C, WOLF_C]);
static WOLF_FACE: Tex = tex(face(2, 1, 1, NO, 0), [WOLF_C, WOLF_C, BLACK, BLACK]);
static WOLF_NOSE: Tex = tex(
    Pattern::Nostrils,
    [[196, 190, 184], [30, 28, 28], WOLF_C, WOLF_C],
);
static WOLF: Model = Model {
    height: 18.0,
    parts: &[
        Part::new([-3.0, 8.0, -8.0], [6.0, 6.0, 9.0], &WOLF_FUR),
        Part::new([-4.0, 8.0, 1.0], [8.0, 7.0, 6.0], &WOLF_FUR),
        Part::new([-3.0, 10.0, 7.0], [6.0, 6.0, 4.0], &WOLF_FUR).front(&WOLF_FACE),
        Part::new([-1.5, 10.0, 11.0], [3.0, 3.0, 4.0], &WOLF_FUR).front(&WOLF_NOSE),
        Part::new([-3.0, 16.0, 8.0], [2.0, 2.0, 1.0], &WOLF_FUR),
        Part::new([1.0, 16.0, 8.0], [2.0, 2.0, 1.0], &WOLF_FUR),
        Part::new([-1.0, 11.0, -16.0], [2.0, 2.0, 8.0], &WOLF_FUR)
            .rot([0.0, 12.0, -8.0], [-30.0, 0.0, 0.0]),
        Part::new([-3.0, 0.0, -7.0], [2.0, 8.0, 2.0], &WOLF_FUR).limb(1.0),
        Part::new([1.0, 0.0, -7.0], [2.0, 8.0, 2.0], &WOLF_FUR).limb(-1.0),
        Part::new([-3.0, 0.0, 3.0], [2.0, 8.0, 2.0], &WOLF_FUR).limb(-1.0),
        Part::new([1.0, 0.0, 3.0], [2.0, 8.0, 2.0], &WOLF_FUR).limb(1.0),
    ],
};

// ---- rabbit ----
const RABBIT_C: [u8; 3] = [162, 126, 90];
static RABBIT_FUR: Tex = tex(
    Pattern::Speckle,
    [RABBIT_C, [134, 104, 74], RABBIT_C, RABBIT_C],
);
static RABBIT_FACE: Tex = tex(
    face(1, 0, 1, 3, 0),
    [RABBIT_C, [224, 150, 150], BLACK, BLACK],
);
static RABBIT_TAIL: Tex = plain([242, 242, 240]);
static RABBIT: Model = Model {
    height: 14.0,
    parts: &[
        Part::new([-3.0, 2.0, -4.0], [6.0, 5.0, 9.0], &RABBIT_FUR),
        Part::new([-2.5, 5.0, 4.0], [5.0, 4.0, 5.0], &RABBIT_FUR).front(&RABBIT_FACE),
        Part::new([-2.5, 9.0, 5.0], [2.0, 5.0, 1.0], &RABBIT_FUR),
        Part::new([0.5, 9.0, 5.0], [2.0, 5.0, 1.0], &RABBIT_FUR),
        Part::new([-1.5, 3.0, -6.0], [3.0, 3.0, 2.0], &RABBIT_TAIL),
        Part::new([-3.0, 0.0, -4.0], [2.0, 2.0, 5.0], &RABBIT_FUR),
        Part::new([1.0, 0.0, -4.0], [2.0, 2.0, 5.0], &RABBIT_FUR),
        Part::new([-2.0, 0.0, 2.0], [1.5, 2.0, 1.5], &RABBIT_FUR),
        Part::new([0.5, 0.0, 2.0], [1.5, 2.0, 1.5], &RABBIT_FUR),
    ],
};

// ---- zombie ----
const ZOMBIE_SKIN_C: [u8; 3] = [82, 142, 82];
const SHIRT_C: [u8; 3] = [0, 168, 170];
static ZOMBIE_SKIN: Tex = tex(
    Pattern::Speckle,
    [ZOMBIE_SKIN_C, [70, 126, 70], ZOMBIE_SKIN_C, ZOMBIE_SKIN_C],
);
static ZOMBIE_FACE: Tex = tex(
    face(4, 1, 2, 6, 0),
    [ZOMBIE_SKIN_C, [52, 92, 52], [28, 44, 28], [14, 22, 14]],
);
static SHIRT: Tex = tex(Pattern::Speckle, [SHIRT_C, [0, 148, 154], SHIRT_C, SHIRT_C]);
static ZOMBIE_ARM: Tex = tex(
    Pattern::Split(8),
    [SHIRT_C, ZOMBIE_SKIN_C, SHIRT_C, SHIRT_C],
);
static TROUSERS: Tex = tex(
    Pattern::Split(2),
    [[62, 62, 152], [92, 92, 92], BLACK, BLACK],
);
static ZOMBIE: Model = Model {
    height: 32.0,
    parts: &[
        Part::new([-4.0, 12.0, -2.0], [8.0, 12.0, 4.0], &SHIRT),
        Part::new([-4.0, 24.0, -4.0], [8.0, 8.0, 8.0], &ZOMBIE_SKIN).front(&ZOMBIE_FACE),
        // Arms held forward, as zombies walk.
        Part::new([-8.0, 12.0, -2.0], [4.0, 12.0, 4.0], &ZOMBIE_ARM)
            .rot([-6.0, 22.0, 0.0], [-90.0, 0.0, 0.0]),
        Part::new([4.0, 12.0, -2.0], [4.0, 12.0, 4.0], &ZOMBIE_ARM)
            .rot([6.0, 22.0, 0.0], [-90.0, 0.0, 0.0]),
        Part::new([-4.0, 0.0, -2.0], [4.0, 12.0, 4.0], &TROUSERS).limb(1.0),
        Part::new([0.0, 0.0, -2.0], [4.0, 12.0, 4.0], &TROUSERS).limb(-1.0),
    ],
};

// ---- skeleton ----
const BONE_C: [u8; 3] = [204, 204, 198];
const GAP_C: [u8; 3] = [52, 52, 52];
static BONE: Tex = tex(Pattern::Speckle, [BONE_C, [178, 178, 172], BONE_C, BONE_C]);
static RIBS: Tex = tex(Pattern::Ribs, [BONE_C, GAP_C, BONE_C, BONE_C]);
static SKULL_FACE: Tex = tex(
    face(3, 1, 2, 6, 0),
    [BONE_C, [84, 84, 84], GAP_C, [30, 30, 30]],
);
static SKELETON: Model = Model {
    height: 32.0,
    parts: &[
        Part::new([-4.0, 12.0, -2.0], [8.0, 12.0, 4.0], &RIBS),
        Part::new([-4.0, 24.0, -4.0], [8.0, 8.0, 8.0], &BONE).front(&SKULL_FACE),
        Part::new([-6.0, 12.0, -1.0], [2.0, 12.0, 2.0], &BONE).limb(-1.0),
        Part::new([4.0, 12.0, -1.0], [2.0, 12.0, 2.0], &BONE).limb(1.0),
        Part::new([-3.0, 0.0, -1.0], [2.0, 12.0, 2.0], &BONE).limb(1.0),
        Part::new([1.0, 0.0, -1.0], [2.0, 12.0, 2.0], &BONE).limb(-1.0),
    ],
};

// ---- spider ----
const SPIDER_C: [u8; 3] = [56, 46, 40];
static SPIDER_SKIN: Tex = tex(
    Pattern::Speckle,
    [SPIDER_C, [34, 29, 27], SPIDER_C, SPIDER_C],
);
static SPIDER_FACE: Tex = tex(
    Pattern::SpiderEyes,
    [SPIDER_C, [214, 30, 30], [160, 24, 24], SPIDER_C],
);
/// Leg `k` (0 front … 3 back) on side `side` (+1: `+x`): 14 long from a pivot on the neck,
/// spread `spread` degrees forward, sloping 35° down to the ground.
const fn spider_leg(side: f32, k: usize) -> Part {
    let z = [2.0, 1.0, -1.0, -2.0][k];
    let spread = [40.0, 15.0, -15.0, -40.0][k];
    let x0 = if side > 0.0 { 3.0 } else { -17.0 };
    let sign = if k % 2 == 0 { side } else { -side };
    Part {
        swing: Swing::Yaw(sign),
        ..Part::new([x0, 7.0, z - 1.0], [14.0, 2.0, 2.0], &SPIDER_SKIN)
            .rot([3.0 * side, 8.0, z], [0.0, -side * spread, -side * 35.0])
    }
}
static SPIDER: Model = Model {
    height: 12.0,
    parts: &[
        Part::new([-5.0, 4.0, -15.0], [10.0, 8.0, 12.0], &SPIDER_SKIN),
        Part::new([-3.0, 5.0, -3.0], [6.0, 6.0, 6.0], &SPIDER_SKIN),
        Part::new([-4.0, 4.0, 3.0], [8.0, 8.0, 8.0], &SPIDER_SKIN).front(&SPIDER_FACE),
        spider_leg(1.0, 0),
        spider_leg(1.0, 1),
        spider_leg(1.0, 2),
        spider_leg(1.0, 3),
        spider_leg(-1.0, 0),
        spider_leg(-1.0, 1),
        spider_leg(-1.0, 2),
        spider_leg(-1.0, 3),
    ],
};
