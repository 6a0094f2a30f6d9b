//! `cargo fuzz run container`: arbitrary bytes through `gyrolens_core::hostile::container`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| gyrolens_core::hostile::container(data));
