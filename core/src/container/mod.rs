//! The ISO-BMFF container: the box tree, the movie and its tracks, the
//! telemetry track, and the writer that adds one.

pub mod dump;
pub mod movie;
pub mod recover;
pub mod sniff;
pub mod telemetry;
pub mod track;
pub mod tree;
pub mod writer;

pub use movie::{ContainerProblem, Movie};
pub use telemetry::{DiscoveryRule, TelemetryCandidate, find_telemetry_tracks};
pub use track::{Edit, SampleEntryInfo, SampleRef, Track};
pub use tree::{BoxNode, BoxTree, FourCc};
pub use writer::{
    InjectOptions, InjectReport, SampleTiming, WriteError, inject, inject_with, telemetry_only_mp4,
};
