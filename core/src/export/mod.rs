//! Exports: JSONL (one proto3-canonical-JSON `Main` per line, the upstream
//! `gyroflow_proto_convert` interchange format, [`jsonl`]) and per-stream CSV
//! with units in the column names ([`csv`]), of what a [`selection`] keeps;
//! numbers written as `Display` writes them, fast ([`floats`]); long clips
//! streamed run by run in constant memory ([`streamed`]).

pub mod csv;
pub mod floats;
pub mod jsonl;
pub mod selection;
pub mod streamed;
