//! `rocket-train expert`, `il` and `eval` refuse bad input with one clear error naming the
//! flag or file; none panics.

use std::process::Command;

#[test]
fn expert_il_and_eval_bad_inputs_give_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let missing = d.join("nowhere");
    let m = missing.to_str().unwrap();
    let out = d.join("out");
    let o = out.to_str().unwrap();
    // A set with a manifest (its contents are read only after the flags are checked).
    let set = d.join("set");
    std::fs::create_dir(&set).unwrap();
    std::fs::write(set.join(rocket_tasks::demo::MANIFEST_FILE), "{}").unwrap();
    let s = set.to_str().unwrap();
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["expert", "--tasks", m, "--episodes", "1", "--out", o],
            &["nowhere"],
        ),
        (
            &["expert", "--tasks", m, "--episodes", "0", "--out", o],
            &["--episodes"],
        ),
        (
            &[
                "expert",
                "--tasks",
                m,
                "--episodes",
                "1",
                "--out",
                o,
                "--size",
                "4",
            ],
            &["--size"],
        ),
        (
            &[
                "expert",
                "--tasks",
                m,
                "--episodes",
                "1",
                "--out",
                o,
                "--epsilon",
                "2",
            ],
            &["--epsilon"],
        ),
        (
            &["il", "--data", m, "--out", o],
            &["--data", "demos.json", "rocket-train expert"],
        ),
        (&["il", "--data", m, "--out", o, "--lr", "-1"], &["--data"]),
        (
            &["il", "--data", s, "--out", o, "--lr=-1"],
            &["--lr -1", "positive learning rate"],
        ),
        (
            &["il", "--data", s, "--out", o, "--aux-scale=-1"],
            &["--aux-scale -1", "at least 0"],
        ),
        (
            &["il", "--data", s, "--out", o, "--patch-weight=-0.5"],
            &["--patch-weight -0.5", "at least 0"],
        ),
        (
            &["il", "--data", s, "--out", o, "--stage", "perception"],
            &[
                "--stage perception",
                "--patch-weight or --scene-weight above 0",
            ],
        ),
        (
            &["eval", "--policy", m, "--tasks", m, "--report", o],
            &["--policy", "expected expert, random"],
        ),
        (
            &["eval", "--policy", "random", "--tasks", m, "--report", o],
            &["nowhere"],
        ),
        (
            &[
                "eval",
                "--policy",
                "random",
                "--tasks",
                m,
                "--report",
                o,
                "--sample",
                "1",
                "--temperature",
                "0",
            ],
            &["--temperature 0", "above 0"],
        ),
        (
            &[
                "eval",
                "--policy",
                "random",
                "--tasks",
                m,
                "--report",
                o,
                "--temperature",
                "0.5",
            ],
            &["--temperature 0.5", "--sample"],
        ),
    ];
    for (args, needles) in cases {
        let r = Command::new(env!("CARGO_BIN_EXE_rocket-train"))
            .args(*args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{args:?} was accepted");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        for n in *needles {
            assert!(err.contains(n), "{args:?}: {n:?} missing from {err}");
        }
    }
    // A CPU libtorch has no CUDA: --device cuda says so instead of failing later.
    let e = train::il::parse_device("cuda");
    if !tch::Cuda::is_available() {
        assert!(e.unwrap_err().to_string().contains("no CUDA device"));
    }
    assert!(train::il::parse_device("tpu")
        .unwrap_err()
        .to_string()
        .contains("cpu, cuda"));
}
