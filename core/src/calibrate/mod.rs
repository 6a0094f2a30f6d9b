//! A lens calibrated from a chessboard: the pictures read ([`input`]), the
//! views chosen among them ([`sample`]), the board found in each view
//! ([`detect`]), its corners refined with a covariance each ([`corner`]), the
//! lens fitted to them jointly with every view's pose ([`fit`]), judged over
//! the frame ([`maps`], [`compare`]), its σ grown to what the views'
//! spread supports ([`spread`]), and the whole run with its report and
//! profile ([`session`]).

pub mod board;
pub mod compare;
pub mod corner;
pub mod covariance;
pub mod detect;
pub mod fit;
pub mod input;
pub mod kind;
pub mod maps;
pub mod motion;
pub mod outliers;
pub mod problem;
pub mod sample;
pub mod seed;
pub mod session;
pub mod spread;
pub mod words;
