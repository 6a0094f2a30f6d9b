//! `cargo fuzz run camera`: arbitrary bytes through `gyrolens_core::hostile::camera`
//! (a camera's own telemetry, read by the contained telemetry-parser).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| gyrolens_core::hostile::camera(data));
