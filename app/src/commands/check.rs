//! `gyrolens check`: the conformance checker.

use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::PathBuf;

use gyrolens_core::check::{self, Options, RULES, Severity, batch, rule_for};
use gyrolens_core::clip::Clip;
use gyrolens_core::verify::findings;
use gyrolens_core::verify::pipeline::{VerifySettings, default_sampled_windows};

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
    /// Files or folders to check (required unless listing rules).
    pub files: &'a [PathBuf],
    /// Files checked at once in a batch.
    pub jobs: Option<usize>,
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
            CheckFormat::Junit => {
                return Err(Failure::Usage(anyhow::anyhow!(
                    "--format junit is for checking files"
                )));
            }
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
    if args.files.is_empty() {
        return Err(Failure::Usage(anyhow::anyhow!(
            "gyrolens check needs a FILE (or --rules)"
        )));
    }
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
    let file = match args.files {
        [one] if !one.is_dir() && args.format != CheckFormat::Junit => one.as_path(),
        many => return run_batch(many, args, &options, out),
    };
    let size = std::fs::metadata(file)
        .map_err(|e| Failure::Usage(anyhow::anyhow!("cannot read {}: {e}", file.display())))?
        .len();
    let mut reporter = Reporter::new("decoding");
    let read = Clip::open(file, &mut |p| reporter.update(p));
    drop(reporter);
    let report = match &read {
        Ok(clip) if args.optical => {
            // A long clip is checked over sampled windows, as `verify` does.
            let settings = VerifySettings {
                sampled_windows: default_sampled_windows(clip.frames.len().saturating_sub(1)),
                ..VerifySettings::default()
            };
            let verified = super::verify::measure(file, clip, settings);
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

/// Checks many files (folders walked for clips) on `--jobs` workers, prints
/// each file's line as it finishes on standard error, then the summary table
/// (or JSON, or JUnit XML) on standard output; exit 1 when any file fails.
fn run_batch(
    paths: &[PathBuf],
    args: &CheckArgs<'_>,
    options: &Options,
    mut out: super::Output,
) -> Result<(), Failure> {
    if args.optical {
        return Err(Failure::Usage(anyhow::anyhow!(
            "--optical checks one file at a time"
        )));
    }
    let files = batch::collect_files(paths);
    if files.is_empty() {
        return Err(Failure::Usage(anyhow::anyhow!(
            "no clips (.mp4, .mov, .m4v, .insv) under {}",
            paths
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let jobs = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    if jobs == 0 {
        return Err(Failure::Usage(anyhow::anyhow!("--jobs takes 1 or more")));
    }
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let finished = std::sync::atomic::AtomicUsize::new(0);
    let entries = batch::check_many(&files, options, jobs, &|entry| {
        let n = finished.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        if progress {
            eprint!("\r\x1b[K[{n}/{}] {}", files.len(), entry.file);
        }
    });
    if progress {
        eprint!("\r\x1b[K");
    }
    let text = match args.format {
        CheckFormat::Json => {
            let reports: Vec<&check::Report> = entries.iter().map(|e| &e.report).collect();
            serde_json::to_string_pretty(&serde_json::json!({
                "files": entries.len(),
                "failed": entries.iter().filter(|e| e.failed(args.strict)).count(),
                "summary": entries.iter().map(|e| serde_json::json!({
                    "file": e.file, "errors": e.errors, "warnings": e.warnings,
                    "infos": e.infos, "worst_code": e.worst_code,
                })).collect::<Vec<_>>(),
                "reports": reports,
            }))? + "\n"
        }
        CheckFormat::Junit => batch::junit_xml(&entries, args.strict),
        _ => summary_table(&entries, args.strict),
    };
    written(out.write_all(text.as_bytes()))?;
    finish(out)?;
    if entries.iter().any(|e| e.failed(args.strict)) {
        Err(Failure::Silent(1))
    } else {
        Ok(())
    }
}

/// One line per file (errors, warnings, worst code), then the totals.
fn summary_table(entries: &[batch::BatchEntry], strict: bool) -> String {
    let width = entries
        .iter()
        .map(|e| e.file.chars().count())
        .max()
        .unwrap_or(4)
        .max(4);
    let mut text = format!(
        "{:<width$}  {:>6}  {:>8}  worst\n",
        "file", "errors", "warnings"
    );
    for e in entries {
        text += &format!(
            "{:<width$}  {:>6}  {:>8}  {}\n",
            e.file,
            e.errors,
            e.warnings,
            e.worst_code.unwrap_or("-")
        );
    }
    let failed = entries.iter().filter(|e| e.failed(strict)).count();
    text += &format!(
        "\n{} files: {} failed, {} passed\n",
        entries.len(),
        failed,
        entries.len() - failed
    );
    text
}
