//! `rocket-train eval` writes one line per episode beside its report, consistent with the
//! report's cells, and `rocket-train compare` pairs two such files by task: the scripted
//! expert against a random policy on the same tasks.

use std::path::Path;
use std::process::Command;
use train::eval::{read_episodes, EpisodeLine};

fn rocket_train(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_rocket-train"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "rocket-train {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn eval(store: &str, policy: &str, report: &Path) -> Vec<EpisodeLine> {
    rocket_train(&[
        "eval",
        "--policy",
        policy,
        "--tasks",
        store,
        "--report",
        report.to_str().unwrap(),
        "--threads",
        "2",
        "--strips-per-outcome",
        "0",
        "--quiet",
    ]);
    read_episodes(&report.with_extension("episodes.jsonl")).unwrap()
}

/// Six easy approach tasks.
fn synth(out: &Path, seed: u64) {
    rocket_train(&[
        "synth",
        "--count",
        "6",
        "--seed",
        &seed.to_string(),
        "--mix",
        "approach=1",
        "--difficulty",
        "easy",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
}

#[test]
fn eval_writes_episode_lines_and_compare_pairs_them_by_task() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let store = d.join("tasks");
    let s = store.to_str().unwrap();
    synth(&store, 5);
    let (ra, rb) = (d.join("expert.json"), d.join("random.json"));
    let expert = eval(s, "expert", &ra);
    let random = eval(s, "random", &rb);

    // One line per task, in store order, agreeing with the report.
    let ids: Vec<u64> = expert.iter().map(|l| l.task_id).collect();
    assert_eq!(ids, (0..6).collect::<Vec<u64>>());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&ra).unwrap()).unwrap();
    let solved = expert.iter().filter(|l| l.success).count();
    assert_eq!(report["overall"]["episodes"], 6);
    assert!((report["overall"]["success"].as_f64().unwrap() - solved as f64 / 6.0).abs() < 1e-9);
    assert!(
        solved >= 4,
        "the expert solves easy approach: {solved} of 6"
    );
    for l in &expert {
        assert_eq!(
            (l.family.as_str(), l.difficulty.as_str()),
            ("approach", "easy")
        );
        assert!(l.steps >= 1 && l.steps <= l.time_limit, "{l:?}");
        assert!(!l.success || l.reached, "{l:?}");
    }

    // compare: the same tasks, paired.
    let out = rocket_train(&[
        "compare",
        ra.to_str().unwrap(),
        rb.to_str().unwrap(),
        "--report",
        d.join("cmp.json").to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("| approach/easy | 6 |"), "{text}");
    let c: train::compare::Comparison =
        serde_json::from_str(&std::fs::read_to_string(d.join("cmp.json")).unwrap()).unwrap();
    let all = c.rows.last().unwrap();
    let both = expert
        .iter()
        .zip(&random)
        .filter(|(a, b)| a.success && b.success)
        .count();
    assert_eq!(all.paired, 6);
    assert_eq!(all.a_success, solved);
    assert_eq!(all.a_only, solved - both);
    assert_eq!(
        all.p_value,
        train::compare::mcnemar_exact(all.a_only, all.b_only)
    );

    // Reports of two different stores are refused, not paired by their ids.
    let other = d.join("tasks2");
    synth(&other, 6);
    let rc = d.join("random2.json");
    eval(other.to_str().unwrap(), "random", &rc);
    let out = Command::new(env!("CARGO_BIN_EXE_rocket-train"))
        .args(["compare", ra.to_str().unwrap(), rc.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("different task stores"), "{err}");
}
