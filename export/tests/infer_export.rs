//! `export` with and without `--config`: the published 16-head ROCKET-2-1.5x layout exports
//! with `--config rocket2-1.5x` and with no config (the same graphs), a variant with 1 view
//! token, no previous action, hiddim 512 and 8 heads exports with no config, and a config that
//! disagrees with the weights is one error listing the differences.
use export::graph::Weights;
use export::model_config::{inference_base, ModelConfig};
use export::package::Manifest;
use std::path::Path;
use std::process::Command;

/// Writes `cfg`'s r2fix weights as an f16 safetensors file (half the bytes of f32; `export`
/// reads f16).
fn write_weights(cfg: &ModelConfig, path: &Path) {
    let w = Weights::r2fix(cfg);
    let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = w
        .tensors
        .into_iter()
        .map(|(k, (shape, data))| {
            let b = data
                .iter()
                .flat_map(|v| half::f16::from_f32(*v).to_le_bytes())
                .collect();
            (k, shape, b)
        })
        .collect();
    let views: Vec<(String, safetensors::tensor::TensorView)> = bytes
        .iter()
        .map(|(k, s, b)| {
            (
                format!("mine_policy.{k}"),
                safetensors::tensor::TensorView::new(safetensors::Dtype::F16, s.clone(), b)
                    .unwrap(),
            )
        })
        .collect();
    safetensors::serialize_to_file(views, None, path).unwrap();
}

fn export(weights: &Path, config: Option<&str>, out: &Path) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_export"));
    c.arg("--weights").arg(weights).arg("--out").arg(out);
    c.args(["--precision", "f16"]);
    if let Some(cfg) = config {
        c.args(["--config", cfg]);
    }
    c.output().unwrap()
}

fn manifest(dir: &Path) -> Manifest {
    serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap()
}

#[test]
fn the_published_1_5x_layout_exports_with_and_without_its_config() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = ModelConfig::preset("rocket2-1.5x").unwrap();
    assert_eq!(cfg.num_heads(), 16);
    let weights = tmp.path().join("rocket2-1.5x.safetensors");
    write_weights(&cfg, &weights);

    let with = tmp.path().join("with");
    let o = export(&weights, Some("rocket2-1.5x"), &with);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let without = tmp.path().join("without");
    let o = export(&weights, None, &without);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains(
            "hiddim 1536, 16 heads, 4 blocks, 9 view tokens, previous action true, mem_len 128"
        ),
        "{said}"
    );

    let (a, b) = (manifest(&with), manifest(&without));
    let mut inferred = b.config.clone();
    assert_eq!(inferred.name, "inferred");
    inferred.name = a.config.name.clone();
    assert_eq!(inferred, a.config);
    for (name, g) in &a.graphs {
        assert_eq!(g.sha256, b.graphs[name].sha256, "graph {name} is the same");
    }

    // The old 12-head preset disagrees with these weights: one error with every difference.
    let mut old = cfg.file.clone();
    old.num_heads = 12;
    let old_path = tmp.path().join("old-1.5x.toml");
    std::fs::write(&old_path, toml::to_string(&old).unwrap()).unwrap();
    let o = export(
        &weights,
        Some(old_path.to_str().unwrap()),
        &tmp.path().join("old"),
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    let lines = err.lines().filter(|l| l.contains("mis-shaped")).count();
    assert!(lines >= 4, "one line per mis-shaped key, {lines}: {err}");
}

#[test]
fn a_variant_layout_exports_with_no_config() {
    let tmp = tempfile::tempdir().unwrap();
    let mut f = inference_base().file;
    f.name = "variant".into();
    (
        f.hiddim,
        f.num_heads,
        f.num_view_tokens,
        f.use_prev_action,
        f.mem_len,
    ) = (512, 8, 1, false, 16);
    let cfg = ModelConfig::validate(f, Path::new("<variant>")).unwrap();
    let weights = tmp.path().join("variant.safetensors");
    write_weights(&cfg, &weights);
    let out = tmp.path().join("out");
    let o = export(&weights, None, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m = manifest(&out);
    let mut got = m.config.clone();
    got.name = "variant".into();
    assert_eq!(got, cfg.file);
    assert_eq!(
        (m.config.num_view_tokens, m.config.use_prev_action),
        (1, false)
    );
    assert!(m.graphs.contains_key("step") && m.graphs.contains_key("vision"));
}

#[test]
fn r2fix_weights_need_a_config() {
    let tmp = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_export"))
        .args(["--weights", "r2fix", "--out"])
        .arg(tmp.path().join("x"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--weights r2fix needs --config"));
}

#[test]
fn bad_export_inputs_fail_naming_what_is_wrong() {
    let tmp = tempfile::tempdir().unwrap();
    let junk = tmp.path().join("junk.safetensors");
    std::fs::write(&junk, b"not a safetensors file").unwrap();
    let bad_toml = tmp.path().join("bad.toml");
    std::fs::write(&bad_toml, "name = 1\n").unwrap();
    let out = tmp.path().join("out");
    let (junk, bad_toml, out) = (
        junk.to_str().unwrap(),
        bad_toml.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["--config", "rocket2-9x", "--weights", "r2fix", "--out", out],
            &["rocket2-9x", "rocket2-1x"],
        ),
        (
            &["--weights", "/nonexistent/w.safetensors", "--out", out],
            &["/nonexistent/w.safetensors"],
        ),
        (
            &["--weights", junk, "--out", out],
            &["junk.safetensors", "not a safetensors file"],
        ),
        (
            &["--config", bad_toml, "--weights", "r2fix", "--out", out],
            &["bad.toml"],
        ),
        (
            &[
                "--config",
                "rocket2-cpu-small",
                "--weights",
                "r2fix",
                "--out",
                out,
                "--precision",
                "f8",
            ],
            &["--precision", "f8"],
        ),
    ];
    for (args, needles) in cases {
        let o = Command::new(env!("CARGO_BIN_EXE_export"))
            .args(*args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        for n in *needles {
            assert!(err.contains(n), "{args:?}: {err}");
        }
        if let Some(i) = err.find("(os error") {
            assert!(
                !err[i + 1..].contains("(os error"),
                "cause printed twice: {err}"
            );
        }
    }
}
