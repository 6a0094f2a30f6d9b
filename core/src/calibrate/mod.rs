//! A lens calibrated from a chessboard: the board found in each view
//! ([`detect`]), its corners refined with a covariance each ([`corner`]), and
//! the lens fitted to them jointly with every view's pose ([`fit`]).

pub mod board;
pub mod corner;
pub mod detect;
pub mod fit;
