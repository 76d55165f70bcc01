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

    let bad = Command::new(env!("CARGO_BIN_EXE_sim-gallery"))
        .args(["--size", "64"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("--size") && err.contains("WxH"), "{err}");
}
