//! `cargo fuzz run profile`: arbitrary bytes through `gyrolens_core::hostile::profile`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| gyrolens_core::hostile::profile(data));
