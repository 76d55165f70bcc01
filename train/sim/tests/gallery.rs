//! The gallery command end to end: every picture written as a decodable PNG of the asked
//! size, an id image beside each, and a bad size refused with the flag named.

use std::process::Command;

#[test]
fn the_gallery_writes_every_picture_as_png() {
    let out = std::env::temp_dir().join(format!("sim-gallery-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = Command::new(env!("CARGO_BIN_EXE_sim-gallery"))
        .args(["--size", "64x36", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    let want = [
        "biome_desert",
        "biome_forest",
        "biome_mountains",
        "biome_plains",
        "biome_savanna",
        "water",
        "blocks",
        "mobs",
        "mobs_close",
        "room_easy_start",
        "room_easy_goal",
        "room_hard_start",
        "room_hard_goal",
    ];
    for w in want {
        for suffix in ["", "_ids"] {
            let name = format!("{w}{suffix}.png");
            assert!(names.contains(&name), "{name} missing from {names:?}");
            let file = std::fs::File::open(out.join(&name)).unwrap();
            let mut reader = png::Decoder::new(std::io::BufReader::new(file))
                .read_info()
                .unwrap();
            let mut buf = vec![0; reader.output_buffer_size().unwrap()];
            let info = reader.next_frame(&mut buf).unwrap();
            assert_eq!((info.width, info.height), (64, 36), "{name}");
            assert_eq!(info.color_type, png::ColorType::Rgb);
            let px = &buf[..info.buffer_size()];
            assert!(
                px.chunks_exact(3).any(|p| p != &px[..3]),
                "{name} is not blank"
            );
        }
    }
    assert_eq!(names.len(), 2 * want.len(), "no temp files left: {names:?}");
    std::fs::remove_dir_all(&out).unwrap();
}

/// Bad command lines: each fails with one clear error naming the flag or path, never a panic.
#[test]
fn sim_gallery_bad_inputs_give_clear_errors() {
    let tmp = std::env::temp_dir().join(format!("sim-gallery-bad-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let file = tmp.join("a-file");
    std::fs::write(&file, b"not a directory").unwrap();
    let under_file = file.join("gallery");
    let under_file = under_file.to_str().unwrap();
    let cases: &[(&[&str], &[&str])] = &[
        (&["--size", "64"], &["--size", "WxH"]),
        (&["--size", "0x36"], &["--size", "8 to 4096"]),
        (&["--size", "64x5000"], &["--size", "8 to 4096"]),
        (&["--size", "ax b"], &["--size", "WxH"]),
        (&["--size", "-64x36"], &["--size"]),
        (
            &["--out", under_file, "--size", "16x16"],
            &["creating", "a-file"],
        ),
        (&["--frobnicate"], &["--frobnicate"]),
    ];
    for (args, needles) in cases {
        let out = Command::new(env!("CARGO_BIN_EXE_sim-gallery"))
            .args(*args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} was accepted");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        for n in *needles {
            assert!(err.contains(n), "{args:?}: {n:?} missing from {err}");
        }
    }
    std::fs::remove_dir_all(&tmp).unwrap();
}
