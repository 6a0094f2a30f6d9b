//! Telemetry the cameras write in their own formats, imported: read by
//! telemetry-parser and contained ([`contain`], [`read`]), then laid out as
//! the Gyroflow protobuf on the video's frames ([`messages`]), so that every
//! tool reads a GoPro, a Sony or a flight-controller log as it reads a
//! Gyroflow clip, and `gyrolens convert` writes the same messages as a
//! Gyroflow track.

pub mod contain;
pub mod convert;
pub mod messages;
pub mod read;
