//! A lens calibrated from a chessboard: the board found in each view, its
//! corners refined with a covariance each, and the lens fitted to them.

pub mod board;
pub mod corner;
pub mod detect;
