//! `gyrolens check`: the conformance checker.

use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::Path;

use gyrolens_core::check::{self, Options, RULES, Severity, rule_for};
use gyrolens_core::clip::Clip;
use gyrolens_core::verify::clip::VerifySettings;
use gyrolens_core::verify::findings;

use super::{finish, output, written};
use crate::progress::Reporter;
use crate::{CheckFormat, Failure, theme};

/// Parses `--severity CODE=level` entries.
fn severity_overrides(entries: &[String]) -> Result<BTreeMap<String, Severity>, Failure> {
    let mut out = BTreeMap::new();
    for entry in entries
        .iter()
        .flat_map(|e| e.split(','))
        .filter(|e| !e.is_empty())
    {
        let (code, level) = entry.split_once('=').ok_or_else(|| {
            Failure::Usage(anyhow::anyhow!(
                "--severity takes CODE=level, got {entry:?}"
            ))
        })?;
        known(code)?;
        let level = level
            .parse()
            .map_err(|e: String| Failure::Usage(anyhow::anyhow!(e)))?;
        out.insert(code.to_owned(), level);
    }
    Ok(out)
}

fn known(code: &str) -> Result<(), Failure> {
    match rule_for(code) {
        Some(_) => Ok(()),
        None => Err(Failure::Usage(anyhow::anyhow!(
            "unknown rule code {code:?} (see gyrolens check --rules)"
        ))),
    }
}

/// The settings of one `check` run.
pub struct CheckArgs<'a> {
    /// File to check (required unless listing rules).
    pub file: Option<&'a Path>,
    /// Output format.
    pub format: CheckFormat,
    /// Codes to ignore (comma lists allowed).
    pub ignore: &'a [String],
    /// Severity overrides.
    pub severity: &'a [String],
    /// Per-code cap.
    pub max_per_code: usize,
    /// Fail on warnings too.
    pub strict: bool,
    /// Print the rule table instead.
    pub rules: bool,
    /// Add the optical check's findings.
    pub optical: bool,
}

/// Runs the checker or prints the rule table.
pub fn run(args: &CheckArgs<'_>) -> Result<(), Failure> {
    let mut out = output(None, &[])?;
    if args.rules {
        let text = match args.format {
            CheckFormat::Markdown => check::rules::markdown(),
            CheckFormat::Json => serde_json::to_string_pretty(RULES)? + "\n",
            CheckFormat::Text => RULES
                .iter()
                .map(|r| {
                    format!(
                        "{:<34} {:<8} {}\n{:<43} spec: {}\n",
                        r.code, r.severity, r.checks, "", r.spec
                    )
                })
                .collect(),
        };
        written(out.write_all(text.as_bytes()))?;
        return finish(out);
    }
    let Some(file) = args.file else {
        return Err(Failure::Usage(anyhow::anyhow!(
            "gyrolens check needs a FILE (or --rules)"
        )));
    };
    if args.format == CheckFormat::Markdown {
        return Err(Failure::Usage(anyhow::anyhow!(
            "--format markdown is for --rules"
        )));
    }
    let ignore: Vec<String> = args
        .ignore
        .iter()
        .flat_map(|e| e.split(','))
        .filter(|c| !c.is_empty())
        .map(str::to_owned)
        .collect();
    for code in &ignore {
        known(code)?;
    }
    let options = Options {
        ignore,
        severity: severity_overrides(args.severity)?,
        max_per_code: args.max_per_code,
    };
    let size = std::fs::metadata(file)
        .map_err(|e| Failure::Usage(anyhow::anyhow!("cannot read {}: {e}", file.display())))?
        .len();
    let mut reporter = Reporter::new("decoding");
    let read = Clip::open(file, &mut |p| reporter.update(p));
    drop(reporter);
    let report = match &read {
        Ok(clip) if args.optical => {
            let verified = super::verify::measure(file, clip, VerifySettings::default());
            let outcome = verified.as_ref().map_err(Failure::message);
            check::check_clip_and(clip, &options, |sink| {
                findings::emit(outcome.as_ref().copied().map_err(String::as_str), sink)
            })
        }
        _ => check::check_read(&file.display().to_string(), size, &read, &options),
    };
    let text = match args.format {
        CheckFormat::Json => check::report_json(&report) + "\n",
        _ => {
            let colour = theme::colour_on_stdout();
            check::render_text(&report, &|s, t| {
                if colour {
                    theme::paint(s, t)
                } else {
                    t.to_owned()
                }
            })
        }
    };
    written(out.write_all(text.as_bytes()))?;
    finish(out)?;
    let failed =
        report.count(Severity::Error) > 0 || (args.strict && report.count(Severity::Warning) > 0);
    if failed {
        Err(Failure::Silent(1))
    } else {
        Ok(())
    }
}
