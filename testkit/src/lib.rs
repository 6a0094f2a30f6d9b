//! What gyrolens' tests share: hand-built MP4 files (byte by byte, so the
//! tests do not depend on the writer they test), the broken files the
//! documentation's examples read, pictures that claim huge sizes, rendered clips with planted faults, a
//! runner for the real binary, and how two renders agree.

pub mod compare;
pub mod examples;
pub mod mp4;
pub mod pictures;
pub mod random;
pub mod rendered;
pub mod run;
