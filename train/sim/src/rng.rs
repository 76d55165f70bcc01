//! Seeded PRNGs: SplitMix64 (seeding, stateless hashing) and xoshiro256** (streams).
//!
//! Both come from the workspace's `rocket-rng` crate; this module adds the lattice hash of
//! world generation and the simulator's seeding.

pub use rocket_rng::{splitmix64, unit_f64, Xoshiro256StarStar};

/// Hash of a seed and an integer lattice point; used by world generation so that every block
/// decision is a pure function of `(seed, x, y, z)` and chunks can be generated in any order.
#[inline]
pub fn hash3(seed: u64, x: i64, y: i64, z: i64) -> u64 {
    let mut h = splitmix64(seed ^ (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    h = splitmix64(h ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F));
    splitmix64(h ^ (z as u64).wrapping_mul(0x1656_67B1_9E37_79F9))
}

/// The simulator's stream: xoshiro256** seeded from SplitMix64 at state `seed + γ`. The
/// extra increment is how the simulator has always seeded. Worlds, mobs and every synthesized
/// task depend on these exact streams, so it stays. The generator itself is the workspace's one
/// ([`rocket_rng`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng(Xoshiro256StarStar);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(Xoshiro256StarStar::new(
            seed.wrapping_add(rocket_rng::GOLDEN_GAMMA),
        ))
    }
}

impl std::ops::Deref for Rng {
    type Target = Xoshiro256StarStar;
    fn deref(&self) -> &Xoshiro256StarStar {
        &self.0
    }
}

impl std::ops::DerefMut for Rng {
    fn deref_mut(&mut self) -> &mut Xoshiro256StarStar {
        &mut self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_different_seed_different() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let mut c = Rng::new(8);
        let xs: Vec<u64> = (0..8).map(|_| a.next_u64()).collect();
        let ys: Vec<u64> = (0..8).map(|_| b.next_u64()).collect();
        let zs: Vec<u64> = (0..8).map(|_| c.next_u64()).collect();
        assert_eq!(xs, ys);
        assert_ne!(xs, zs);
    }

    /// The simulator's streams are what they were before the generator moved to `rocket-rng`
    /// (values from a Python port of the old code): worlds and tasks do not change.
    #[test]
    fn the_simulator_stream_is_unchanged() {
        let mut r = Rng::new(7);
        assert_eq!(
            [r.next_u64(), r.next_u64(), r.next_u64()],
            [
                7_037_807_252_756_049_728,
                8_667_442_646_713_842_179,
                17_084_296_628_402_055_848
            ]
        );
        let mut r = Rng::new(42);
        assert_eq!(
            [r.next_u64(), r.next_u64()],
            [13_696_896_915_399_030_466, 12_641_092_763_546_669_283]
        );
    }

    #[test]
    fn unit_and_below_stay_in_range() {
        let mut r = Rng::new(1);
        for _ in 0..10_000 {
            let f = r.next_f64();
            assert!((0.0..1.0).contains(&f));
            assert!(r.below(5) < 5);
        }
    }
}
