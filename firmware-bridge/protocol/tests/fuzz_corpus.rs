//! Replays the cargo-fuzz corpus (`fuzz/corpus/decode_stream`) through the fuzz harness body,
//! so every input the fuzzer kept is checked on every `cargo test`.

use std::path::Path;

#[test]
fn replay_decode_stream_corpus() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/decode_stream");
    let mut n = 0;
    for entry in
        std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("reading {}: {e}", dir.display()))
    {
        let path = entry.unwrap().path();
        let data = std::fs::read(&path).unwrap();
        car_protocol::frame::fuzz_decode_stream(&data);
        n += 1;
    }
    assert!(n >= 16, "corpus at {} has only {n} inputs", dir.display());
}
