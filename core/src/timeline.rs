//! Timeline data for plotting: series reduced to a min/max envelope per pixel
//! column, so drawing stays fast however long the clip (rerun's aggregation
//! idea). NaN and infinities are never merged into an envelope.

/// One pixel column of a reduced series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Column {
    /// Time of the column's first sample, µs.
    pub t_first_us: f64,
    /// Time of the column's last sample, µs.
    pub t_last_us: f64,
    /// Smallest finite value in the column.
    pub min: f32,
    /// Largest finite value in the column.
    pub max: f32,
    /// Value of the first finite sample (to draw the line into the column).
    pub first: f32,
    /// Value of the last finite sample (to draw the line out of it).
    pub last: f32,
}

/// Reduces samples `(time_us[i], values[i])` (times ascending) inside
/// `[t0, t1]` to at most `columns` columns of equal time width. Columns without a
/// finite sample are left out. When there are fewer samples than columns each
/// sample becomes its own column, so zoomed-in plots show every sample.
pub fn reduce_min_max(
    time_us: &[f64],
    values: &[f32],
    t0: f64,
    t1: f64,
    columns: usize,
) -> Vec<Column> {
    let n = time_us.len().min(values.len());
    if n == 0 || columns == 0 || !(t1 > t0) {
        return Vec::new();
    }
    let start = time_us[..n].partition_point(|t| *t < t0);
    let end = time_us[..n].partition_point(|t| *t <= t1);
    // One sample outside the window on each side, so lines run to the plot edges.
    let (start, end) = (start.saturating_sub(1), (end + 1).min(n));
    let mut out: Vec<Column> = Vec::with_capacity(columns.min(end - start) + 2);
    let width = (t1 - t0) / columns as f64;
    let mut current: Option<(i64, Column)> = None;
    for i in start..end {
        let v = values[i];
        if !v.is_finite() {
            continue;
        }
        let t = time_us[i];
        let bin = ((t - t0) / width).floor() as i64;
        match &mut current {
            Some((b, c)) if *b == bin => {
                c.t_last_us = t;
                c.min = c.min.min(v);
                c.max = c.max.max(v);
                c.last = v;
            }
            _ => {
                if let Some((_, c)) = current.take() {
                    out.push(c);
                }
                current = Some((
                    bin,
                    Column {
                        t_first_us: t,
                        t_last_us: t,
                        min: v,
                        max: v,
                        first: v,
                        last: v,
                    },
                ));
            }
        }
    }
    if let Some((_, c)) = current {
        out.push(c);
    }
    out
}

/// Block size of the finest pyramid level, and the factor between levels.
const PYRAMID_BASE: usize = 8;
const PYRAMID_FACTOR: usize = 4;

/// A min/max pyramid of a series: level k holds blocks of 8·4ᵏ samples, so a
/// reduction of any window to C columns reads about 2C blocks instead of every
/// sample (what keeps a 10-minute 1 kHz clip smooth when zoomed out).
#[derive(Debug, Clone, Default)]
pub struct Pyramid {
    levels: Vec<Vec<Column>>,
}

fn merge(a: &mut Column, b: &Column) {
    a.t_last_us = b.t_last_us;
    a.min = a.min.min(b.min);
    a.max = a.max.max(b.max);
    a.last = b.last;
}

impl Pyramid {
    /// Builds the pyramid of `(time_us, values)` (times ascending; NaN skipped).
    pub fn build(time_us: &[f64], values: &[f32]) -> Self {
        let n = time_us.len().min(values.len());
        let mut base: Vec<Column> = Vec::with_capacity(n / PYRAMID_BASE + 1);
        for chunk_start in (0..n).step_by(PYRAMID_BASE) {
            let end = (chunk_start + PYRAMID_BASE).min(n);
            let mut block: Option<Column> = None;
            for i in chunk_start..end {
                let v = values[i];
                if !v.is_finite() {
                    continue;
                }
                let c = Column {
                    t_first_us: time_us[i],
                    t_last_us: time_us[i],
                    min: v,
                    max: v,
                    first: v,
                    last: v,
                };
                match &mut block {
                    Some(b) => merge(b, &c),
                    None => block = Some(c),
                }
            }
            base.extend(block);
        }
        let mut levels = vec![base];
        while levels.last().is_some_and(|l| l.len() > PYRAMID_FACTOR) {
            let below = levels.last().expect("non-empty");
            let up: Vec<Column> = below
                .chunks(PYRAMID_FACTOR)
                .map(|c| {
                    let mut m = c[0];
                    for b in &c[1..] {
                        merge(&mut m, b);
                    }
                    m
                })
                .collect();
            levels.push(up);
        }
        Self { levels }
    }

    /// Like [`reduce_min_max`] on the raw samples, from the coarsest level that
    /// still has at least two blocks per column in the window; `None` when even
    /// the finest level is too coarse (zoomed in: reduce the raw samples).
    pub fn reduce(&self, t0: f64, t1: f64, columns: usize) -> Option<Vec<Column>> {
        if columns == 0 || !(t1 > t0) {
            return Some(Vec::new());
        }
        let width = (t1 - t0) / columns as f64;
        for level in self.levels.iter().rev() {
            let start = level
                .partition_point(|b| b.t_last_us < t0)
                .saturating_sub(1);
            let end = (level.partition_point(|b| b.t_first_us <= t1) + 1).min(level.len());
            if end <= start || end - start < 2 * columns {
                continue;
            }
            let mut out: Vec<Column> = Vec::with_capacity(columns + 2);
            let mut current: Option<(i64, Column)> = None;
            for b in &level[start..end] {
                let bin = ((0.5 * (b.t_first_us + b.t_last_us) - t0) / width).floor() as i64;
                match &mut current {
                    Some((k, c)) if *k == bin => merge(c, b),
                    _ => {
                        if let Some((_, c)) = current.take() {
                            out.push(c);
                        }
                        current = Some((bin, *b));
                    }
                }
            }
            out.extend(current.map(|(_, c)| c));
            return Some(out);
        }
        None
    }
}

/// The polyline of a reduced series: per column first → min → max → last, in
/// time order (min and max at the column's middle), as (time µs, value).
pub fn envelope_polyline(columns: &[Column]) -> Vec<[f64; 2]> {
    let mut points = Vec::with_capacity(columns.len() * 4);
    for c in columns {
        let mid = 0.5 * (c.t_first_us + c.t_last_us);
        points.push([c.t_first_us, f64::from(c.first)]);
        if c.min != c.max {
            points.push([mid, f64::from(c.min)]);
            points.push([mid, f64::from(c.max)]);
        }
        if c.t_last_us != c.t_first_us {
            points.push([c.t_last_us, f64::from(c.last)]);
        }
    }
    points
}

/// Finite-difference derivative of a series per second (central inside, one-sided at the ends).
pub fn derivative_per_s(time_us: &[f64], values: &[f32]) -> Vec<f32> {
    let n = time_us.len().min(values.len());
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let dt = (time_us[b] - time_us[a]) * 1e-6;
            if dt > 0.0 {
                ((f64::from(values[b]) - f64::from(values[a])) / dt) as f32
            } else {
                f32::NAN
            }
        })
        .collect()
}

/// Trapezoidal integral of a series over time in seconds, starting at 0 (NaN samples contribute nothing).
pub fn integral_s(time_us: &[f64], values: &[f32]) -> Vec<f32> {
    let n = time_us.len().min(values.len());
    let mut acc = 0.0f64;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        if i > 0 {
            let dt = (time_us[i] - time_us[i - 1]) * 1e-6;
            let (a, b) = (f64::from(values[i - 1]), f64::from(values[i]));
            if a.is_finite() && b.is_finite() && dt > 0.0 {
                acc += 0.5 * (a + b) * dt;
            }
        }
        out.push(acc as f32);
    }
    out
}

/// Hamilton quaternion (w, x, y, z) to roll, pitch, yaw in degrees (x, y, z axes, ZYX order).
pub fn euler_deg(q: [f32; 4]) -> [f32; 3] {
    let [w, x, y, z] = q.map(f64::from);
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    [
        roll.to_degrees() as f32,
        pitch.to_degrees() as f32,
        yaw.to_degrees() as f32,
    ]
}

/// OIS/IBIS shift in nm to image pixels, per the UNIFIED STABILIZER SIGN CONVENTION:
/// `shift_px = shift_nm · frame_size / (crop_size · pixel_pitch_nm)`.
pub fn shift_nm_to_px(
    shift_nm: f32,
    frame_size_px: f64,
    crop_size_px: f64,
    pixel_pitch_nm: f64,
) -> f32 {
    (f64::from(shift_nm) * frame_size_px / (crop_size_px * pixel_pitch_nm)) as f32
}

/// Why `header` does not let OIS/IBIS shifts be converted to pixels (the
/// conversion needs the frame size and both pixel pitches); `None` when it does.
pub fn shift_px_unavailable(header: Option<&crate::schema::Header>) -> Option<String> {
    let Some(header) = header else {
        return Some("the clip has no header".into());
    };
    let size = header
        .clip
        .as_ref()
        .map(|c| (c.frame_width, c.frame_height));
    if !size.is_some_and(|(w, h)| w > 0 && h > 0) {
        return Some("the header has no frame_width × frame_height".into());
    }
    let pitch = header
        .camera
        .as_ref()
        .map(|c| (c.pixel_pitch_x_nm, c.pixel_pitch_y_nm));
    match pitch {
        None => {
            Some("the header has no camera metadata (pixel_pitch_x_nm, pixel_pitch_y_nm)".into())
        }
        Some((x, y)) if x == 0 || y == 0 => {
            let unset: Vec<&str> = [("pixel_pitch_x_nm", x), ("pixel_pitch_y_nm", y)]
                .into_iter()
                .filter(|(_, v)| *v == 0)
                .map(|(name, _)| name)
                .collect();
            Some(format!(
                "the header's {} {} unset (a shift in pixels is nm · frame size / (crop size · pitch))",
                unset.join(" and "),
                if unset.len() > 1 { "are" } else { "is" }
            ))
        }
        Some(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reason_shifts_have_no_pixels_names_the_missing_field() {
        use crate::schema::Header;
        use crate::schema::header::{CameraMetadata, ClipMetadata};
        let header = |pitch: (u32, u32)| Header {
            clip: Some(ClipMetadata {
                frame_width: 1920,
                frame_height: 1080,
                ..Default::default()
            }),
            camera: Some(CameraMetadata {
                pixel_pitch_x_nm: pitch.0,
                pixel_pitch_y_nm: pitch.1,
                ..Default::default()
            }),
        };
        assert_eq!(shift_px_unavailable(Some(&header((1550, 1550)))), None);
        let why = shift_px_unavailable(Some(&header((1550, 0)))).unwrap();
        assert!(
            why.starts_with("the header's pixel_pitch_y_nm is unset"),
            "{why}"
        );
        let why = shift_px_unavailable(Some(&header((0, 0)))).unwrap();
        assert!(
            why.contains("pixel_pitch_x_nm and pixel_pitch_y_nm are unset"),
            "{why}"
        );
        let no_size = Header {
            clip: None,
            ..header((1550, 1550))
        };
        assert!(
            shift_px_unavailable(Some(&no_size))
                .unwrap()
                .contains("frame_width")
        );
        assert_eq!(
            shift_px_unavailable(None).as_deref(),
            Some("the clip has no header")
        );
    }

    #[test]
    fn reduction_keeps_extremes_and_drops_nan() {
        let t: Vec<f64> = (0..1000).map(f64::from).collect();
        let mut v: Vec<f32> = (0..1000).map(|i| (i % 10) as f32).collect();
        v[500] = 99.0;
        v[501] = f32::NAN;
        let cols = reduce_min_max(&t, &v, 0.0, 999.0, 10);
        assert!(cols.len() <= 11);
        assert!(cols.iter().all(|c| c.min.is_finite() && c.max.is_finite()));
        assert_eq!(cols.iter().map(|c| c.max).fold(f32::MIN, f32::max), 99.0);
        assert_eq!(cols.iter().map(|c| c.min).fold(f32::MAX, f32::min), 0.0);
    }

    #[test]
    fn pyramid_reduction_matches_the_direct_one_on_extremes() {
        let t: Vec<f64> = (0..100_000).map(f64::from).collect();
        let v: Vec<f32> = (0..100_000)
            .map(|i| ((i as f32) * 0.001).sin() * (1.0 + (i % 7) as f32))
            .collect();
        let p = Pyramid::build(&t, &v);
        let fast = p.reduce(0.0, 99_999.0, 200).unwrap();
        let slow = reduce_min_max(&t, &v, 0.0, 99_999.0, 200);
        let range = |c: &[Column]| {
            (
                c.iter().map(|c| c.min).fold(f32::MAX, f32::min),
                c.iter().map(|c| c.max).fold(f32::MIN, f32::max),
            )
        };
        assert_eq!(range(&fast), range(&slow));
        assert!(fast.len() <= 202 && fast.len() >= 190, "{}", fast.len());
        // Zoomed in to 100 samples on 200 columns, the pyramid defers to the raw samples.
        assert!(p.reduce(5000.0, 5100.0, 200).is_none());
    }

    #[test]
    fn few_samples_each_get_a_column() {
        let t = [0.0, 10.0, 20.0];
        let v = [1.0, 2.0, 3.0];
        let cols = reduce_min_max(&t, &v, 0.0, 20.0, 100);
        assert_eq!(cols.len(), 3);
        assert_eq!(
            envelope_polyline(&cols),
            vec![[0.0, 1.0], [10.0, 2.0], [20.0, 3.0]]
        );
    }

    #[test]
    fn window_includes_one_sample_beyond_each_edge() {
        let t: Vec<f64> = (0..100).map(|i| f64::from(i) * 10.0).collect();
        let v: Vec<f32> = (0..100).map(|i| i as f32).collect();
        let cols = reduce_min_max(&t, &v, 205.0, 395.0, 1000);
        assert_eq!(cols.first().unwrap().t_first_us, 200.0);
        assert_eq!(cols.last().unwrap().t_last_us, 400.0);
    }

    #[test]
    fn derivative_and_integral_invert_each_other_on_a_ramp() {
        let t: Vec<f64> = (0..=100).map(|i| f64::from(i) * 1e4).collect();
        let v: Vec<f32> = t.iter().map(|t| (3.0 * t * 1e-6) as f32).collect();
        assert!(
            derivative_per_s(&t, &v)
                .iter()
                .all(|d| (d - 3.0).abs() < 1e-3)
        );
        let ones = vec![2.0f32; t.len()];
        let integral = integral_s(&t, &ones);
        assert!((integral.last().unwrap() - 2.0).abs() < 1e-5);
    }

    #[test]
    fn euler_of_a_quarter_turn_about_z_is_yaw_90() {
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let e = euler_deg([h, 0.0, 0.0, h]);
        assert!(
            e[0].abs() < 1e-4 && e[1].abs() < 1e-4 && (e[2] - 90.0).abs() < 1e-3,
            "{e:?}"
        );
    }

    #[test]
    fn shift_conversion_follows_the_spec_formula() {
        // 1550 nm pitch, a 4000 px crop shown at 1920 px: 1 px of output = 4000/1920 · 1550 nm.
        let nm = 4000.0 / 1920.0 * 1550.0;
        assert!((shift_nm_to_px(nm as f32, 1920.0, 4000.0, 1550.0) - 1.0).abs() < 1e-5);
    }
}
