//! The one place colours are chosen: severity words in terminal output.

use std::io::IsTerminal as _;

use gyrolens_core::check::Severity;

/// Whether standard output takes colour (a terminal, and `NO_COLOR` unset).
pub fn colour_on_stdout() -> bool {
    std::io::stdout().is_terminal() && std::env::var_os("NO_COLOR").is_none()
}

/// Wraps `text` in the ANSI colour of `severity`.
pub fn paint(severity: Severity, text: &str) -> String {
    let code = match severity {
        Severity::Error => "1;31",
        Severity::Warning => "1;33",
        Severity::Info => "1;36",
    };
    format!("\x1b[{code}m{text}\x1b[0m")
}
