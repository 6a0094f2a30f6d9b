//! Video and pictures from files: H.264 decoded in pure Rust ([`h264`]), any
//! codec through the system ffmpeg ([`ffmpeg`]), a movie's frames through
//! whichever decoder fits ([`frames`]), and still images ([`still`]).

pub mod error;
pub mod ffmpeg;
pub mod frames;
pub mod h264;
pub mod still;
