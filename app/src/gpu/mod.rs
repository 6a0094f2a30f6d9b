//! The GPU's side of the app, below the commands and the views: the WGSL
//! pipeline that undistorts and stabilizes a picture, offscreen renders read
//! back into images, a device found without a window, and the stabilize
//! command's remap through them.

pub mod device;
pub mod offscreen;
pub mod pipeline;
pub mod remap;
