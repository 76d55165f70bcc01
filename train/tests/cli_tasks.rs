//! `rocket-train synth` and `rocket-train tasks-gallery` end to end: the store is written
//! and reads back, reruns are byte-identical, every contact sheet decodes, bad flags fail
//! with a message that names them.
use std::process::Command;

fn rocket_train() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rocket-train"))
}

#[test]
fn synth_then_gallery_writes_a_store_and_decodable_contact_sheets() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("tasks");
    let synth = |out: &std::path::Path| {
        let o = rocket_train()
            .args([
                "synth",
                "--count",
                "60",
                "--seed",
                "3",
                "--quiet",
                "--threads",
                "2",
            ])
            .args([
                "--mix",
                "approach=1,break=1,interact=1,melee_hunt=1,archery=1",
            ])
            .arg("--out")
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let report = synth(&store);
    assert!(
        report.contains("60 tasks") && report.contains("tasks/s"),
        "{report}"
    );
    assert!(
        report.contains("rejected candidates") && report.contains("no_visible_target"),
        "{report}"
    );
    let again = dir.path().join("again");
    synth(&again);
    let a = std::fs::read(store.join("tasks.jsonl")).unwrap();
    assert_eq!(a, std::fs::read(again.join("tasks.jsonl")).unwrap());
    assert_eq!(String::from_utf8(a).unwrap().lines().count(), 60);

    let pngs = dir.path().join("gallery");
    let o = rocket_train()
        .arg("tasks-gallery")
        .arg(&store)
        .arg("--out")
        .arg(&pngs)
        .args(["--per-sheet", "3"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut sheets = 0;
    for e in std::fs::read_dir(&pngs).unwrap() {
        let path = e.unwrap().path();
        assert_eq!(path.extension().unwrap(), "png", "{}", path.display());
        let img = image::open(&path).unwrap().to_rgb8();
        assert!(
            img.width() >= 800 && img.height() >= 200,
            "{}",
            path.display()
        );
        // Not a blank sheet: the views and maps have many colours.
        let mut colours: Vec<[u8; 3]> = img.pixels().step_by(97).map(|p| p.0).collect();
        colours.sort();
        colours.dedup();
        assert!(
            colours.len() > 50,
            "{}: {} colours",
            path.display(),
            colours.len()
        );
        sheets += 1;
    }
    // 60 tasks over five families and three levels: most of the 15 sheets exist.
    assert!(sheets >= 10, "{sheets} sheets");
}

#[test]
fn bad_flags_fail_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    for (args, needle) in [
        (
            vec!["--mix", "approach=1,dance=2"],
            "unknown family `dance`",
        ),
        (vec!["--mix", "approach=x"], "weight of approach"),
        (
            vec!["--difficulty", "easy,insane"],
            "unknown level `insane`",
        ),
        (vec!["--goal-fraction", "1.5"], "goal_fraction"),
    ] {
        let o = rocket_train()
            .args(["synth", "--count", "5", "--quiet", "--out"])
            .arg(dir.path().join("x"))
            .args(&args)
            .output()
            .unwrap();
        assert!(!o.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let o = rocket_train()
        .arg("tasks-gallery")
        .arg(dir.path().join("missing"))
        .arg("--out")
        .arg(dir.path().join("g"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("tasks.jsonl"));
}
