//! Progress bars for long decodes, shown only when standard error is a terminal.

use std::io::IsTerminal as _;

use gyrolens_core::clip::Progress;
use indicatif::{ProgressBar, ProgressStyle};

/// A progress reporter: a bar on a terminal, nothing when piped.
pub struct Reporter {
    bar: Option<ProgressBar>,
}

impl Reporter {
    /// A reporter for decoding samples of `what`.
    pub fn new(what: &str) -> Self {
        Self::with_unit(what, "samples")
    }

    /// A reporter for `what`, counting `unit`.
    pub fn with_unit(what: &str, unit: &str) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(0);
            let template = format!("{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit} ({{eta}})");
            bar.set_style(
                ProgressStyle::with_template(&template)
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            bar.set_message(what.to_owned());
            bar
        });
        Self { bar }
    }

    /// Updates the bar.
    pub fn update(&mut self, p: Progress) {
        self.count(p.done, p.total);
    }

    /// Sets the bar to `done` of `total`.
    pub fn count(&mut self, done: usize, total: usize) {
        if let Some(bar) = &self.bar {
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
