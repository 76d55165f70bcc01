//! The deterministic synthetic weight rule `r2fix-v1` of `shared/fixtures` (README §4): every
//! tensor of the state dict is rebuilt from its key and flat index alone, so parity tests and
//! the "until a trained policy exists" demo need no download.

/// FNV-1a-64 over the UTF-8 bytes of `key`.
pub fn seed(key: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in key.bytes() {
        h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

pub use rocket_rng::splitmix64;

/// `u(key, i)` in [-1, 1), from the seed of the key.
pub fn uniform(seed: u64, i: u64) -> f64 {
    let z = splitmix64(seed.wrapping_add(i.wrapping_mul(rocket_rng::GOLDEN_GAMMA)));
    2.0 * rocket_rng::unit_f64(z) - 1.0
}

/// The rule class of a key (README §4, first match wins).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    Const(f64),
    /// `scale · u`
    Scaled(f64),
    /// `1 + 0.1 · u` (LayerNorm gains)
    NormWeight,
}

/// Classify `key` (without any `mine_policy.` prefix) of the given shape.
pub fn rule(key: &str, shape: &[usize]) -> Rule {
    match key {
        "value_head.normalizer.running_mean" => return Rule::Const(0.125),
        "value_head.normalizer.running_mean_sq" => return Rule::Const(1.03125),
        "value_head.normalizer.debiasing_term" => return Rule::Const(0.5),
        _ => {}
    }
    let last = key.rsplit('.').next().unwrap_or(key);
    let special = matches!(
        last,
        "cls_token" | "pos_embed" | "view_cls_tokens" | "dropout_embedding" | "b_nd"
    ) || key.ends_with("interaction.weight")
        || key.contains(".binary_layers.");
    if special {
        return Rule::Scaled(0.5);
    }
    if shape.len() == 1 && key.ends_with(".weight") {
        return Rule::NormWeight;
    }
    if shape.len() <= 1 {
        return Rule::Scaled(0.1);
    }
    let fan_in: usize = shape[1..].iter().product();
    Rule::Scaled(1.0 / (fan_in as f64).sqrt())
}

/// All values of the tensor `key` with `shape`, row-major.
pub fn tensor(key: &str, shape: &[usize]) -> Vec<f32> {
    let n: usize = shape.iter().product();
    let s = seed(key);
    match rule(key, shape) {
        Rule::Const(c) => vec![c as f32; n],
        Rule::Scaled(scale) => (0..n as u64)
            .map(|i| (scale * uniform(s, i)) as f32)
            .collect(),
        Rule::NormWeight => (0..n as u64)
            .map(|i| (1.0 + 0.1 * uniform(s, i)) as f32)
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sanity_anchors() {
        assert_eq!(seed(""), 0xcbf29ce484222325);
        assert_eq!(seed("a"), 0xaf63dc4c8601ec8c);
        assert_eq!(splitmix64(0), 0xe220a8397b1dcdaf);
    }

    #[test]
    fn worked_examples_from_the_fixture_readme() {
        // Expected values as printed in the README (9 significant digits).
        let cases: [(&str, &[usize], u64, u64, f64); 5] = [
            (
                "recurrent.blocks.0.r.orc_block.q_layer.weight",
                &[1024, 1024],
                12345,
                0xbdbefcbcf9126156,
                0.00483503193,
            ),
            (
                "final_ln.weight",
                &[1024],
                7,
                0xfcc851a1b8c62968,
                1.02660525,
            ),
            (
                "recurrent.blocks.0.r.orc_block.b_nd",
                &[10, 1408],
                0,
                0xa890ee5b17f7195e,
                -0.260250092,
            ),
            (
                "view_backbone.model.blocks.0.attn.qkv.bias",
                &[2304],
                100,
                0x65fdd42713434e5f,
                0.0757821351,
            ),
            (
                "view_backbone.model.patch_embed.proj.weight",
                &[768, 3, 16, 16],
                1000,
                0xdc9965542c3818b8,
                0.0240774006,
            ),
        ];
        for (key, shape, i, s, want) in cases {
            assert_eq!(seed(key), s, "{key}");
            let t = tensor(key, shape);
            assert!(
                (t[i as usize] as f64 - want).abs() <= 1e-9 + 1e-7 * want.abs(),
                "{key}[{i}] = {} want {want}",
                t[i as usize]
            );
        }
        assert_eq!(
            tensor("value_head.normalizer.debiasing_term", &[]),
            vec![0.5]
        );
    }
}
