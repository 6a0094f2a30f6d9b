//! Widgets the views share, above the state and below the views: a picture
//! with zoom, pan and one pixel convention, colour bars, heat maps, a JSON
//! tree, plot ticks and helpers, side panels that give way, and counted words.

pub mod colorbar;
pub mod heat;
pub mod json_tree;
pub mod layout;
pub mod picture;
pub mod plot;
pub mod ticks;
pub mod words;
