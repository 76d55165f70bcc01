//! `export`: checkpoint → ONNX graphs + manifest. Needs no libtorch.
//!
//! `export --config rocket2-1x --weights model.safetensors --out models/rocket2-1x [--precision int8]`
//! `--weights r2fix` exports the fixtures' deterministic weights (for tests and the demo).

use anyhow::{Context, Result};
use clap::Parser;
use export::graph::{Precision, Weights};
use export::model_config::ModelConfig;
use export::package::export_policy;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Parser)]
#[command(about = "Export a ROCKET-2 checkpoint to ONNX graphs and a manifest")]
struct Cli {
    /// Preset name (rocket2-1x, rocket2-1.5x, rocket2-window, rocket2-cpu-small) or a TOML file
    #[arg(long)]
    config: String,
    /// safetensors state dict (reference key names, `mine_policy.` prefix allowed), or `r2fix`
    #[arg(long)]
    weights: String,
    /// Output directory (created)
    #[arg(long)]
    out: PathBuf,
    /// Weight precision: f32, f16 (storage) or int8 (dynamic-quantized matrix products)
    #[arg(long, default_value = "f32")]
    precision: Precision,
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    let cfg = ModelConfig::preset_or_file(&cli.config)?;
    let t = Instant::now();
    let (weights, source) = if cli.weights == "r2fix" {
        (
            Weights::r2fix(&cfg),
            "r2fix-v1 (synthetic fixture weights)".to_string(),
        )
    } else {
        let path = PathBuf::from(&cli.weights);
        let w = Weights::from_safetensors(&path)?;
        w.check(&cfg, &path)?;
        (w, path.display().to_string())
    };
    let manifest = export_policy(&cfg, &weights, cli.precision, &cli.out, &source)
        .with_context(|| format!("exporting into {}", cli.out.display()))?;
    for (name, g) in &manifest.graphs {
        println!(
            "{name:<7} {:>12} bytes  sha256 {}  {}",
            g.bytes,
            &g.sha256[..16],
            cli.out.join(&g.file).display()
        );
    }
    println!(
        "exported {} ({:?}) in {:.1} s",
        cfg.name(),
        cli.precision,
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
