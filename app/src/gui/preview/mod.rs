//! The undistortion preview view.

pub mod renderer;

#[cfg(test)]
mod tests;
