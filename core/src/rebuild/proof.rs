//! How a reference's setup is found to fit a recording's video, and how a
//! misfit is told.

/// Access units decoded (or read) to prove that the reference's setup fits the data.
pub const PROVING_FRAMES: usize = 48;

/// How the reference's setup was found to fit the recovered video.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Proof {
    /// Its first access units decoded to pictures.
    Decoded {
        /// Pictures decoded.
        pictures: usize,
        /// Of this many access units.
        of: usize,
        /// By which decoder.
        by: &'static str,
    },
    /// Only the slices' headers could be read with it: nothing here decodes the codec.
    HeadersOnly {
        /// Access units whose headers were read.
        of: usize,
        /// Why nothing decoded them.
        why: &'static str,
    },
}

impl Proof {
    /// What was proven, for people.
    pub fn describe(&self) -> String {
        match self {
            Proof::Decoded { pictures, of, by } => {
                format!("{by} decoded {pictures} pictures from its first {of} access units")
            }
            Proof::HeadersOnly { of, why } => format!(
                "only the slice headers of its first {of} access units were read with it ({why}): \
                 the pictures are unproven"
            ),
        }
    }
}

/// The message of a reference whose setup does not fit.
pub fn unfit(why: String) -> String {
    format!("the reference's video setup does not fit this recording: {why}")
}
