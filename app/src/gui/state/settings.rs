//! What the app remembers between runs: visible plots, panel tabs, plot
//! options and recent files. Everything else is rebuilt from the file.

use std::collections::BTreeMap;
use std::path::PathBuf;

use gyrolens_core::media::frames::DecoderPreference;
use serde::{Deserialize, Serialize};

/// The left panel's tab.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum LeftTab {
    /// Header, container and streams.
    #[default]
    Metadata,
    /// The checker's findings.
    Findings,
}

/// The right panel's tab.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum RightTab {
    /// Every field of the selected frame.
    #[default]
    Inspector,
    /// Rolling-shutter timing of the selected frame.
    RollingShutter,
}

/// The app's main view.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Mode {
    /// Metadata, findings, timelines and the frame inspector.
    #[default]
    Inspect,
    /// The undistortion preview.
    Preview,
    /// The lens-fitting workbench.
    Workbench,
    /// Sub-pixel matching between the selected frame and the next.
    Matching,
    /// The telemetry checked against the pixels.
    Optical,
}

/// How a plot's series are transformed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum Transform {
    /// As recorded.
    #[default]
    None,
    /// Per second.
    Derivative,
    /// Over seconds, from the first sample.
    Integral,
}

/// Per-plot options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct PlotOptions {
    /// Hidden plots are not drawn.
    pub hidden: bool,
    /// Derivative or integral.
    pub transform: Transform,
    /// Time offset of this stream relative to the frames, ms.
    pub offset_ms: f64,
}

/// The persisted settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    /// Options by plot id.
    pub plots: BTreeMap<String, PlotOptions>,
    /// Series overlaid on a plot, by plot id: expressions over the
    /// timelines' series ([`gyrolens_core::derived`]).
    pub overlays: BTreeMap<String, Vec<String>>,
    /// Most recent first.
    pub recent: Vec<PathBuf>,
    /// Left panel tab.
    pub left_tab: LeftTab,
    /// Right panel tab.
    pub right_tab: RightTab,
    /// Quaternions as roll/pitch/yaw instead of components.
    pub euler: bool,
    /// OIS/IBIS shifts in image pixels instead of nm.
    pub shifts_in_px: bool,
    /// Show the left panel.
    pub show_left: bool,
    /// Show the right panel.
    pub show_right: bool,
    /// The main view.
    pub mode: Mode,
    /// Which video decoder the preview uses.
    pub decoder: DecoderPreference,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            plots: BTreeMap::new(),
            overlays: BTreeMap::new(),
            recent: Vec::new(),
            left_tab: LeftTab::default(),
            right_tab: RightTab::default(),
            euler: false,
            shifts_in_px: false,
            show_left: true,
            show_right: true,
            mode: Mode::default(),
            decoder: DecoderPreference::default(),
        }
    }
}

/// How many recent files are kept.
const RECENT: usize = 10;

impl Settings {
    /// Puts `path` first in the recent files.
    pub fn remember(&mut self, path: PathBuf) {
        self.recent.retain(|p| p != &path);
        self.recent.insert(0, path);
        self.recent.truncate(RECENT);
    }

    /// The options of a plot.
    pub fn plot(&self, id: &str) -> PlotOptions {
        self.plots.get(id).copied().unwrap_or_default()
    }

    /// The options of a plot, to change.
    pub fn plot_mut(&mut self, id: &str) -> &mut PlotOptions {
        self.plots.entry(id.to_owned()).or_default()
    }
}
