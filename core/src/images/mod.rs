//! Pictures in memory: RGBA images (PNG in and out, bilinear sampling),
//! grey images for matching, and the colour map of heat maps.

pub mod colormap;
pub mod gray;
pub mod rgba;
