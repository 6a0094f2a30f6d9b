//! `cargo fuzz run picture`: arbitrary bytes through `gyrolens_core::hostile::picture`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| gyrolens_core::hostile::picture(data));
