//! Seeded PRNGs, written out once for the whole workspace (the simulator, task synthesis, the
//! exporter's synthetic weights, the runtime's sampler and the fault-injecting transport):
//!
//! * [`splitmix64`]: one SplitMix64 output as a pure function of its state, for seeding and for
//!   stateless hashing. [`SplitMix64`] is the same thing as a stream.
//! * [`Xoshiro256StarStar`]: the stream generator, seeded from four SplitMix64 outputs as its
//!   authors recommend.
//!
//! References: Steele, Lea, Flood, "Fast splittable pseudorandom number generators" (2014);
//! Blackman & Vigna, "Scrambled linear pseudorandom number generators" (2018),
//! <https://prng.di.unimi.it/>. No dependencies, no `rand`; every stream is a pure function of
//! its seed on every platform.

#![no_std]

/// SplitMix64's increment (the golden-ratio gamma).
pub const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// One SplitMix64 output for state `x`: the increment is applied inside, so
/// `splitmix64(x)` is the output after a stream at state `x` steps once.
#[inline]
pub const fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(GOLDEN_GAMMA);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The top 53 bits of `h` as a float in `[0, 1)`.
#[inline]
pub fn unit_f64(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// SplitMix64 as a stream.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let out = splitmix64(self.0);
        self.0 = self.0.wrapping_add(GOLDEN_GAMMA);
        out
    }

    /// Uniform in `[0, 1)`.
    pub fn next_f64(&mut self) -> f64 {
        unit_f64(self.next_u64())
    }
}

/// xoshiro256** (Blackman & Vigna).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Xoshiro256StarStar {
    s: [u64; 4],
}

impl Xoshiro256StarStar {
    /// Seeded with the first four outputs of a SplitMix64 stream at state `seed`. SplitMix64
    /// never yields four zeros in a row, so the state is never all zero.
    pub fn new(seed: u64) -> Self {
        let mut sm = SplitMix64(seed);
        Self {
            s: [sm.next_u64(), sm.next_u64(), sm.next_u64(), sm.next_u64()],
        }
    }

    /// The generator's state, to save a stream and resume it exactly ([`Self::from_state`]).
    pub fn state(&self) -> [u64; 4] {
        self.s
    }

    /// A generator at a saved state; `None` for the all-zero state, which xoshiro cannot
    /// leave.
    pub fn from_state(s: [u64; 4]) -> Option<Self> {
        (s != [0; 4]).then_some(Self { s })
    }

    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in `[0, 1)`.
    pub fn next_f64(&mut self) -> f64 {
        unit_f64(self.next_u64())
    }

    /// Uniform in the open interval `(0, 1)`: 53 random bits offset by half a step, so
    /// `ln(u)` and `ln(-ln(u))` are always finite.
    pub fn next_open01(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)`.
    pub fn range_f64(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }

    /// Uniform integer in `[0, n)`; `n` must be positive. Multiply-shift: the bias is below
    /// `n / 2^64`.
    pub fn below(&mut self, n: u64) -> u64 {
        ((self.next_u64() as u128 * n as u128) >> 64) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_known_answers() {
        // Vigna's splitmix64.c, seed 1234567.
        let mut s = SplitMix64(1_234_567);
        assert_eq!(s.next_u64(), 6_457_827_717_110_365_317);
        assert_eq!(s.next_u64(), 3_203_168_211_198_807_973);
        assert_eq!(s.next_u64(), 9_817_491_932_198_370_423);
        assert_eq!(splitmix64(0), 0xe220_a839_7b1d_cdaf);
    }

    #[test]
    fn xoshiro_known_answers() {
        // Seeded from SplitMix64(0), cross-checked with a Python port of the reference C.
        let mut r = Xoshiro256StarStar::new(0);
        assert_eq!(r.next_u64(), 11_091_344_671_253_066_420);
        assert_eq!(r.next_u64(), 13_793_997_310_169_335_082);
        assert_eq!(r.next_u64(), 1_900_383_378_846_508_768);
    }

    #[test]
    fn draws_stay_in_range_and_streams_follow_their_seed() {
        let mut r = Xoshiro256StarStar::new(1);
        for _ in 0..10_000 {
            let u = r.next_open01();
            assert!(u > 0.0 && u < 1.0);
            assert!((0.0..1.0).contains(&r.next_f64()));
            assert!(r.below(5) < 5);
            let x = r.range_f64(-2.0, 3.0);
            assert!((-2.0..3.0).contains(&x));
        }
        let a: [u64; 4] = core::array::from_fn(|_| Xoshiro256StarStar::new(7).next_u64());
        assert!(a.iter().all(|&x| x == a[0]));
        assert_ne!(
            Xoshiro256StarStar::new(7).next_u64(),
            Xoshiro256StarStar::new(8).next_u64()
        );
        // A saved state resumes the stream exactly.
        let mut r = Xoshiro256StarStar::new(3);
        r.next_u64();
        let mut resumed = Xoshiro256StarStar::from_state(r.state()).unwrap();
        assert_eq!(r.next_u64(), resumed.next_u64());
        assert!(Xoshiro256StarStar::from_state([0; 4]).is_none());
    }
}
