//! `export`: checkpoint → ONNX graphs + manifest. Needs no libtorch.
//!
//! `export [--config rocket2-1x] --weights model.safetensors --out models/rocket2-1x [--precision int8]`
//! Without `--config` the architecture is inferred from the weights
//! (`export::model_config::infer_config`; backbones and image size default to ViT-B/16 and
//! ViT-Ti/16 at 224). With it, every disagreement with the weights is listed in one error.
//! `--weights r2fix` exports the fixtures' deterministic weights (for tests and the demo;
//! it needs `--config`).

use anyhow::{bail, Context, Result};
use clap::Parser;
use export::graph::{Precision, Weights};
use export::model_config::{infer_config, inference_base, ModelConfig};
use export::package::export_policy;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Parser)]
#[command(about = "Export a ROCKET-2 checkpoint to ONNX graphs and a manifest")]
struct Cli {
    /// Preset name (rocket2-1x, rocket2-1.5x, rocket2-window, rocket2-cpu-small) or a TOML
    /// file; without it the architecture is inferred from the weights
    #[arg(long)]
    config: Option<String>,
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
    let t = Instant::now();
    let (cfg, weights, source) = if cli.weights == "r2fix" {
        let Some(spec) = &cli.config else {
            bail!(
                "--weights r2fix needs --config: synthetic weights have no architecture to infer"
            );
        };
        let cfg = ModelConfig::preset_or_file(spec)?;
        let w = Weights::r2fix(&cfg);
        (cfg, w, "r2fix-v1 (synthetic fixture weights)".to_string())
    } else {
        let path = PathBuf::from(&cli.weights);
        let w = Weights::from_safetensors(&path)?;
        let cfg = match &cli.config {
            Some(spec) => ModelConfig::preset_or_file(spec)?,
            None => {
                let cfg = infer_config(&inference_base(), &w.shapes(), &path)?;
                let f = &cfg.file;
                println!(
                    "inferred from the weights: hiddim {}, {} heads, {} blocks, {} view tokens, previous action {}, mem_len {}",
                    f.hiddim, f.num_heads, f.num_layers, f.num_view_tokens, f.use_prev_action, f.mem_len
                );
                cfg
            }
        };
        w.check(&cfg, &path)?;
        (cfg, w, path.display().to_string())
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
