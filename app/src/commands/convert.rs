//! `gyrolens convert`: a camera's own telemetry (GoPro GPMF and the other
//! formats telemetry-parser reads) written into the same file as a
//! Gyroflow-protobuf track.

use std::path::Path;

use anyhow::Context as _;
use gyrolens_core::imported::convert::{ConvertError, convert};
use gyrolens_core::source::FileSource;

use crate::Failure;

/// Runs `gyrolens convert`.
pub fn run(input: &Path, output: &Path) -> Result<(), Failure> {
    let clip = super::open_clip(input)?;
    let source =
        FileSource::open(input).with_context(|| format!("cannot read {}", input.display()))?;
    let mut out = super::output(Some(output), &[input])?;
    let (report, format) = convert(&source, &clip, &mut out).map_err(|e| match e {
        ConvertError::Nothing(why) => Failure::Usage(anyhow::anyhow!("{}: {why}", input.display())),
        ConvertError::Write(e) => Failure::Unreadable(
            anyhow::Error::new(e).context(format!("cannot convert {}", input.display())),
        ),
    })?;
    super::finish(out)?;
    eprintln!(
        "wrote {}: the {format} telemetry as Gyroflow track {} with {} messages ({} bytes) for {} video frames; the video's samples as they were; {} bytes in all",
        output.display(),
        report.track_id,
        report.samples,
        report.telemetry_bytes,
        report.video_frames,
        report.output_bytes,
    );
    Ok(())
}
