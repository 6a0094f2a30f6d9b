//! Lens models and refits against values derived independently: closed forms,
//! Taylor series, hand-computed OpenCV cases (computed outside this code),
//! round trips, finite differences.

use std::f64::consts::PI;

use gyrolens_core::lens::projection::{Projection, angle_of, ray_at};
use gyrolens_core::lens::refit::{Target, Terms, refit};
use gyrolens_core::lens::{
    Fisheye, Generic, Intrinsics, Lens, Model, Pinhole, Poly3, Poly5, PtLens, Standard,
};

fn lens(model: Model, fx: f64) -> Lens {
    Lens {
        model,
        k: Intrinsics {
            fx,
            fy: fx,
            cx: 960.0,
            cy: 540.0,
        },
        width: 1920,
        height: 1080,
        focal_length_mm: Some(2.8),
    }
}

fn models() -> Vec<Model> {
    vec![
        Model::Pinhole(Pinhole),
        Model::Fisheye(Fisheye::new([0.048, -0.012, 0.0031, -0.0006])),
        Model::Fisheye(Fisheye::new([0.0; 4])),
        Model::Standard(Standard::new(&[-0.1, 0.02, 0.001, -0.002, 0.005]).unwrap()),
        Model::Standard(
            Standard::new(&[
                -0.1, 0.02, 0.001, -0.002, 0.005, 0.01, -0.003, 0.0007, 0.0011, -0.0004, 0.0009,
                0.0002, 0.01, -0.02,
            ])
            .unwrap(),
        ),
        Model::Poly3(Poly3::new(-0.05)),
        Model::Poly5(Poly5::new([-0.05, 0.01])),
        Model::PtLens(PtLens::new([0.002, -0.01, 0.003])),
        Model::Generic(Generic::new(vec![1.0, 0.0, -0.05, 0.0, 0.004])),
    ]
}

#[test]
fn all_zero_fisheye_is_equidistant() {
    let m = Fisheye::new([0.0; 4]);
    for i in 0..=100 {
        let t = PI * 0.99 * i as f64 / 100.0;
        assert!((m.radius(t) - t).abs() < 1e-15);
        let p = m.project(ray_at(t, 0.7)).unwrap();
        assert!((p[0].hypot(p[1]) - t).abs() < 1e-12, "θ = {t}");
    }
}

#[test]
fn tan_taylor_coefficients_approach_the_pinhole() {
    let g = Generic::new(vec![
        1.0,
        0.0,
        1.0 / 3.0,
        0.0,
        2.0 / 15.0,
        0.0,
        17.0 / 315.0,
    ]);
    for t in [0.05f64, 0.2, 0.4] {
        let remainder = 2.0 * 62.0 / 2835.0 * t.powi(9);
        assert!(
            (g.radius(t) - Pinhole.radius(t)).abs() < remainder,
            "θ = {t}"
        );
    }
}

#[test]
fn stereographic_series_matches_two_tan_half_angle() {
    // 2·tan(θ/2) = θ + θ³/12 + θ⁵/120 + 17θ⁷/20160 + …
    let g = Generic::new(vec![
        1.0,
        0.0,
        1.0 / 12.0,
        0.0,
        1.0 / 120.0,
        0.0,
        17.0 / 20160.0,
    ]);
    for t in [0.1f64, 0.5, 0.9] {
        let exact = 2.0 * (t / 2.0).tan();
        assert!(
            (g.radius(t) - exact).abs() < 1e-4 * t.powi(9).max(1e-12) * 100.0,
            "θ = {t}: {} vs {exact}",
            g.radius(t)
        );
    }
}

#[test]
fn opencv_standard_hand_computed_cases() {
    // (a, b) = (0.3, −0.2); values computed independently with OpenCV's formulas
    // (cvProjectPoints2 and computeTiltProjectionMatrix) outside this code base.
    let all = [
        -0.1, 0.02, 0.001, -0.002, 0.005, 0.01, -0.003, 0.0007, 0.0011, -0.0004, 0.0009, 0.0002,
        0.01, -0.02,
    ];
    let expected = [
        (4, [0.29546139999999993, -0.19701760000000001]),
        (5, [0.29546469549999993, -0.19701979700000002]),
        (8, [0.2950946543022653, -0.1967731028681769]),
        (12, [0.2952308943022653, -0.1966527228681769]),
        (14, [0.2964577292759681, -0.19738100494766814]),
    ];
    for (n, want) in expected {
        let m = Standard::new(&all[..n]).unwrap();
        let got = m.distort(0.3, -0.2, false);
        assert!(
            (got[0] - want[0]).abs() < 1e-12 && (got[1] - want[1]).abs() < 1e-12,
            "{n}: {got:?} vs {want:?}"
        );
        assert_eq!(m.coefficients(), all[..n].to_vec());
    }
    assert!(Standard::new(&all[..6]).is_none());
    // With four coefficients by hand: R = 1 − 0.1·0.13 + 0.02·0.13² = 0.987338,
    // a' = 0.3R + 2p₁ab + p₂(r² + 2a²) = 0.2962014 − 0.00012 − 0.00062.
    let four = Standard::new(&all[..4]).unwrap().distort(0.3, -0.2, false);
    assert!((four[0] - 0.2954614).abs() < 1e-12);
}

#[test]
fn forward_then_inverse_round_trips_over_a_dense_grid() {
    for model in models() {
        let p = model.projection();
        let limit = p.radial_limit();
        // Iterations are counted inside 90 % of the limit: at the very edge of a
        // non-radial model (where it is about to fold over) Newton's method slows
        // down and the inverse falls back to continuation.
        let mut worst_iterations = 0;
        for i in 0..=60 {
            for j in 0..24 {
                let t = 0.97 * limit * i as f64 / 60.0;
                let phi = 2.0 * PI * j as f64 / 24.0;
                let ray = ray_at(t, phi);
                let point = p
                    .project(ray)
                    .unwrap_or_else(|| panic!("{} θ = {t}", p.name()));
                let (back, iterations) = p
                    .unproject(point)
                    .unwrap_or_else(|| panic!("{} inverse at θ = {t}", p.name()));
                if t <= 0.9 * limit {
                    worst_iterations = worst_iterations.max(iterations);
                }
                let err = (0..3)
                    .map(|k| (back[k] - ray[k]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                assert!(err < 1e-9, "{} θ = {t} φ = {phi}: {err:e}", p.name());
            }
        }
        assert!(
            worst_iterations < 10,
            "{}: {worst_iterations} iterations",
            p.name()
        );
        // Exactly at the principal point.
        let (ray, iterations) = p.unproject([0.0, 0.0]).unwrap();
        assert!(
            (ray[2] - 1.0).abs() < 1e-15 && iterations <= 1,
            "{}",
            p.name()
        );
    }
}

#[test]
fn inverse_fails_cleanly_outside_the_field_of_view() {
    let m = Fisheye::new([-0.2, 0.0, 0.0, 0.0]);
    let reach = m.radius(m.radial_limit());
    assert!(m.unproject([reach * 1.01, 0.0]).is_none());
    assert!(m.unproject([f64::NAN, 0.0]).is_none());
    assert!(m.project(ray_at(m.radial_limit() * 1.01, 0.0)).is_none());
    assert!(Pinhole.project([0.0, 0.0, -1.0]).is_none());
}

#[test]
fn radial_limit_is_a_maximum_by_finite_differences() {
    // θ(1 − 0.2θ²): ρ' = 1 − 0.6θ² = 0 at θ = 1/√0.6.
    let m = Fisheye::new([-0.2, 0.0, 0.0, 0.0]);
    let limit = m.radial_limit();
    assert!((limit - 1.0 / 0.6f64.sqrt()).abs() < 1e-9);
    for model in models() {
        let p = model.projection();
        let l = p.radial_limit();
        let h = 1e-5;
        assert!(p.radius(l - h) < p.radius(l) + 1e-12, "{}", p.name());
        let end = if p.name() == "OpenCVFisheye" || p.name() == "GenericPolynomial" {
            PI
        } else {
            PI / 2.0
        };
        // OpenCVStandard's limit is where its map folds over, before its radial part turns.
        if l < end * 0.999 && !matches!(p.name(), "NoDistortion" | "OpenCVStandard") {
            assert!(
                p.radius(l + h) <= p.radius(l) + 1e-9,
                "{} is still rising past its limit",
                p.name()
            );
        }
    }
}

#[test]
fn fisheye_into_nine_generic_terms_is_exact() {
    let k = [0.048, -0.012, 0.0031, -0.0006];
    let source = lens(Model::Fisheye(Fisheye::new(k)), 870.0);
    let fit = refit(&source, Target::Generic(Terms::Fixed(9)), None).unwrap();
    assert!(fit.worst_px < 1e-9, "worst {:e} px", fit.worst_px);
    let expected = [1.0, 0.0, k[0], 0.0, k[1], 0.0, k[2], 0.0, k[3]];
    for (c, e) in fit.coefficients.iter().zip(expected) {
        assert!((c - e).abs() < 1e-9, "{:?}", fit.coefficients);
    }
    assert_eq!(fit.fx, 870.0);
    assert!(fit.monotonic);
}

#[test]
fn auto_terms_meets_the_tolerance_with_the_fewest_terms() {
    let source = lens(
        Model::Fisheye(Fisheye::new([0.31, 0.1, -0.03, 0.09])),
        1541.0,
    );
    let fit = refit(
        &source,
        Target::Generic(Terms::Auto { tolerance_px: 0.05 }),
        None,
    )
    .unwrap();
    assert!(
        fit.met_tolerance && fit.worst_px <= 0.05,
        "{:?}",
        fit.terms_tried
    );
    let n = fit.coefficients.len();
    if n > 1 {
        let fewer = refit(&source, Target::Generic(Terms::Fixed(n - 1)), None).unwrap();
        assert!(
            fewer.worst_px > 0.05,
            "{} terms already fit: {}",
            n - 1,
            fewer.worst_px
        );
    }
    assert_eq!(fit.coefficients[0], 1.0);
}

#[test]
fn an_unnormalized_source_is_folded_into_the_focal_length() {
    // c₀ = 0.9: the same projection as c₀ = 1 with fx scaled by 0.9.
    let source = lens(Model::Generic(Generic::new(vec![0.9, 0.0, 0.045])), 1000.0);
    let fit = refit(&source, Target::Generic(Terms::Fixed(3)), None).unwrap();
    assert!((fit.coefficients[0] - 1.0).abs() < 1e-12);
    assert!((fit.fx - 900.0).abs() < 1e-3, "{}", fit.fx);
    assert!(
        (fit.coefficients[2] - 0.05).abs() < 1e-6,
        "{:?}",
        fit.coefficients
    );
    assert!((fit.focal_length_mm.unwrap() - 2.52).abs() < 1e-3);
    assert!(fit.worst_px < 1e-6);
}

#[test]
fn lensfun_targets_recover_their_own_models() {
    let cases = [
        (Model::Poly3(Poly3::new(-0.04)), Target::Poly3),
        (Model::Poly5(Poly5::new([-0.04, 0.006])), Target::Poly5),
        (
            Model::PtLens(PtLens::new([0.001, -0.008, 0.002])),
            Target::PtLens,
        ),
        (
            Model::Fisheye(Fisheye::new([0.02, -0.003, 0.0, 0.0])),
            Target::Fisheye,
        ),
    ];
    for (model, target) in cases {
        let want = model.projection().coefficients();
        let source = lens(model, 1500.0);
        let fit = refit(&source, target, None).unwrap();
        for (c, e) in fit.coefficients.iter().zip(&want) {
            assert!(
                (c - e).abs() < 1e-7,
                "{target:?}: {:?} vs {want:?}",
                fit.coefficients
            );
        }
        assert!(fit.worst_px < 1e-6);
    }
}

#[test]
fn tan_based_targets_refuse_ranges_past_90_degrees() {
    let wide = lens(Model::Fisheye(Fisheye::new([0.0; 4])), 300.0);
    assert!(refit(&wide, Target::Poly3, None).is_err());
    assert!(refit(&wide, Target::Poly3, Some(60f64.to_radians())).is_ok());
}

#[test]
fn standard_sources_report_what_a_radial_fit_leaves_out() {
    let source = lens(
        Model::Standard(Standard::new(&[-0.1, 0.02, 0.002, -0.001, 0.0]).unwrap()),
        1500.0,
    );
    let fit = refit(
        &source,
        Target::Generic(Terms::Auto { tolerance_px: 0.05 }),
        None,
    )
    .unwrap();
    let nr = fit.non_radial.unwrap();
    assert!(
        nr.worst_px > 1.0 && nr.rms_px > 0.1 && nr.rms_px < nr.worst_px,
        "{nr:?}"
    );
    let radial_only = lens(
        Model::Standard(Standard::new(&[-0.1, 0.02, 0.0, 0.0, 0.0]).unwrap()),
        1500.0,
    );
    assert!(
        refit(&radial_only, Target::Fisheye, None)
            .unwrap()
            .non_radial
            .unwrap()
            .worst_px
            < 1e-9
    );
}

#[test]
fn field_of_view_comes_from_the_image_corners() {
    let l = lens(Model::Fisheye(Fisheye::new([0.0; 4])), 1000.0);
    // Equidistant: the corner (960, 540) px from center is at θ = 1101.4/1000 rad.
    let expected = 960f64.hypot(540.0) / 1000.0;
    assert!((l.field_of_view_half_angle() - expected).abs() < 1e-9);
    let corner = l.unproject_px([0.0, 0.0]).unwrap();
    assert!((angle_of(corner) - expected).abs() < 1e-9);
}

#[test]
fn an_empty_fit_range_says_what_emptied_it() {
    // r(θ) = −θ decreases from the axis on: no ray maps one to one.
    let folding = lens(
        Model::from_parts("generic_polynomial", &[-1.0]).unwrap(),
        800.0,
    );
    let error = refit(&folding, Target::Generic(Terms::Fixed(4)), None).unwrap_err();
    assert!(
        error.to_string().contains("the source's radial limit is")
            && error.to_string().contains("stops increasing"),
        "{error}"
    );
    let plain = lens(
        Model::from_parts("opencv_fisheye", &[0.0; 4]).unwrap(),
        800.0,
    );
    let error = refit(&plain, Target::Generic(Terms::Fixed(4)), Some(0.0)).unwrap_err();
    assert_eq!(
        error.to_string(),
        "the fit range is empty (0°): --max-angle is 0°"
    );
}
