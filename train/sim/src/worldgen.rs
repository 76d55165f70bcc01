//! Deterministic terrain from a seed, written from scratch (no Minecraft code).
//!
//! Every decision is a pure function of `(seed, x, y, z)` through [`crate::rng::hash3`], so
//! chunks can be generated in any order and the same seed always gives the same world.
//!
//! - Noise: 2-D value noise (lattice hashes, smoothstep-interpolated), summed in octaves.
//! - Biomes: two low-frequency fields, "ruggedness" `m` (period ~320 blocks) and
//!   "temperature" `t` (~256). `m > 0.68` is mountains; otherwise `t` picks forest < 0.36 ≤
//!   plains < 0.5 ≤ savanna < 0.64 ≤ desert.
//! - Height: `63 + 24·(fbm − 0.5)` plus a mountain term that ramps in smoothly with `m`, so
//!   biome borders have no cliffs. Sea level is 62 (Minecraft's is 63 with its `y` offset of
//!   one; ours keeps bedrock at `y = 0`). Water fills air up to sea level.
//! - Surface: grass over 3 dirt; sand in deserts and on beaches/sea floor; bare stone on high
//!   mountains and a snow block from y 95.
//! - Ores: single blocks replacing stone, by height band (coal ≤ 80, iron ≤ 64, gold ≤ 32,
//!   diamond ≤ 16) with fixed per-block chances.
//! - Features: oak trees (4–6 log trunk, leaf canopy of radius 2) in forest, plains and savanna,
//!   cacti (1–3) in desert, dandelions and poppies on grass.
//! - Flat: bedrock at 0, dirt 1–2, grass 3 (stand at y = 4), biome plains.

use crate::block::Block;
use crate::rng::{hash3, unit_f64};
use crate::world::{Chunk, CHUNK, HEIGHT};

pub const SEA_LEVEL: i32 = 62;
/// Top solid block of the flat world (players stand at `FLAT_SURFACE + 1`).
pub const FLAT_SURFACE: i32 = 3;
const SNOW_LINE: i32 = 95;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Biome {
    Forest,
    Plains,
    Desert,
    Savanna,
    Mountains,
}

impl Biome {
    pub const ALL: [Biome; 5] = [
        Biome::Forest,
        Biome::Plains,
        Biome::Desert,
        Biome::Savanna,
        Biome::Mountains,
    ];
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GenKind {
    /// Noise terrain with biomes, trees and ores.
    Default,
    /// Superflat: bedrock, dirt, dirt, grass.
    Flat,
}

/// A world generator: a seed and a kind. Cheap to copy; holds no state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WorldGen {
    pub seed: u64,
    pub kind: GenKind,
}

// Salts that decorrelate the noise fields drawn from one seed.
const S_HEIGHT: u64 = 0x4845_4947_4854;
const S_RUGGED: u64 = 0x5255_4747_4544;
const S_TEMP: u64 = 0x5445_4d50;
const S_PEAKS: u64 = 0x5045_414b;
const S_ORE: u64 = 0x004f_5245;
const S_TREE: u64 = 0x5452_4545;
const S_PLANT: u64 = 0x0050_4c41_4e54;

fn smooth(t: f64) -> f64 {
    t * t * (3.0 - 2.0 * t)
}

fn smoothstep(a: f64, b: f64, x: f64) -> f64 {
    smooth(((x - a) / (b - a)).clamp(0.0, 1.0))
}

/// Value noise in `[0, 1)` with unit lattice spacing.
pub fn value_noise(seed: u64, x: f64, z: f64) -> f64 {
    let (x0, z0) = (x.floor(), z.floor());
    let (ix, iz) = (x0 as i64, z0 as i64);
    let (fx, fz) = (smooth(x - x0), smooth(z - z0));
    let v = |dx: i64, dz: i64| unit_f64(hash3(seed, ix + dx, 0, iz + dz));
    let a = v(0, 0) + (v(1, 0) - v(0, 0)) * fx;
    let b = v(0, 1) + (v(1, 1) - v(0, 1)) * fx;
    a + (b - a) * fz
}

/// Octave sum of value noise, normalised back to `[0, 1)`.
pub fn fbm(seed: u64, x: f64, z: f64, octaves: u32) -> f64 {
    let (mut sum, mut amp, mut norm, mut f) = (0.0, 1.0, 0.0, 1.0);
    for o in 0..octaves {
        sum += amp * value_noise(seed.wrapping_add(o as u64), x * f, z * f);
        norm += amp;
        amp *= 0.5;
        f *= 2.0;
    }
    sum / norm
}

/// Height and surface of one column, before features.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Column {
    pub height: i32,
    pub biome: Biome,
    pub top: Block,
}

impl WorldGen {
    pub fn new(seed: u64) -> Self {
        WorldGen {
            seed,
            kind: GenKind::Default,
        }
    }
    pub fn flat() -> Self {
        WorldGen {
            seed: 0,
            kind: GenKind::Flat,
        }
    }

    fn fields(&self, x: i32, z: i32) -> (f64, f64) {
        let (fx, fz) = (x as f64, z as f64);
        let m = value_noise(self.seed ^ S_RUGGED, fx / 320.0, fz / 320.0);
        let t = value_noise(self.seed ^ S_TEMP, fx / 256.0, fz / 256.0);
        (m, t)
    }

    pub fn biome_at(&self, x: i32, z: i32) -> Biome {
        if self.kind == GenKind::Flat {
            return Biome::Plains;
        }
        let (m, t) = self.fields(x, z);
        if m > 0.68 {
            Biome::Mountains
        } else if t < 0.36 {
            Biome::Forest
        } else if t < 0.5 {
            Biome::Plains
        } else if t < 0.64 {
            Biome::Savanna
        } else {
            Biome::Desert
        }
    }

    /// Terrain height and top block of a column.
    pub fn column(&self, x: i32, z: i32) -> Column {
        if self.kind == GenKind::Flat {
            return Column {
                height: FLAT_SURFACE,
                biome: Biome::Plains,
                top: Block::Grass,
            };
        }
        let (fx, fz) = (x as f64, z as f64);
        let (m, _) = self.fields(x, z);
        let biome = self.biome_at(x, z);
        let base = fbm(self.seed ^ S_HEIGHT, fx / 96.0, fz / 96.0, 4);
        let peaks = fbm(self.seed ^ S_PEAKS, fx / 48.0, fz / 48.0, 3);
        let rugged = smoothstep(0.6, 0.78, m);
        let h = 63.0 + 24.0 * (base - 0.5) + rugged * (12.0 + 40.0 * peaks);
        let height = (h as i32).clamp(4, HEIGHT - 20);
        let top = if height <= SEA_LEVEL + 1 || biome == Biome::Desert {
            Block::Sand
        } else if biome == Biome::Mountains && height >= SNOW_LINE {
            Block::Snow
        } else if biome == Biome::Mountains && height > 80 {
            Block::Stone
        } else {
            Block::Grass
        };
        Column { height, biome, top }
    }

    /// Generates one chunk. Pure: same inputs, same bytes.
    pub fn generate_chunk(&self, cx: i32, cz: i32) -> Chunk {
        let mut c = Chunk::empty();
        let (x0, z0) = (cx * CHUNK, cz * CHUNK);
        if self.kind == GenKind::Flat {
            for lz in 0..CHUNK {
                for lx in 0..CHUNK {
                    for (y, b) in [Block::Bedrock, Block::Dirt, Block::Dirt, Block::Grass]
                        .into_iter()
                        .enumerate()
                    {
                        c.set(lx, y as i32, lz, b);
                    }
                }
            }
            return c;
        }
        // Columns of this chunk plus a 2-block margin: trees rooted there can reach in with
        // their canopy (radius 2). Computed once; the noise is most of the cost.
        const M: i32 = 2;
        const W: i32 = CHUNK + 2 * M;
        let cols: Vec<Column> = (0..W * W)
            .map(|i| self.column(x0 - M + i % W, z0 - M + i / W))
            .collect();
        let col = |x: i32, z: i32| cols[((z - z0 + M) * W + (x - x0 + M)) as usize];
        for lz in 0..CHUNK {
            for lx in 0..CHUNK {
                self.fill_column(&mut c, col(x0 + lx, z0 + lz), x0 + lx, z0 + lz, lx, lz);
            }
        }
        for z in z0 - M..z0 + CHUNK + M {
            for x in x0 - M..x0 + CHUNK + M {
                let cl = col(x, z);
                if let Some(trunk) = self.tree_at(cl, x, z) {
                    self.place_tree(&mut c, x0, z0, x, z, cl.height, trunk);
                }
            }
        }
        for lz in 0..CHUNK {
            for lx in 0..CHUNK {
                self.place_plant(&mut c, col(x0 + lx, z0 + lz), x0 + lx, z0 + lz, lx, lz);
            }
        }
        c
    }

    #[allow(clippy::too_many_arguments)]
    fn fill_column(&self, c: &mut Chunk, col: Column, x: i32, z: i32, lx: i32, lz: i32) {
        c.set(lx, 0, lz, Block::Bedrock);
        let h = col.height;
        let filler = match col.top {
            Block::Sand => Block::Sand,
            Block::Stone | Block::Snow => Block::Stone,
            _ => Block::Dirt,
        };
        for y in 1..=h {
            let b = if y == h {
                col.top
            } else if y >= h - 3 {
                filler
            } else {
                self.ore(x, y, z)
            };
            c.set(lx, y, lz, b);
        }
        for y in h + 1..=SEA_LEVEL {
            c.set(lx, y, lz, Block::Water);
        }
    }

    fn ore(&self, x: i32, y: i32, z: i32) -> Block {
        let u = unit_f64(hash3(self.seed ^ S_ORE, x as i64, y as i64, z as i64));
        if y <= 16 && u < 0.0015 {
            Block::DiamondOre
        } else if y <= 32 && u < 0.004 {
            Block::GoldOre
        } else if y <= 64 && u < 0.010 {
            Block::IronOre
        } else if y <= 80 && u < 0.020 {
            Block::CoalOre
        } else {
            Block::Stone
        }
    }

    /// The trunk height of a tree rooted at column `(x, z)`, if one grows there.
    fn tree_at(&self, col: Column, x: i32, z: i32) -> Option<i32> {
        let h = hash3(self.seed ^ S_TREE, x as i64, 0, z as i64);
        let density = match col.biome {
            Biome::Forest => 0.05,
            Biome::Plains => 0.004,
            Biome::Savanna => 0.008,
            _ => 0.0,
        };
        let fits = col.top == Block::Grass && col.height + 9 < HEIGHT;
        (fits && unit_f64(h) < density).then(|| 4 + (h % 3) as i32)
    }

    #[allow(clippy::too_many_arguments)]
    fn place_tree(&self, c: &mut Chunk, x0: i32, z0: i32, x: i32, z: i32, ground: i32, trunk: i32) {
        let top = ground + trunk;
        let mut put = |bx: i32, y: i32, bz: i32, b: Block| {
            let (lx, lz) = (bx - x0, bz - z0);
            if (0..CHUNK).contains(&lx) && (0..CHUNK).contains(&lz) && (0..HEIGHT).contains(&y) {
                let cur = c.get(lx, y, lz);
                if cur == Block::Air || (b == Block::Log && cur == Block::Leaves) {
                    c.set(lx, y, lz, b);
                }
            }
        };
        for y in top - 2..=top + 1 {
            let r: i32 = if y >= top { 1 } else { 2 };
            for dz in -r..=r {
                for dx in -r..=r {
                    // Trim the canopy corners, and the top layer to a plus.
                    let corner = dx.abs() == r && dz.abs() == r;
                    if corner && (r == 2 || y == top + 1) {
                        continue;
                    }
                    put(x + dx, y, z + dz, Block::Leaves);
                }
            }
        }
        for y in ground + 1..=top {
            put(x, y, z, Block::Log);
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn place_plant(&self, c: &mut Chunk, col: Column, x: i32, z: i32, lx: i32, lz: i32) {
        let y = col.height + 1;
        if y + 3 >= HEIGHT || c.get(lx, y, lz) != Block::Air {
            return;
        }
        let h = hash3(self.seed ^ S_PLANT, x as i64, 0, z as i64);
        let u = unit_f64(h);
        match (col.biome, col.top) {
            (Biome::Desert, Block::Sand) if u < 0.006 => {
                for dy in 0..1 + (h >> 3) as i32 % 3 {
                    c.set(lx, y + dy, lz, Block::Cactus);
                }
            }
            (b, Block::Grass) => {
                let p = match b {
                    Biome::Plains => 0.03,
                    Biome::Forest => 0.015,
                    Biome::Savanna => 0.005,
                    _ => 0.002,
                };
                if u < p {
                    let f = if h & 8 == 0 {
                        Block::Dandelion
                    } else {
                        Block::Poppy
                    };
                    c.set(lx, y, lz, f);
                }
            }
            _ => {}
        }
    }
}
