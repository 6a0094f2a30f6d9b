//! A still camera's view of planar targets, and where the truth puts each
//! of their points: the calibration views of tests, benches and demos.

use super::scene::Target;
use super::{RenderConfig, Renderer};
use crate::images::rgba::RgbaImage;
use crate::lens::Lens;
use crate::synth::SynthConfig;
use crate::synth::motion::MotionPreset;
use crate::synth::truth::Stabilizer;

/// A target's point (column, row) and where the truth projects it, px.
pub type TruthPoints = Vec<([u32; 2], [f64; 2])>;

/// One frame of `size` of `targets` seen by a camera that does not move,
/// through `lens` (scaled to the frame; `None`: the renderer's default),
/// without OIS or IBIS, with sensor noise of σ `noise_sigma` levels (`seed`
/// draws it); and where the truth projects every point of each target, in
/// their order.
pub fn still_view(
    targets: &[Target],
    size: [u32; 2],
    lens: Option<&Lens>,
    noise_sigma: f64,
    seed: u64,
) -> (RgbaImage, Vec<TruthPoints>) {
    let none = Stabilizer::Fixed {
        x_px: 0.0,
        y_px: 0.0,
        roll_deg: 0.0,
    };
    let mut config = RenderConfig {
        noise_sigma,
        ..RenderConfig::default()
    };
    config.synth = SynthConfig {
        frames: 1,
        width: size[0],
        height: size[1],
        motion: MotionPreset::Still,
        ois: none,
        ibis: none,
        seed,
        lens: lens.cloned(),
        ..SynthConfig::default()
    };
    config.scene.targets = targets.to_vec();
    let mut renderer = Renderer::new(&config);
    let image = renderer.render_frame(0);
    let truth = renderer.truth();
    let t = truth.frame_start_us(0);
    let (turn, at) = (truth.camera_to_world(t).inverse(), truth.position_m(t));
    let lens = truth.lens_at(0);
    let points = targets
        .iter()
        .map(|target| {
            let ([columns, rows], _) = target.pattern.grid();
            (0..rows)
                .flat_map(|j| (0..columns).map(move |i| (i, j)))
                .filter_map(|(i, j)| {
                    let p = turn * (target.point(i, j) - at);
                    Some(([i, j], lens.project_px([p.x, p.y, p.z])?))
                })
                .collect()
        })
        .collect();
    (image, points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_facing_board_centred_on_the_axis_has_its_middle_corner_at_the_principal_point() {
        let target = Target::parse("chessboard:5x3:30mm:0.5").unwrap();
        let (image, points) = still_view(&[target], [320, 180], None, 0.0, 1);
        assert_eq!((image.width, image.height), (320, 180));
        assert_eq!(points[0].len(), 15);
        let (grid, px) = points[0][7];
        assert_eq!(grid, [2, 1]);
        assert!(
            (px[0] - 160.0).abs() < 1e-6 && (px[1] - 90.0).abs() < 1e-6,
            "{px:?}"
        );
    }
}
