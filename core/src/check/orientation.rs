//! Quaternion rules (unit norm, order, sign continuity) and EIS rules.

use super::context::Context;
use super::{Location, Sink};
use crate::schema::eis_data::Data;

/// Norm deviation from 1 that is still float precision.
const UNIT_WARNING: f64 = 1e-3;
/// Norm deviation from 1 beyond which the data is wrong, not imprecise.
const UNIT_ERROR: f64 = 1e-2;

fn norm(q: [f32; 4]) -> f64 {
    q.iter().map(|&c| f64::from(c).powi(2)).sum::<f64>().sqrt()
}

pub fn check(ctx: &Context<'_>, sink: &mut Sink<'_>) {
    let q = &ctx.clip.streams.quaternions;
    let loc = |i: usize| Location {
        frame: Some(q.frame[i] as usize + 1),
        sample: Some(i),
        field: Some(format!("frame.quaternions[{}].quat", q.entry[i])),
        offset: None,
        time_us: Some(q.time_us[i]),
    };
    for i in 0..q.len() {
        let v = q.values[i];
        if v.iter().any(|c| c.is_nan()) {
            sink.emit(
                "QUATERNION_MISSING_VALUE",
                "QuaternionData without quat".into(),
                loc(i),
            );
            continue;
        }
        let n = norm(v);
        if (n - 1.0).abs() > UNIT_ERROR {
            sink.emit(
                "QUATERNION_FAR_FROM_UNIT",
                format!("|q| = {n:.5}, more than 1 % from 1"),
                loc(i),
            );
        } else if (n - 1.0).abs() > UNIT_WARNING {
            sink.emit(
                "QUATERNION_NOT_UNIT",
                format!("|q| = {n:.5}, more than 0.1 % from 1"),
                loc(i),
            );
        }
        if i > 0 && !q.values[i - 1].iter().any(|c| c.is_nan()) {
            if q.timestamp_given[i] && q.timestamp_given[i - 1] && q.time_us[i] <= q.time_us[i - 1]
            {
                sink.emit(
                    "QUATERNION_TIMESTAMP_NOT_MONOTONIC",
                    format!(
                        "timestamp goes from {} to {} µs",
                        q.time_us[i - 1],
                        q.time_us[i]
                    ),
                    Location {
                        field: Some(format!(
                            "frame.quaternions[{}].sample_timestamp_us",
                            q.entry[i]
                        )),
                        ..loc(i)
                    },
                );
            }
            let dot: f64 = (0..4)
                .map(|k| f64::from(q.values[i - 1][k]) * f64::from(v[k]))
                .sum();
            if dot < -0.5 {
                sink.emit(
                    "QUATERNION_SIGN_FLIP",
                    format!("q·q_prev = {dot:.3}: the sign flipped between neighbours (q and −q are the same rotation)"),
                    loc(i),
                );
            }
        }
    }
    eis(ctx, sink);
}

fn eis(ctx: &Context<'_>, sink: &mut Sink<'_>) {
    for f in &ctx.frames {
        let entries = &f.meta.eis;
        if entries.len() > 1
            && let Some(i) = entries.iter().position(|e| e.sample_timestamp_us.is_none())
        {
            sink.emit(
                "EIS_TIMESTAMP_MISSING",
                format!(
                    "{} EIS entries but entry {i} has no sample_timestamp_us",
                    entries.len()
                ),
                ctx.at(f, format!("frame.eis[{i}].sample_timestamp_us")),
            );
        }
        for (i, e) in entries.iter().enumerate() {
            let at = |name: &str| ctx.at(f, format!("frame.eis[{i}].{name}"));
            match &e.data {
                None => sink.emit(
                    "EIS_NO_VARIANT",
                    "EISData without quaternion, mesh_warp or matrix_4x4".into(),
                    at("data"),
                ),
                Some(Data::Matrix4x4(m)) if m.values.len() != 16 => sink.emit(
                    "EIS_MATRIX_LENGTH",
                    format!("matrix_4x4 has {} values, expected 16", m.values.len()),
                    at("matrix_4x4.values"),
                ),
                Some(Data::Quaternion(q)) => {
                    let n = norm([q.w, q.x, q.y, q.z]);
                    if (n - 1.0).abs() > UNIT_ERROR {
                        sink.emit(
                            "EIS_QUATERNION_NOT_UNIT",
                            format!("|q| = {n:.5}, more than 1 % from 1"),
                            at("quaternion"),
                        );
                    }
                }
                Some(Data::MeshWarp(mesh)) => {
                    let (gw, gh) = (mesh.grid_width, mesh.grid_height);
                    if gw < 2 || gh < 2 {
                        sink.emit(
                            "EIS_MESH_GRID_TOO_SMALL",
                            format!("mesh grid is {gw} × {gh}, at least 2 × 2 needed"),
                            at("mesh_warp.grid_width"),
                        );
                    }
                    let expected = 2 * u64::from(gw) * u64::from(gh);
                    if mesh.warped_xy.len() as u64 != expected {
                        sink.emit(
                            "EIS_MESH_LENGTH",
                            format!(
                                "warped_xy has {} values, expected 2 · {gw} · {gh} = {expected}",
                                mesh.warped_xy.len()
                            ),
                            at("mesh_warp.warped_xy"),
                        );
                    }
                    if !(mesh.region_width > 0.0 && mesh.region_height > 0.0) {
                        sink.emit(
                            "EIS_MESH_REGION_NOT_POSITIVE",
                            format!(
                                "mesh region is {} × {}",
                                mesh.region_width, mesh.region_height
                            ),
                            at("mesh_warp.region_width"),
                        );
                    }
                }
                Some(Data::Matrix4x4(_)) => {}
            }
        }
    }
}
