//! Finding the Gyroflow telemetry track among a movie's tracks.

use serde::Serialize;

use super::movie::Movie;
use super::track::Track;
use crate::schema::MAGIC_STRING;
use crate::source::ByteSource;

/// Which rule identified a telemetry track, strongest first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DiscoveryRule {
    /// The spec's layout: handler `meta`, sample entry `gyrf`.
    SpecGyrf,
    /// What the upstream injector writes today: sample entry `gpmd`, handler name `GyroflowTelemetry`.
    UpstreamGpmd,
    /// Last resort: a metadata/data track whose first sample starts with the magic string.
    MagicString,
    /// No usable index: the messages were found by scanning the data.
    ScannedData,
    /// No Gyroflow telemetry: the camera's own (GoPro GPMF, Sony, …) was read
    /// by telemetry-parser and laid out as Gyroflow messages, one per video frame.
    Imported,
}

impl DiscoveryRule {
    /// A sentence saying what matched.
    pub fn describe(self) -> &'static str {
        match self {
            DiscoveryRule::SpecGyrf => {
                "handler 'meta' with sample entry 'gyrf' (the spec's layout)"
            }
            DiscoveryRule::UpstreamGpmd => {
                "sample entry 'gpmd' with handler name 'GyroflowTelemetry' (the upstream injector's layout)"
            }
            DiscoveryRule::MagicString => {
                "first sample starts with the magic string 'GyroflowProtobuf' (no standard marking)"
            }
            DiscoveryRule::ScannedData => {
                "scanning the data for messages starting with the magic string (the index was unusable)"
            }
            DiscoveryRule::Imported => {
                "the camera's own telemetry, read by telemetry-parser and laid out as Gyroflow messages (gyrolens convert writes them as a track)"
            }
        }
    }
}

/// A track that carries Gyroflow telemetry, and why we think so.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct TelemetryCandidate {
    /// Index into `Movie::tracks`.
    pub track_index: usize,
    /// The rule that matched.
    pub rule: DiscoveryRule,
}

/// How many leading bytes of a first sample are searched for the magic string.
const MAGIC_WINDOW: u64 = 64;

/// Every track that carries telemetry, strongest rule first.
pub fn find_telemetry_tracks(source: &dyn ByteSource, movie: &Movie) -> Vec<TelemetryCandidate> {
    let mut found: Vec<TelemetryCandidate> = movie
        .tracks
        .iter()
        .enumerate()
        .filter_map(|(track_index, track)| {
            rule_for(source, track).map(|rule| TelemetryCandidate { track_index, rule })
        })
        .collect();
    found.sort_by_key(|c| (c.rule, c.track_index));
    found
}

fn rule_for(source: &dyn ByteSource, track: &Track) -> Option<DiscoveryRule> {
    let entries = || track.sample_entries.iter().map(|e| e.fourcc.0);
    if &track.handler_type.0 == b"meta" && entries().any(|e| &e == b"gyrf") {
        return Some(DiscoveryRule::SpecGyrf);
    }
    if entries().any(|e| &e == b"gpmd") && track.handler_name.contains("GyroflowTelemetry") {
        return Some(DiscoveryRule::UpstreamGpmd);
    }
    let metadata_like = matches!(&track.handler_type.0, b"meta" | b"data" | b"text" | b"sbtl");
    if metadata_like && first_sample_has_magic(source, track) {
        return Some(DiscoveryRule::MagicString);
    }
    None
}

/// Whether the first sample begins like an encoded `Main` (field 1, length 16,
/// the magic) or holds the magic string within its first bytes.
fn first_sample_has_magic(source: &dyn ByteSource, track: &Track) -> bool {
    let Some(first) = track.samples.first() else {
        return false;
    };
    let len = u64::from(first.size).min(MAGIC_WINDOW);
    let Ok(head) = source.read_range(first.offset, len) else {
        return false;
    };
    head.windows(MAGIC_STRING.len())
        .any(|w| w == MAGIC_STRING.as_bytes())
}
