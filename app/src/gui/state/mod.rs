//! The app's state, at the bottom of its layers: the commands views send,
//! the open document and its series, the selection, the persisted settings,
//! and the video frames the views decode. Nothing here draws.

pub mod command;
pub mod document;
pub mod frames;
pub mod position;
pub mod selection;
pub mod series;
pub mod settings;
