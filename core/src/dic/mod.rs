//! Sub-pixel image matching by normalized cross-correlation (the second seed,
//! chapters 7–8): correlation surfaces and the peak fits that locate a match to
//! a fraction of a pixel with a covariance.

pub mod draw;
pub mod fft;
pub mod field;
pub mod matcher;
pub mod outliers;
pub mod peak;
pub mod refine;
pub mod speckle;
pub mod spline;
pub mod surface;
