#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    car_protocol::frame::fuzz_decode_stream(data);
});
