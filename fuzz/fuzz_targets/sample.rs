//! `cargo fuzz run sample`: arbitrary bytes through `gyrolens_core::hostile::sample`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| gyrolens_core::hostile::sample(data));
