//! `cargo fuzz run calibration_view`: arbitrary bytes through `gyrolens_core::hostile::calibration_view`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| gyrolens_core::hostile::calibration_view(data));
