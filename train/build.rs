//! Puts libtorch's `lib/` on the rpath of this crate's tests, examples and binaries, so they
//! start without `LD_LIBRARY_PATH`. Neither dependency does it for us: torch-sys's rpath flag
//! only reaches its own C++ shim, and tch's `rustc-link-arg` only applies to tch's targets.
//! A crate that links `train` into its own binaries needs the same two lines.

use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    let Some(libtorch) = std::env::var_os("LIBTORCH") else {
        println!(
            "cargo:warning=LIBTORCH is not set (see .cargo/config.toml, scripts/setup.sh); \
             binaries will need LD_LIBRARY_PATH"
        );
        return;
    };
    // `.cargo/config.toml` already gives an absolute path; canonicalize covers a user override.
    let lib = PathBuf::from(libtorch).join("lib");
    let lib = std::fs::canonicalize(&lib).unwrap_or(lib);
    println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
}
