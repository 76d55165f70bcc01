//! Chunked voxel storage: 16×16 columns of [`HEIGHT`] blocks, one flat `Vec<u8>` per chunk,
//! generated lazily from the seed the first time any block in it is touched.
//!
//! Coordinates are Minecraft's: `x` east, `y` up, `z` south, block `(x, y, z)` fills
//! `[x, x+1) × [y, y+1) × [z, z+1)`. Below `y = 0` reads as bedrock and at or above `HEIGHT`
//! as air, so nothing falls out of the world.

use crate::block::Block;
use crate::worldgen::{Biome, WorldGen};
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::sync::atomic::{AtomicU64, Ordering};

/// Chunk keys are two small integers; SipHash is needless overhead on the per-block path.
#[derive(Default, Clone, Copy)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        crate::rng::splitmix64(self.0)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = self.0.rotate_left(8) ^ b as u64;
        }
    }
    fn write_i32(&mut self, i: i32) {
        self.0 = self.0.rotate_left(32) ^ i as u32 as u64;
    }
}

type ChunkMap = HashMap<(i32, i32), Chunk, BuildHasherDefault<KeyHasher>>;
type StampMap = HashMap<(i32, i32), u64, BuildHasherDefault<KeyHasher>>;
type EdgeMap = HashMap<(i32, i32), [u64; 4], BuildHasherDefault<KeyHasher>>;

/// Edit stamps are unique across every world in the process, so a cache keyed by
/// `(chunk, stamp)` (the renderer's meshes) can never confuse two worlds' edits; the stamps
/// only ever compare for equality, so they do not make any output depend on thread timing.
static NEXT_STAMP: AtomicU64 = AtomicU64::new(1);

pub const CHUNK: i32 = 16;
pub const HEIGHT: i32 = 128;
const CHUNK_VOLUME: usize = (CHUNK * CHUNK * HEIGHT) as usize;

/// One 16×16×HEIGHT chunk, indexed `(y * 16 + z) * 16 + x` with local coordinates.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Chunk {
    pub blocks: Vec<u8>,
}

impl Chunk {
    pub fn empty() -> Self {
        Chunk {
            blocks: vec![Block::Air as u8; CHUNK_VOLUME],
        }
    }
    #[inline]
    pub fn index(lx: i32, y: i32, lz: i32) -> usize {
        ((y * CHUNK + lz) * CHUNK + lx) as usize
    }
    #[inline]
    pub fn get(&self, lx: i32, y: i32, lz: i32) -> Block {
        Block::from_u8(self.blocks[Self::index(lx, y, lz)])
    }
    #[inline]
    pub fn set(&mut self, lx: i32, y: i32, lz: i32, b: Block) {
        self.blocks[Self::index(lx, y, lz)] = b as u8;
    }
}

/// The voxel world: generator plus the chunks generated (and possibly edited) so far.
#[derive(Clone, Debug)]
pub struct World {
    gen: WorldGen,
    chunks: ChunkMap,
    /// Stamp of the last edit per chunk; chunks never edited are absent (stamp 0) and hold
    /// exactly what the generator makes.
    stamps: StampMap,
    /// Stamp of the last edit within [`EDGE`] columns of each side (−x, +x, −z, +z): what a
    /// neighbour's mesh reads of this chunk.
    edge_stamps: EdgeMap,
}

/// How many columns in from a side a neighbour's mesh looks (face culling and the sky
/// light's two-column border, see the renderer).
pub const EDGE: i32 = 2;

#[inline]
fn split(x: i32, z: i32) -> ((i32, i32), i32, i32) {
    (
        (x.div_euclid(CHUNK), z.div_euclid(CHUNK)),
        x.rem_euclid(CHUNK),
        z.rem_euclid(CHUNK),
    )
}

impl World {
    pub fn new(gen: WorldGen) -> Self {
        World {
            gen,
            chunks: ChunkMap::default(),
            stamps: StampMap::default(),
            edge_stamps: EdgeMap::default(),
        }
    }

    pub fn generator(&self) -> &WorldGen {
        &self.gen
    }

    fn chunk_mut(&mut self, key: (i32, i32)) -> &mut Chunk {
        let gen = &self.gen;
        self.chunks
            .entry(key)
            .or_insert_with(|| gen.generate_chunk(key.0, key.1))
    }

    /// The chunk at chunk coordinates `(cx, cz)`, generating it if needed.
    pub fn chunk(&mut self, cx: i32, cz: i32) -> &Chunk {
        self.chunk_mut((cx, cz))
    }

    /// The block at a world position, generating its chunk if needed.
    #[inline]
    pub fn get(&mut self, x: i32, y: i32, z: i32) -> Block {
        if y < 0 {
            return Block::Bedrock;
        }
        if y >= HEIGHT {
            return Block::Air;
        }
        let (key, lx, lz) = split(x, z);
        self.chunk_mut(key).get(lx, y, lz)
    }

    /// The block if its chunk already exists (no generation, `&self`).
    pub fn get_loaded(&self, x: i32, y: i32, z: i32) -> Option<Block> {
        if !(0..HEIGHT).contains(&y) {
            return Some(if y < 0 { Block::Bedrock } else { Block::Air });
        }
        let (key, lx, lz) = split(x, z);
        self.chunks.get(&key).map(|c| c.get(lx, y, lz))
    }

    /// The chunk at chunk coordinates `(cx, cz)` if it is generated (`&self`, no generation).
    pub fn loaded_chunk(&self, cx: i32, cz: i32) -> Option<&Chunk> {
        self.chunks.get(&(cx, cz))
    }

    /// Changes whenever a block of the chunk is set; 0 while the chunk is as generated.
    pub fn chunk_stamp(&self, cx: i32, cz: i32) -> u64 {
        self.stamps.get(&(cx, cz)).copied().unwrap_or(0)
    }

    /// The stamp of the last edit within [`EDGE`] columns of side `side` of the chunk (0 −x,
    /// 1 +x, 2 −z, 3 +z); 0 if there was none. An edit in the middle of a chunk leaves its
    /// neighbours' meshes valid.
    pub fn edge_stamp(&self, cx: i32, cz: i32, side: usize) -> u64 {
        self.edge_stamps.get(&(cx, cz)).map_or(0, |e| e[side])
    }

    /// Sets a block (`/setblock`); writes outside `0..HEIGHT` are ignored and return false.
    pub fn set(&mut self, x: i32, y: i32, z: i32, b: Block) -> bool {
        if !(0..HEIGHT).contains(&y) {
            return false;
        }
        let (key, lx, lz) = split(x, z);
        self.chunk_mut(key).set(lx, y, lz, b);
        let stamp = NEXT_STAMP.fetch_add(1, Ordering::Relaxed);
        self.stamps.insert(key, stamp);
        let sides = [lx < EDGE, lx >= CHUNK - EDGE, lz < EDGE, lz >= CHUNK - EDGE];
        if sides.iter().any(|&s| s) {
            let e = self.edge_stamps.entry(key).or_insert([0; 4]);
            for (e, on) in e.iter_mut().zip(sides) {
                if on {
                    *e = stamp;
                }
            }
        }
        true
    }

    /// The biome of a column (a pure function of the seed).
    pub fn biome_at(&self, x: i32, z: i32) -> Biome {
        self.gen.biome_at(x, z)
    }

    /// The y of the highest non-air block in a column, or -1 if the column is empty.
    pub fn top_y(&mut self, x: i32, z: i32) -> i32 {
        let (key, lx, lz) = split(x, z);
        let c = self.chunk_mut(key);
        (0..HEIGHT)
            .rev()
            .find(|&y| c.get(lx, y, lz) != Block::Air)
            .unwrap_or(-1)
    }

    /// Number of generated chunks.
    pub fn loaded_chunks(&self) -> usize {
        self.chunks.len()
    }

    /// FNV-1a over the generated chunks in key order: equal worlds hash equal.
    pub fn content_hash(&self) -> u64 {
        let mut keys: Vec<_> = self.chunks.keys().copied().collect();
        keys.sort_unstable();
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |b: u8| {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        };
        for k in keys {
            for b in k.0.to_le_bytes().into_iter().chain(k.1.to_le_bytes()) {
                eat(b);
            }
            for &b in &self.chunks[&k].blocks {
                eat(b);
            }
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_coordinates_map_to_the_right_chunk() {
        let mut w = World::new(WorldGen::flat());
        w.set(-1, 10, -17, Block::Chest);
        assert_eq!(w.get(-1, 10, -17), Block::Chest);
        assert_eq!(w.get(15, 10, -17), Block::Air);
        assert_eq!(w.get_loaded(-1, 10, -17), Some(Block::Chest));
        assert_eq!(w.get(0, -1, 0), Block::Bedrock);
        assert_eq!(w.get(0, HEIGHT, 0), Block::Air);
        assert!(!w.set(0, HEIGHT, 0, Block::Stone));
    }
}
