//! `cargo fuzz run jsonl`: arbitrary bytes through `gyrolens_core::hostile::jsonl`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| gyrolens_core::hostile::jsonl(data));
