//! Procedural 16×16 block textures, Minecraft-like: ore specks on stone, grass tufts over dirt
//! on the sides, bark and rings on logs, plank seams, the crafting table's grid, the
//! furnace's mouth, the chest's latch… Built once (deterministically, from a fixed hash) into
//! an atlas the renderer indexes per pixel.
//!
//! Layout: every block has six 256-texel tiles, one per face direction (see [`Tile`]), laid
//! out so the shading loop indexes every face the same way, `tile + (tu | tv << 4)`, and side
//! textures come out upright and unmirrored seen from outside.

use crate::block::Block;
use std::sync::OnceLock;

/// Number of block types (`Block as u8` is below this).
const BLOCKS: usize = 32;
const TILE: usize = 256;

/// Which tile of a block a face uses: one per face direction, in the renderer's order
/// `axis * 2 + positive`. The renderer's texel coordinates `(tu, tv)` of a face with normal
/// axis `a` run along world axes `(a+1) % 3` and `(a+2) % 3`: for x faces `tu` is up and `tv`
/// along z; for z faces `tu` is along x and `tv` up; for y faces `tu` is along z, `tv` along
/// x. Seen from outside, the viewer's right is −z on the +x face, +z on −x, +x on +z and −x
/// on −z (the view basis of [`crate::render`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tile {
    NegX = 0,
    PosX = 1,
    Bottom = 2,
    Top = 3,
    NegZ = 4,
    PosZ = 5,
}

const TILES: usize = 6;

impl Tile {
    /// The tile of a face direction `axis * 2 + positive`.
    pub fn of_dir(dir: u8) -> Tile {
        match dir {
            0 => Tile::NegX,
            1 => Tile::PosX,
            2 => Tile::Bottom,
            3 => Tile::Top,
            4 => Tile::NegZ,
            _ => Tile::PosZ,
        }
    }
}

/// The atlas: `BLOCKS × 6` tiles of 256 RGB texels.
pub struct Atlas {
    pub texels: Vec<[u8; 3]>,
    /// The same texels as `r | g << 8 | b << 16`, one `u32` each: what the renderer's
    /// vectorised shading gathers, eight texels a load.
    pub packed: Vec<u32>,
}

impl Atlas {
    /// Start of `block`'s tile `t` in [`Atlas::texels`].
    #[inline]
    pub fn offset(block: Block, t: Tile) -> u32 {
        ((block as usize * TILES + t as usize) * TILE) as u32
    }
}

/// The atlas, built on first use.
pub fn atlas() -> &'static Atlas {
    static ATLAS: OnceLock<Atlas> = OnceLock::new();
    ATLAS.get_or_init(build)
}

fn hash(x: u32, y: u32, seed: u32) -> u32 {
    let mut h = x
        .wrapping_mul(0x9e37_79b1)
        .wrapping_add(y.wrapping_mul(0x85eb_ca77))
        ^ seed.wrapping_mul(0xc2b2_ae3d);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2c1b_3c6d);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297a_2d39);
    h ^ (h >> 15)
}

/// Uniform in [0, 1).
fn unit(x: u32, y: u32, seed: u32) -> f32 {
    (hash(x, y, seed) >> 8) as f32 / (1u32 << 24) as f32
}

fn scale(c: [u8; 3], k: f32) -> [u8; 3] {
    c.map(|v| (v as f32 * k).clamp(0.0, 255.0) as u8)
}

/// A texture in upright coordinates: `f(col, row)`, row 0 at the top.
type Tex = [[u8; 3]; TILE];

fn make(f: impl Fn(u32, u32) -> [u8; 3]) -> Tex {
    let mut t = [[0u8; 3]; TILE];
    for row in 0..16 {
        for col in 0..16 {
            t[(row * 16 + col) as usize] = f(col, row);
        }
    }
    t
}

/// Base colour with per-texel brightness noise of ±`amp`.
fn noisy(c: [u8; 3], amp: f32, seed: u32) -> Tex {
    make(|x, y| scale(c, 1.0 + amp * (2.0 * unit(x, y, seed) - 1.0)))
}

fn stone() -> Tex {
    make(|x, y| {
        let blotch = unit(x / 3, y / 2, 7) < 0.25;
        let k = 0.9 + 0.2 * unit(x, y, 1) - if blotch { 0.08 } else { 0.0 };
        scale([125, 125, 125], k)
    })
}

fn dirt() -> Tex {
    make(|x, y| {
        let r = unit(x, y, 2);
        let k = if r < 0.12 {
            0.72
        } else if r > 0.9 {
            1.18
        } else {
            0.92 + 0.1 * r
        };
        scale([134, 96, 67], k)
    })
}

/// Clusters of `ore` specks on stone.
fn ore(colour: [u8; 3], seed: u32) -> Tex {
    let s = stone();
    make(|x, y| {
        // Five cluster centres, each a plus-shaped blob of specks.
        for i in 0..5 {
            let cx = 2 + hash(i, 0, seed) % 12;
            let cy = 2 + hash(i, 1, seed) % 12;
            let (dx, dy) = (x.abs_diff(cx), y.abs_diff(cy));
            if dx + dy <= 1 && unit(x, y, seed + 9) < 0.85 {
                return scale(colour, 0.85 + 0.3 * unit(x, y, seed));
            }
        }
        s[(y * 16 + x) as usize]
    })
}

fn planks(c: [u8; 3]) -> Tex {
    make(|x, y| {
        let board = y / 4;
        // Seams between boards, and a butt joint per board at a staggered column.
        let seam = y % 4 == 3 || x == (board * 7 + 3) % 16;
        let grain = 0.92 + 0.12 * unit(x / 4, y, 3 + board);
        scale(c, if seam { 0.62 } else { grain })
    })
}

fn log_side() -> Tex {
    make(|x, y| {
        let stripe = hash(x, 0, 11) % 3 == 0;
        let k = if stripe {
            0.7
        } else {
            0.95 + 0.12 * unit(x, y / 3, 12)
        };
        scale([102, 81, 50], k)
    })
}

fn log_top() -> Tex {
    make(|x, y| {
        let (dx, dy) = (x as f32 - 7.5, y as f32 - 7.5);
        let r = (dx * dx + dy * dy).sqrt();
        if r > 6.8 {
            return scale([102, 81, 50], 0.9);
        }
        let ring = (r as u32) % 2 == 0;
        scale([176, 144, 90], if ring { 0.85 } else { 1.0 })
    })
}

fn grass_side() -> Tex {
    let d = dirt();
    make(|x, y| {
        // A green fringe 3–5 texels deep, ragged per column.
        let depth = 3 + hash(x, 0, 21) % 3;
        if y < depth {
            scale([106, 170, 64], 0.85 + 0.25 * unit(x, y, 22))
        } else {
            d[(y * 16 + x) as usize]
        }
    })
}

fn leaves() -> Tex {
    make(|x, y| {
        let r = unit(x, y, 31);
        let k = if r < 0.18 {
            0.45
        } else {
            0.8 + 0.35 * unit(x, y, 32)
        };
        scale([58, 122, 38], k)
    })
}

fn cobblestone() -> Tex {
    make(|x, y| {
        // Stones on a jittered 4×4 grid with dark mortar around them.
        let (cx, cy) = (x / 4, y / 4);
        let jitter = hash(cx, cy, 41) % 2;
        let edge = (x + jitter) % 4 == 0 || (y + (cx % 2)) % 4 == 0;
        if edge {
            scale([110, 110, 110], 0.6)
        } else {
            scale(
                [110, 110, 110],
                0.85 + 0.3 * unit(cx, cy, 42) + 0.08 * unit(x, y, 43),
            )
        }
    })
}

fn crafting_top() -> Tex {
    let p = planks([162, 131, 79]);
    make(|x, y| {
        let border = x == 0 || y == 0 || x == 15 || y == 15;
        let grid = (2..14).contains(&x) && (2..14).contains(&y) && (x % 4 == 1 || y % 4 == 1);
        if border || grid {
            [80, 55, 35]
        } else {
            p[(y * 16 + x) as usize]
        }
    })
}

fn crafting_side() -> Tex {
    let p = planks([162, 131, 79]);
    make(|x, y| {
        // A dark top band, then a saw and a hammer as dark shapes on planks.
        if y < 3 {
            return [110, 75, 45];
        }
        let saw = (3..7).contains(&x) && (5..13).contains(&y) && (x + y) % 2 == 0;
        let hammer =
            ((10..13).contains(&x) && (5..7).contains(&y)) || (x == 11 && (7..13).contains(&y));
        if saw {
            [150, 150, 150]
        } else if hammer {
            [70, 50, 35]
        } else {
            p[(y * 16 + x) as usize]
        }
    })
}

fn furnace_side() -> Tex {
    let c = cobblestone();
    make(|x, y| {
        let mouth = (4..12).contains(&x) && (8..14).contains(&y);
        let vent = (4..12).contains(&x) && y == 4;
        if mouth {
            [30, 30, 30]
        } else if vent {
            [60, 60, 60]
        } else {
            c[(y * 16 + x) as usize]
        }
    })
}

fn chest_side() -> Tex {
    make(|x, y| {
        let rim = x == 0 || x == 15 || y == 0 || y == 15;
        let band = y == 5 || y == 6;
        let latch = (7..9).contains(&x) && (4..9).contains(&y);
        if latch {
            [190, 190, 190]
        } else if rim || band {
            [95, 60, 25]
        } else {
            scale([165, 115, 45], 0.9 + 0.15 * unit(x / 3, y, 51))
        }
    })
}

fn chest_top() -> Tex {
    make(|x, y| {
        if x == 0 || x == 15 || y == 0 || y == 15 {
            [95, 60, 25]
        } else {
            scale([165, 115, 45], 0.9 + 0.15 * unit(x / 3, y, 52))
        }
    })
}

fn diamond_block() -> Tex {
    make(|x, y| {
        let border = x == 0 || y == 0 || x == 15 || y == 15;
        let shine = (x + y) % 7 == 0 && (2..14).contains(&x);
        if border {
            [60, 170, 165]
        } else if shine {
            [200, 255, 250]
        } else {
            scale([98, 219, 214], 0.93 + 0.1 * unit(x, y, 61))
        }
    })
}

fn cactus_side() -> Tex {
    make(|x, y| {
        let rib = x % 4 == 1;
        let spine = x % 4 == 3 && y % 4 == 2;
        if spine {
            [220, 220, 170]
        } else if rib {
            [60, 100, 30]
        } else {
            scale([80, 124, 40], 0.92 + 0.12 * unit(x, y, 71))
        }
    })
}

fn water() -> Tex {
    make(|x, y| {
        let ripple = ((x + 2 * y + hash(y, 0, 81) % 3) % 8) < 2;
        scale(
            [52, 88, 200],
            if ripple {
                1.15
            } else {
                0.95 + 0.08 * unit(x, y, 82)
            },
        )
    })
}

fn lava() -> Tex {
    make(|x, y| {
        let hot = unit(x / 2, y / 2, 91) > 0.6;
        if hot {
            [250, 190, 60]
        } else {
            scale([220, 100, 20], 0.85 + 0.25 * unit(x, y, 92))
        }
    })
}

/// `(top, bottom, side)` textures of a block.
fn textures(b: Block) -> (Tex, Tex, Tex) {
    let all = |t: Tex| (t, t, t);
    match b {
        Block::Air => all(noisy([0, 0, 0], 0.0, 0)),
        Block::Stone => all(stone()),
        Block::Dirt => all(dirt()),
        Block::Grass => (noisy([106, 170, 64], 0.12, 23), dirt(), grass_side()),
        Block::Sand => all(noisy([219, 207, 163], 0.06, 101)),
        Block::Gravel => all(make(|x, y| {
            let r = unit(x, y, 102);
            if r < 0.3 {
                [110, 100, 98]
            } else if r > 0.8 {
                [160, 150, 148]
            } else {
                [136, 126, 126]
            }
        })),
        Block::Water => all(water()),
        Block::Bedrock => all(make(|x, y| {
            scale(
                [60, 60, 60],
                if unit(x, y, 103) < 0.4 { 0.55 } else { 1.25 },
            )
        })),
        Block::Log => (log_top(), log_top(), log_side()),
        Block::Leaves => all(leaves()),
        Block::Planks => all(planks([162, 131, 79])),
        Block::CoalOre => all(ore([35, 35, 35], 201)),
        Block::IronOre => all(ore([216, 175, 147], 202)),
        Block::GoldOre => all(ore([250, 220, 70], 203)),
        Block::DiamondOre => all(ore([90, 230, 225], 204)),
        Block::DiamondBlock => all(diamond_block()),
        Block::CraftingTable => (crafting_top(), planks([162, 131, 79]), crafting_side()),
        Block::Furnace => (
            noisy([110, 110, 110], 0.08, 104),
            noisy([110, 110, 110], 0.08, 104),
            furnace_side(),
        ),
        Block::Anvil => (
            noisy([85, 85, 85], 0.1, 105),
            noisy([55, 55, 55], 0.1, 106),
            make(|x, y| {
                let waist = (4..12).contains(&x) || !(4..=12).contains(&y);
                if waist {
                    scale([68, 68, 68], 0.9 + 0.15 * unit(x, y, 107))
                } else {
                    [40, 40, 40]
                }
            }),
        ),
        Block::Chest => (chest_top(), chest_top(), chest_side()),
        Block::Torch => all(noisy([255, 210, 90], 0.1, 108)),
        Block::Dandelion => all(noisy([240, 220, 40], 0.1, 109)),
        Block::Poppy => all(noisy([200, 30, 30], 0.1, 110)),
        Block::Cactus => (
            noisy([90, 140, 50], 0.1, 111),
            noisy([90, 140, 50], 0.1, 111),
            cactus_side(),
        ),
        Block::Snow => all(noisy([245, 250, 250], 0.03, 112)),
        Block::Cobblestone => all(cobblestone()),
        Block::Lava => all(lava()),
    }
}

fn build() -> Atlas {
    let mut texels = vec![[0u8; 3]; BLOCKS * TILES * TILE];
    for id in 0..BLOCKS as u8 {
        let b = Block::from_u8(id);
        if b as u8 != id {
            continue; // not a block id
        }
        let (top, bottom, side) = textures(b);
        let base = |t: Tile| Atlas::offset(b, t) as usize;
        for tu in 0..16usize {
            for tv in 0..16usize {
                let k = tu | tv << 4;
                // Top and bottom: any orientation (col = tv, row = tu).
                texels[base(Tile::Top) + k] = top[tu * 16 + tv];
                texels[base(Tile::Bottom) + k] = bottom[tu * 16 + tv];
                // x faces: tu is up (row 15 − tu); the column runs toward the viewer's right.
                texels[base(Tile::NegX) + k] = side[(15 - tu) * 16 + tv];
                texels[base(Tile::PosX) + k] = side[(15 - tu) * 16 + (15 - tv)];
                // z faces: tv is up (row 15 − tv).
                texels[base(Tile::PosZ) + k] = side[(15 - tv) * 16 + tu];
                texels[base(Tile::NegZ) + k] = side[(15 - tv) * 16 + (15 - tu)];
            }
        }
    }
    let packed = texels
        .iter()
        .map(|&[r, g, b]| r as u32 | (g as u32) << 8 | (b as u32) << 16)
        .collect();
    Atlas { texels, packed }
}
