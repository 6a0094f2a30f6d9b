//! A verification's per-window offsets as sync points: offsets at times,
//! each with its σ, and the clock model through them, as JSON or CSV, in our
//! sign (positive: the gyro is late) and in Gyroflow's (its offset is
//! subtracted from the video's time to find the gyro's, so it is ours
//! negated), at each window's middle on the video's time axis.

use super::pipeline::VerifyReport;

/// One window as a sync point.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SyncPoint {
    /// The window's middle, s since the first frame (the video's time).
    pub time_s: f64,
    /// The offset fitted there, ms (positive: the gyro is late).
    pub offset_ms: f64,
    /// Its σ, ms.
    pub sigma_ms: f64,
    /// The same offset in Gyroflow's sign, ms.
    pub gyroflow_offset_ms: f64,
    /// The clock model's offset there, ms (`None`: no model).
    pub model_offset_ms: Option<f64>,
    /// First and last frame, 1-based.
    pub frames: (usize, usize),
    /// Whether the window's motion fixes the offset (only these make the model).
    pub observable: bool,
}

/// The sync points of `report`, every window in time order.
pub fn sync_points(report: &VerifyReport) -> Vec<SyncPoint> {
    let follows = report.picture_follows_gyro;
    report
        .windows
        .iter()
        .map(|w| SyncPoint {
            time_s: w.middle_s,
            offset_ms: w.offset_ms,
            sigma_ms: w.sigma_ms,
            gyroflow_offset_ms: -w.offset_ms,
            model_offset_ms: report
                .clock
                .as_ref()
                .filter(|_| follows)
                .map(|c| c.offset_ms_at(w.middle_s)),
            frames: (w.first_frame, w.last_frame),
            observable: w.observable,
        })
        .collect()
}

/// The sync points and the clock model as one JSON document.
pub fn sync_points_json(report: &VerifyReport) -> serde_json::Value {
    serde_json::json!({
        "sign": "offset_ms > 0: the gyro is late against the frames; gyroflow_offset_ms is Gyroflow's sync offset (video time − offset = gyro time)",
        "clock": report.clock.as_ref().filter(|_| report.picture_follows_gyro),
        "sync_points": sync_points(report),
    })
}

/// The sync points as CSV, a header line and a row per window.
pub fn sync_points_csv(report: &VerifyReport) -> String {
    let mut out = String::from(
        "time_s,offset_ms,sigma_ms,gyroflow_offset_ms,model_offset_ms,first_frame,last_frame,observable\n",
    );
    for p in sync_points(report) {
        out.push_str(&format!(
            "{:.6},{:.6},{:.6},{:.6},{},{},{},{}\n",
            p.time_s,
            p.offset_ms,
            p.sigma_ms,
            p.gyroflow_offset_ms,
            p.model_offset_ms
                .map_or(String::new(), |m| format!("{m:.6}")),
            p.frames.0,
            p.frames.1,
            p.observable
        ));
    }
    out
}
