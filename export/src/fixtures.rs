//! Where the reference fixtures live: `$ROCKET_FIXTURES`, else the first `shared/fixtures`
//! found walking up from this crate (the checkout sits beside `shared/`).

use std::path::PathBuf;

/// The `shared/fixtures` directory; panics with a clear message when it cannot be found
/// (tests only).
pub fn dir() -> PathBuf {
    if let Some(p) = std::env::var_os("ROCKET_FIXTURES") {
        return p.into();
    }
    let mut dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    loop {
        for cand in [dir.join("shared/fixtures"), dir.join("../shared/fixtures")] {
            if cand.join("README.md").exists() {
                return cand;
            }
        }
        assert!(
            dir.pop(),
            "shared/fixtures not found above {}; set ROCKET_FIXTURES",
            env!("CARGO_MANIFEST_DIR")
        );
    }
}
