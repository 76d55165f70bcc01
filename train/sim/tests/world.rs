//! World generation and commands on generated terrain.
use std::collections::{BTreeMap, BTreeSet};
use voxel_sim::rng::Rng;
use voxel_sim::{Biome, Block, World, WorldGen};

#[test]
fn same_seed_same_blocks_different_seed_different() {
    for (cx, cz) in [(0, 0), (3, -2), (-7, 11)] {
        let a = WorldGen::new(1).generate_chunk(cx, cz);
        let b = WorldGen::new(1).generate_chunk(cx, cz);
        let c = WorldGen::new(2).generate_chunk(cx, cz);
        assert_eq!(a, b);
        assert_ne!(a, c);
    }
}

#[test]
fn generation_order_does_not_matter() {
    let mut fwd = World::new(WorldGen::new(9));
    let mut rev = World::new(WorldGen::new(9));
    let keys: Vec<(i32, i32)> = (-3..3).flat_map(|x| (-3..3).map(move |z| (x, z))).collect();
    for &(x, z) in &keys {
        fwd.get(x * 16, 0, z * 16);
    }
    for &(x, z) in keys.iter().rev() {
        rev.get(x * 16, 0, z * 16);
    }
    assert_eq!(fwd.content_hash(), rev.content_hash());
}

#[test]
fn all_five_biomes_occur_over_a_large_area() {
    let g = WorldGen::new(1234);
    let mut counts: BTreeMap<Biome, usize> = BTreeMap::new();
    for z in (-2048..2048).step_by(32) {
        for x in (-2048..2048).step_by(32) {
            *counts.entry(g.biome_at(x, z)).or_default() += 1;
        }
    }
    for b in Biome::ALL {
        assert!(
            counts.get(&b).copied().unwrap_or(0) > 50,
            "{b:?} missing: {counts:?}"
        );
    }
}

#[test]
fn terrain_has_bedrock_water_trees_cacti_flowers_and_ores() {
    let mut w = World::new(WorldGen::new(77));
    let mut seen: BTreeSet<Block> = BTreeSet::new();
    for cz in -12..12 {
        for cx in -12..12 {
            // Sample columns of each chunk; bedrock must be at y = 0 everywhere.
            for (lx, lz) in [(0, 0), (5, 9), (11, 3), (15, 15)] {
                let (x, z) = (cx * 16 + lx, cz * 16 + lz);
                assert_eq!(w.get(x, 0, z), Block::Bedrock);
            }
            let mut present = [false; 256];
            for &b in &w.chunk(cx, cz).blocks {
                present[b as usize] = true;
            }
            seen.extend(
                (0..=255u8)
                    .filter(|&b| present[b as usize])
                    .map(Block::from_u8),
            );
        }
    }
    for b in [
        Block::Stone,
        Block::Dirt,
        Block::Grass,
        Block::Sand,
        Block::Water,
        Block::Log,
        Block::Leaves,
        Block::CoalOre,
        Block::IronOre,
        Block::GoldOre,
        Block::DiamondOre,
        Block::Dandelion,
        Block::Poppy,
        Block::Cactus,
    ] {
        assert!(seen.contains(&b), "{b:?} never generated; saw {seen:?}");
    }
}

#[test]
fn trees_grow_on_grass_and_cacti_on_sand() {
    let mut w = World::new(WorldGen::new(5));
    let mut logs = 0;
    for x in -160..160 {
        for z in -160..160 {
            let top = w.top_y(x, z);
            for y in (1..=top).rev() {
                let b = w.get(x, y, z);
                let below = w.get(x, y - 1, z);
                if b == Block::Log && below != Block::Log {
                    assert_eq!(below, Block::Grass, "log root at {x},{y},{z}");
                    logs += 1;
                }
                if b == Block::Cactus && below != Block::Cactus {
                    assert_eq!(below, Block::Sand, "cactus root at {x},{y},{z}");
                }
            }
        }
    }
    // Cacti may be absent from this window; the terrain test checks that they occur.
    assert!(logs > 0);
}

#[test]
fn spreadplayers_gives_fifty_safe_spots_within_the_distance() {
    let mut w = World::new(WorldGen::new(42));
    let mut rng = Rng::new(3);
    let (cx, cz, d) = (100.0, -50.0, 200.0);
    for _ in 0..50 {
        let p = w
            .spreadplayers(cx, cz, d, &mut rng)
            .expect("no safe spot found");
        assert!((p[0] - cx).abs() <= d && (p[2] - cz).abs() <= d, "{p:?}");
        let (x, y, z) = (p[0].floor() as i32, p[1] as i32, p[2].floor() as i32);
        assert_eq!(p[1], y as f64);
        let ground = w.get(x, y - 1, z);
        assert!(
            ground.is_solid() && !ground.is_liquid(),
            "{ground:?} at {p:?}"
        );
        assert_eq!(w.get(x, y, z), Block::Air);
        assert_eq!(w.get(x, y + 1, z), Block::Air);
        // Dry: the spot is the column's top, so no water sits above it.
        assert_eq!(w.top_y(x, z), y - 1);
    }
}

#[test]
fn spreadplayers_refuses_an_ocean() {
    let mut w = World::new(WorldGen::flat());
    w.fill([-8, 4, -8], [8, 4, 8], Block::Water);
    let mut rng = Rng::new(1);
    assert_eq!(w.spreadplayers(0.0, 0.0, 8.0, &mut rng), None);
}

#[test]
fn fill_and_blocks_in_box() {
    let mut w = World::new(WorldGen::flat());
    assert_eq!(w.fill([2, 10, 2], [0, 11, 1], Block::Planks), 12);
    let (blocks, dims) = w.blocks_in_box([0, 9, 1], [2, 11, 2]);
    assert_eq!(dims, [3, 3, 2]);
    let planks = blocks.iter().filter(|&&b| b == Block::Planks).count();
    assert_eq!(planks, 12);
    assert!(blocks[..6].iter().all(|&b| b == Block::Air)); // the y = 9 layer
}
