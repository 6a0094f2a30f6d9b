//! Side panels that give way in narrow windows: each may take only a share
//! of the window (so the plots or the picture keep most of it), shrinks with
//! it, and can be dragged shut and open again; below [`NARROW`] the inspect
//! view keeps one side panel open, and opens both again when there is room.

use eframe::egui;

/// The narrowest a side panel gets, points.
pub const MIN_PANEL: f32 = 160.0;
/// Below this window width (points) the inspect view keeps one side panel.
pub const NARROW: f32 = 960.0;

/// `panel`, sized for a window `window` points wide in which it may take
/// `share` of the width (about `default` points when there is room).
pub fn side(panel: egui::Panel, window: f32, share: f32, default: f32) -> egui::Panel {
    let max = (window * share).max(MIN_PANEL);
    panel
        .resizable(true)
        .default_size(default.min(max))
        .size_range(MIN_PANEL..=max)
}

/// Which panel a narrow window folded away (to bring back when it widens),
/// and the panels shown last frame, kept across frames.
#[derive(Debug, Default)]
pub struct Narrowing {
    folded: Option<Side>,
    last: Option<(bool, bool)>,
}

/// A side panel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Left,
    Right,
}

impl Narrowing {
    /// Keeps one side panel open while the window (`window` points wide) is
    /// narrow: the right one folds away, or the left when the user has just
    /// opened the right; the folded one comes back when the window widens.
    pub fn update(&mut self, window: f32, show_left: &mut bool, show_right: &mut bool) {
        if window < NARROW {
            if *show_left && *show_right {
                let right_just_opened = self.last.is_some_and(|(_, right)| !right);
                if right_just_opened {
                    *show_left = false;
                    self.folded = Some(Side::Left);
                } else {
                    *show_right = false;
                    self.folded = Some(Side::Right);
                }
            }
        } else {
            match self.folded.take() {
                Some(Side::Left) => *show_left = true,
                Some(Side::Right) => *show_right = true,
                None => {}
            }
        }
        self.last = Some((*show_left, *show_right));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_narrow_window_keeps_one_side_panel_and_a_wide_one_brings_both_back() {
        let mut n = Narrowing::default();
        let (mut left, mut right) = (true, true);
        n.update(1400.0, &mut left, &mut right);
        assert!(left && right);
        n.update(800.0, &mut left, &mut right);
        assert!(left && !right, "the right folds first");
        // The user opens the right while narrow: the left gives way.
        right = true;
        n.update(800.0, &mut left, &mut right);
        assert!(!left && right);
        n.update(1200.0, &mut left, &mut right);
        assert!(left && right, "both back when there is room");
        // A panel the user closed stays closed.
        right = false;
        n.update(1200.0, &mut left, &mut right);
        n.update(800.0, &mut left, &mut right);
        n.update(1200.0, &mut left, &mut right);
        assert!(left && !right);
    }
}
