//! The telemetry as `verify` measured it, for stabilizing with: the offset it
//! found, the gyro's bias it took off, the mapping the pictures chose, the gyro's scale, the readout direction and time they
//! confirm, and the stabilizers' fitted gains, each taken only where it is
//! observable and differs from what the clip declares.

use crate::camera::stabilizers::Gain;
use crate::verify::pipeline::VerifyReport;

use super::plan::{Readout, StabilizeSettings};

/// `settings` with what `report` measured put in place of the declared
/// telemetry, and a line for each thing changed.
pub fn with_estimates(
    settings: StabilizeSettings,
    report: &VerifyReport,
) -> (StabilizeSettings, Vec<String>) {
    let mut out = settings;
    let mut changed = Vec::new();
    if let Some(offset) = report.offset.as_ref().filter(|o| o.observable) {
        out.offset_ms = offset.offset_ms;
        changed.push(format!(
            "offset {:+.3} ± {:.3} ms",
            offset.offset_ms, offset.sigma_ms
        ));
    }
    if report.bias_removed_dps.iter().any(|&b| b != 0.0) {
        out.gyro_bias_dps = report.bias_removed_dps;
        let [x, y, z] = report.bias_removed_dps;
        changed.push(format!("gyro bias {x:+.3}, {y:+.3}, {z:+.3} °/s taken off"));
    }
    if report.fitted_mapping != report.declared {
        out.mapping = Some(report.fitted_mapping);
        changed.push(format!(
            "IMU orientation {} (declared {})",
            report.fitted_mapping, report.declared
        ));
    }
    if let Some(g) = report.gyro_scale.as_ref().filter(|g| g.differs()) {
        out.gyro_scale = g.scale;
        changed.push(format!("gyro scale ×{:.4} ± {:.4}", g.scale, g.sigma));
    }
    let direction = report
        .directions
        .as_ref()
        .and_then(|d| d.contradicts(report.declared_direction));
    let readout = report.readout.as_ref().filter(|r| r.differs());
    if direction.is_some() || readout.is_some() {
        let r = Readout {
            direction: Some(direction.unwrap_or(report.declared_direction)),
            readout_us: readout.map(|r| r.readout_us),
        };
        let name = direction.unwrap_or(report.declared_direction).as_str_name();
        changed.push(match r.readout_us {
            Some(us) => format!("readout {name} over {us:.0} µs"),
            None => format!("readout {name} (time as declared)"),
        });
        out.readout = Some(r);
    }
    if report.corrected_stabilizers && out.stabilizers.is_some() {
        let gain = |g: Option<&crate::verify::gains::GainEstimate>| {
            g.map_or(Gain::RECORDED, |g| Gain {
                scale: if g.scale_observable || g.sign_known {
                    g.scale
                } else {
                    1.0
                },
                lag_us: if g.lag_observable {
                    g.lag_ms * 1e3
                } else {
                    0.0
                },
            })
        };
        let gains = &report.stabilizer_gains;
        let (ois, ibis) = (gain(gains.ois.as_ref()), gain(gains.ibis.as_ref()));
        changed.push(format!(
            "OIS ×{:.2} {:+.1} ms, IBIS ×{:.2} {:+.1} ms",
            ois.scale,
            ois.lag_us / 1e3,
            ibis.scale,
            ibis.lag_us / 1e3
        ));
        out.stabilizers = Some((ois, ibis));
    }
    (out, changed)
}
