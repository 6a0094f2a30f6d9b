//! Which samples an export keeps: some video frames, a stretch of time.

use crate::clip::Clip;
use crate::schema::Main;

/// Which samples an export keeps: those of some video frames (0-based,
/// half-open) and/or inside a camera-clock time range (µs, inclusive; frames
/// by their start time).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Selection {
    /// The video frames kept (`None`: all).
    pub frames: Option<std::ops::Range<usize>>,
    /// The times kept (`None`: all).
    pub time_us: Option<(f64, f64)>,
}

impl Selection {
    /// Whether a sample is kept: its video frame (its place in the track) is
    /// one of the frames, and its frame starts inside the times.
    pub fn keeps(&self, s: &crate::clip::DecodedSample) -> bool {
        let frames = self.frames.as_ref().is_none_or(|r| r.contains(&s.index));
        let time = self.time_us.is_none_or(|(a, b)| {
            s.message
                .frame
                .as_ref()
                .is_some_and(|f| f.start_timestamp_us >= a && f.start_timestamp_us <= b)
        });
        frames && time
    }
}

/// The messages `selection` keeps, in sample order. When it leaves out the
/// header's sample, the first message kept carries a copy of the header, so
/// that the JSONL stands on its own (`inject` takes it as it is).
pub fn selected_messages(clip: &Clip, selection: &Selection) -> Vec<Main> {
    let mut kept: Vec<Main> = clip
        .samples
        .iter()
        .filter(|s| selection.keeps(s))
        .map(|s| s.message.clone())
        .collect();
    if let (Some(first), Some(header)) = (kept.first_mut(), clip.header())
        && first.header.is_none()
    {
        first.header = Some(header.clone());
    }
    kept
}
