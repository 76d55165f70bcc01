/// Deterministic pseudo-random bytes (xorshift) for frame `t`, so that every model and
/// precision a timing compares sees the same frames (`edge_step`, `examples/step_ab.rs`).
pub fn frame(len: usize, t: u64) -> Vec<u8> {
    let mut x = 0x9E37_79B9_7F4A_7C15u64 ^ (t + 1).wrapping_mul(0xD1B5_4A32_D192_ED03);
    (0..len)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 24) as u8
        })
        .collect()
}
