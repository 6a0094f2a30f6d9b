//! Lens rules: intrinsics, distortion model and coefficients, GenericPolynomial
//! normalization and monotonicity, focal-length consistency.

use super::Sink;
use super::context::{Context, FrameCtx};
use crate::lens::check as lens_check;
use crate::lens::{Intrinsics, allowed_coefficient_counts, coefficients, intrinsics};
use crate::schema::LensData;
use crate::schema::lens_data::Distortion;
use crate::streams::model_name;

pub fn check(ctx: &Context<'_>, sink: &mut Sink<'_>) {
    for f in &ctx.frames {
        let lenses = &f.meta.lens;
        if lenses.len() > 1 && lenses.iter().any(|l| l.sample_timestamp_us.is_none()) {
            let i = lenses
                .iter()
                .position(|l| l.sample_timestamp_us.is_none())
                .unwrap_or(0);
            sink.emit(
                "LENS_MULTIPLE_WITHOUT_TIMESTAMPS",
                format!(
                    "{} lens entries but entry {i} has no sample_timestamp_us",
                    lenses.len()
                ),
                ctx.at(f, format!("frame.lens[{i}].sample_timestamp_us")),
            );
        }
        for (i, lens) in lenses.iter().enumerate() {
            check_entry(ctx, f, i, lens, sink);
        }
    }
}

fn check_entry(
    ctx: &Context<'_>,
    f: &FrameCtx<'_>,
    i: usize,
    lens: &LensData,
    sink: &mut Sink<'_>,
) {
    let field = |name: &str| format!("frame.lens[{i}].{name}");
    let k = &lens.camera_intrinsic_matrix;
    let intr = intrinsics(lens);
    if k.len() != 9 {
        sink.emit(
            "LENS_INTRINSICS_WRONG_LENGTH",
            format!("camera_intrinsic_matrix has {} values, expected 9", k.len()),
            ctx.at(f, field("camera_intrinsic_matrix")),
        );
    } else {
        if !(k[0] > 0.0 && k[4] > 0.0) {
            sink.emit(
                "LENS_FOCAL_NOT_POSITIVE",
                format!("fx = {}, fy = {}: both must be positive", k[0], k[4]),
                ctx.at(f, field("camera_intrinsic_matrix")),
            );
        }
        if k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
            sink.emit(
                "LENS_INTRINSICS_LAST_ROW",
                format!(
                    "last row is ({}, {}, {}), expected (0, 0, 1)",
                    k[6], k[7], k[8]
                ),
                ctx.at(f, field("camera_intrinsic_matrix")),
            );
        }
    }
    let Some(d) = lens.distortion.as_ref() else {
        sink.emit(
            "LENS_NO_DISTORTION_MODEL",
            "no distortion variant is set".into(),
            ctx.at(f, field("distortion")),
        );
        return;
    };
    let c = coefficients(d);
    if let Some(allowed) = allowed_coefficient_counts(d)
        && !allowed.contains(&c.len())
    {
        sink.emit(
            "LENS_COEFFICIENT_COUNT",
            format!(
                "{} has {} coefficients, expected {allowed:?}",
                model_name(Some(d)),
                c.len()
            ),
            ctx.at(f, field("distortion.coefficients")),
        );
    }
    if let Distortion::GenericPolynomial(_) = d
        && c.len() <= crate::lens::MAX_GENERIC_COEFFICIENTS
    {
        check_generic(ctx, f, i, lens, c, intr, sink);
    }
    if let (Some(f_mm), Some([fx, ..]), Some(camera), Some(meta), Some(crop_w)) = (
        lens.focal_length_mm,
        intr,
        ctx.camera,
        ctx.meta,
        f.meta.crop_width,
    ) && let Some(fc) = lens_check::focal_consistency(
        fx,
        f64::from(f_mm),
        f64::from(meta.frame_width),
        f64::from(camera.pixel_pitch_x_nm),
        f64::from(crop_w),
    ) && !fc.consistent
    {
        sink.emit(
            "FOCAL_LENGTH_INCONSISTENT",
            format!(
                "fx is {fx:.2} px but {f_mm} mm × {} px / ({} nm × {crop_w} px) = {:.2} px ({:+.1} %)",
                meta.frame_width,
                camera.pixel_pitch_x_nm,
                fc.expected_px,
                fc.relative_error * 100.0
            ),
            ctx.at(f, field("focal_length_mm")),
        );
    }
}

fn check_generic(
    ctx: &Context<'_>,
    f: &FrameCtx<'_>,
    i: usize,
    lens: &LensData,
    c: &[f32],
    intr: Option<[f64; 4]>,
    sink: &mut Sink<'_>,
) {
    let field = |name: &str| format!("frame.lens[{i}].{name}");
    if lens.focal_length_mm.is_none() {
        sink.emit(
            "GENERIC_POLY_NO_FOCAL_LENGTH",
            "GenericPolynomial without focal_length_mm (REQUIRED)".into(),
            ctx.at(f, field("focal_length_mm")),
        );
    }
    let Some(&c0) = c.first() else {
        sink.emit(
            "LENS_COEFFICIENT_COUNT",
            "GenericPolynomial has no coefficients".into(),
            ctx.at(f, field("distortion.coefficients")),
        );
        return;
    };
    let normalized = lens_check::C0_RANGE.contains(&f64::from(c0));
    if !normalized {
        sink.emit(
            "GENERIC_POLY_C0_OUT_OF_RANGE",
            format!("c₀ is {c0}, outside [0.8, 1.2]: the polynomial is not normalized"),
            ctx.at(f, field("distortion.coefficients[0]")),
        );
    }
    let cs: Vec<f64> = c.iter().map(|&v| f64::from(v)).collect();
    let zeros = lens_check::trailing_zeros(&cs);
    if zeros > 0 {
        sink.emit(
            "GENERIC_POLY_TRAILING_ZEROS",
            format!("{zeros} trailing zero coefficient(s) of {}", c.len()),
            ctx.at(f, field("distortion.coefficients")),
        );
    }
    // Monotonic over the frame's field of view (meaningless for an unnormalized
    // polynomial, which is reported above).
    let (Some([fx, fy, cx, cy]), Some(meta), true) = (intr, ctx.meta, normalized) else {
        return;
    };
    if fx <= 0.0 || fy <= 0.0 {
        return;
    }
    let k = Intrinsics { fx, fy, cx, cy };
    let m = lens_check::monotonicity(&cs, &k, meta.frame_width, meta.frame_height);
    if !m.monotonic {
        let message = if m.radial_limit < std::f64::consts::PI {
            format!(
                "r(θ) stops increasing at θ = {:.1}° (r = {:.4}) before reaching the image corner (r = {:.4})",
                m.radial_limit.to_degrees(),
                m.reach,
                m.corner_radius
            )
        } else {
            format!(
                "r(θ) reaches only r = {:.4} at θ = 180°, short of the image corner (r = {:.4})",
                m.reach, m.corner_radius
            )
        };
        sink.emit(
            "LENS_NOT_MONOTONIC",
            message,
            ctx.at(f, field("distortion.coefficients")),
        );
    }
}
