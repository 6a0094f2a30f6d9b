//! Pictures in memory: RGBA images (PNG in and out, bilinear sampling),
//! grey images for matching, the colour map of heat maps, and the largest
//! picture decoded.

pub mod colormap;
pub mod gray;
pub mod limits;
pub mod rgba;
