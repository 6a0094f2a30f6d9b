//! Progress bars for long decodes, shown only when standard error is a terminal.

use std::io::IsTerminal as _;

use gyrolens_core::clip::Progress;
use indicatif::{ProgressBar, ProgressStyle};

/// A progress reporter: a bar on a terminal, nothing when piped. The bar
/// appears with the first count that has a total, never as an empty "0/0".
pub struct Reporter {
    bar: Option<ProgressBar>,
    label: Option<(String, String)>,
}

impl Reporter {
    /// A reporter for decoding samples of `what`.
    pub fn new(what: &str) -> Self {
        Self::with_unit(what, "samples")
    }

    /// A reporter for `what`, counting `unit`.
    pub fn with_unit(what: &str, unit: &str) -> Self {
        Self {
            bar: None,
            label: std::io::stderr()
                .is_terminal()
                .then(|| (what.to_owned(), unit.to_owned())),
        }
    }

    /// The bar, made on first use.
    fn bar(&mut self, total: u64) -> Option<&ProgressBar> {
        if self.bar.is_none() {
            let (what, unit) = self.label.as_ref()?;
            let bar = ProgressBar::new(total);
            let template = format!("{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit} ({{eta}})");
            bar.set_style(
                ProgressStyle::with_template(&template)
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            bar.set_message(what.clone());
            self.bar = Some(bar);
        }
        self.bar.as_ref()
    }

    /// Updates the bar.
    pub fn update(&mut self, p: Progress) {
        self.count(p.done, p.total);
    }

    /// Sets the bar to `done` of `total`.
    pub fn count(&mut self, done: usize, total: usize) {
        if total == 0 {
            return;
        }
        if let Some(bar) = self.bar(total as u64) {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        }
    }
}

impl Drop for Reporter {
    fn drop(&mut self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
