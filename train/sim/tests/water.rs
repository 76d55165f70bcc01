//! Translucent water: the id is the water surface's, the colour lets the floor show through,
//! more in the shallows than in deep water, and opaque blocks still hide water behind them.

use voxel_sim::block::Block;
use voxel_sim::render::{block_id, Camera, PixelId, Renderer, View};
use voxel_sim::{Env, EnvConfig};

const W: usize = 96;
const H: usize = 96;

/// A pool `depth` blocks deep, 7×7, dug into the flat world around x, z ∈ [-3, 3] with a
/// floor of `floor`; the eye straight above the centre, looking down.
fn pool(depth: i32, floor: Block) -> (Vec<u8>, Vec<u32>, i32) {
    let mut env = Env::new(0, EnvConfig::flat());
    let surface = 10; // top of a stone platform, so a deep pool fits above bedrock
    env.world.fill([-6, 1, -6], [6, surface, 6], Block::Stone);
    env.world
        .fill([-3, surface - depth + 1, -3], [3, surface, 3], Block::Water);
    env.world
        .fill([-3, surface - depth, -3], [3, surface - depth, 3], floor);
    let mut r = Renderer::new(Camera::minerl(W, H));
    let view = View {
        eye: [0.5, surface as f64 + 4.0, 0.5],
        yaw: 0.0,
        pitch: 90.0,
    };
    let (mut rgb, mut ids) = (vec![0u8; 3 * W * H], vec![0u32; W * H]);
    r.render(&env.world, &view, &[], &mut rgb, &mut ids);
    (rgb, ids, surface)
}

fn centre(rgb: &[u8]) -> [f32; 3] {
    let k = 3 * ((H / 2) * W + W / 2);
    [rgb[k] as f32, rgb[k + 1] as f32, rgb[k + 2] as f32]
}

#[test]
fn the_floor_shows_through_shallow_water_and_the_id_is_the_surface() {
    let (gold, ids_gold, surface) = pool(1, Block::GoldOre);
    let (diamond, ids_diamond, _) = pool(1, Block::DiamondBlock);
    let k = (H / 2) * W + W / 2;
    assert_eq!(ids_gold[k], block_id(Block::Water, 0, surface, 0));
    assert_eq!(
        ids_gold, ids_diamond,
        "ids show the water surface either way"
    );
    assert!(matches!(
        PixelId::decode(ids_gold[k]),
        PixelId::Block {
            block: Block::Water,
            ..
        }
    ));
    // Through 1 block of water, a different floor gives a clearly different colour.
    let (a, b) = (centre(&gold), centre(&diamond));
    let diff: f32 = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum();
    assert!(diff > 30.0, "gold floor {a:?} vs diamond floor {b:?}");
    // …and it is tinted blue: bluer than red.
    assert!(a[2] > a[0], "{a:?}");
}

#[test]
fn deep_water_hides_more_of_the_floor_than_shallow_water() {
    let contrast = |depth| {
        let (a, _, _) = pool(depth, Block::GoldOre);
        let (b, _, _) = pool(depth, Block::DiamondBlock);
        let (a, b) = (centre(&a), centre(&b));
        a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum::<f32>()
    };
    let (shallow, deep) = (contrast(1), contrast(6));
    assert!(
        deep < 0.5 * shallow,
        "floor contrast: 1 deep {shallow}, 6 deep {deep}"
    );
}

#[test]
fn a_block_in_front_of_water_hides_it() {
    let mut env = Env::new(0, EnvConfig::flat());
    env.world.fill([-3, 3, 4], [3, 3, 10], Block::Water);
    env.world.set(0, 5, 3, Block::Stone);
    let mut r = Renderer::new(Camera::minerl(W, H));
    let view = View {
        eye: [0.5, 5.5, 0.5],
        yaw: 0.0,
        pitch: 0.0,
    };
    let (mut rgb, mut ids) = (vec![0u8; 3 * W * H], vec![0u32; W * H]);
    r.render(&env.world, &view, &[], &mut rgb, &mut ids);
    let k = (H / 2) * W + W / 2;
    assert_eq!(ids[k], block_id(Block::Stone, 0, 5, 3));
    // Below the stone, looking down onto the water: its id, rendered on top of its floor.
    let water = ids
        .iter()
        .filter(|&&i| {
            matches!(
                PixelId::decode(i),
                PixelId::Block {
                    block: Block::Water,
                    ..
                }
            )
        })
        .count();
    assert!(water > 50, "{water} water pixels");
    // Same frame twice: the water pass leaves no state behind.
    let (mut rgb2, mut ids2) = (vec![0u8; 3 * W * H], vec![0u32; W * H]);
    r.render(&env.world, &view, &[], &mut rgb2, &mut ids2);
    assert_eq!((rgb, ids), (rgb2, ids2));
}
