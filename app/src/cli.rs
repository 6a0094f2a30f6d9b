//! The command line: argument parsing, dispatch to the subcommands and the
//! app, and the exit codes.

use crate::{commands, gui};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

/// Lets a closed pipe on standard output end the program quietly, as it ends
/// other command-line tools (`gyrolens dic … | head`), with the shell's code
/// for it (141). SIGPIPE itself stays ignored (Rust's default), so that a
/// child that dies under a pipe (ffmpeg, on a folder it cannot write) is an
/// error that names what it said, not a silent end of gyrolens; only
/// `println!`'s panic on a closed standard output is turned into the exit.
fn quiet_on_closed_stdout() {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let message = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or_default();
        if message.starts_with("failed printing to stdout") && message.contains("Broken pipe") {
            std::process::exit(141);
        }
        previous(info);
    }));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mistyped_command_is_named_and_a_file_or_a_command_is_not() {
        let args = |a: &[&str]| a.iter().map(std::ffi::OsString::from).collect::<Vec<_>>();
        let m = mistyped_command(&args(&["gyrolens", "inof"])).unwrap();
        assert!(m.contains("did you mean `gyrolens info`?"), "{m}");
        let m = mistyped_command(&args(&["gyrolens", "chekc", "x.mp4"])).unwrap();
        assert!(m.contains("did you mean `gyrolens check`?"), "{m}");
        let m = mistyped_command(&args(&["gyrolens", "zzzzzzzz"])).unwrap();
        assert!(!m.contains("did you mean"), "{m}");
        assert!(mistyped_command(&args(&["gyrolens", "check", "x.mp4"])).is_none());
        assert!(mistyped_command(&args(&["gyrolens", "clip.mp4"])).is_none());
        assert!(mistyped_command(&args(&["gyrolens", "--help"])).is_none());
        assert!(mistyped_command(&args(&["gyrolens", "help"])).is_none());
        assert!(mistyped_command(&args(&["gyrolens"])).is_none());
    }
}

/// Gives the process a private runtime directory when `XDG_RUNTIME_DIR` is
/// unset or unusable: Wayland's client library, probed by the graphics stack
/// even under X11 or headless, prints "XDG_RUNTIME_DIR is invalid or not set"
/// each time it looks, and the app needs no Wayland socket to run.
fn quiet_runtime_dir() {
    let usable = std::env::var_os("XDG_RUNTIME_DIR")
        .map(PathBuf::from)
        .is_some_and(|d| d.is_absolute() && d.is_dir());
    if usable {
        return;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::{DirBuilderExt as _, MetadataExt as _};
        let dir =
            std::env::temp_dir().join(format!("gyrolens-runtime-{}", unsafe { libc::getuid() }));
        let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
        // Only a directory of our own, closed to others, will do.
        let ours = std::fs::metadata(&dir).is_ok_and(|m| {
            m.is_dir() && m.uid() == unsafe { libc::getuid() } && m.mode() & 0o077 == 0
        });
        if ours {
            // SAFETY: called first in main, before any thread exists.
            unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
        }
    }
}

/// Inspect, check, export and inject Gyroflow protobuf telemetry.
#[derive(Debug, Parser)]
#[command(name = "gyrolens", version, about, long_about = None, args_conflicts_with_subcommands = true)]
struct Cli {
    /// A clip to open in the app (default: the bundled demo clip).
    file: Option<PathBuf>,
    /// A Gyroflow lens profile to read the clip through instead of its own
    /// lens data (cameras that record none need one), or a folder of
    /// profiles whose best match for the clip is taken.
    #[arg(long, value_name = "PROFILE.json|DIR")]
    lens: Option<PathBuf>,
    #[command(subcommand)]
    command: Option<Command>,
}

/// Output format of `export`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExportFormat {
    /// One canonical-JSON `Main` message per line.
    Jsonl,
    /// One row per sample of one stream.
    Csv,
}

/// Stream selected for CSV export.
#[allow(missing_docs)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum StreamName {
    Imu,
    Quaternions,
    Ois,
    Ibis,
    Gps,
    Eis,
    Lens,
    Frames,
}

/// Output format of `check`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CheckFormat {
    /// Grouped by code, for people.
    Text,
    /// The whole report, for tools and CI.
    Json,
    /// The rule table as Markdown (with --rules).
    Markdown,
    /// JUnit XML, one test case per file, for CI systems.
    Junit,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Check files against every rule of the spec (folders: every clip in them).
    Check {
        /// The MP4/MOV files, or folders of them (checked in parallel, with a summary table).
        #[arg(required_unless_present = "rules", value_name = "FILE|DIR")]
        files: Vec<PathBuf>,
        /// Files checked at once when there are several (default: one per core).
        #[arg(long, value_name = "N")]
        jobs: Option<usize>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = CheckFormat::Text)]
        format: CheckFormat,
        /// Codes not to report (comma-separated; repeatable).
        #[arg(long, value_name = "CODE,…")]
        ignore: Vec<String>,
        /// Change a code's severity: CODE=info|warning|error (comma-separated; repeatable).
        #[arg(long, value_name = "CODE=level")]
        severity: Vec<String>,
        /// Keep at most N findings per code (the rest are counted).
        #[arg(long, default_value_t = 50, value_name = "N")]
        max_per_code: usize,
        /// Fail (exit 1) on warnings too.
        #[arg(long)]
        strict: bool,
        /// Print the rule table instead of checking a file.
        #[arg(long, conflicts_with = "files")]
        rules: bool,
        /// Also check the telemetry against the pictures (`gyrolens verify`'s
        /// measurement, as OPTICAL_* findings).
        #[arg(long)]
        optical: bool,
    },
    /// Summarize a clip: camera, lens, clip, streams with measured rates, video, errors.
    Info {
        /// The MP4/MOV file.
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Export telemetry as JSONL (all messages) or CSV (one stream).
    Export {
        /// The MP4/MOV file.
        file: PathBuf,
        /// Output format.
        #[arg(long, value_enum)]
        format: ExportFormat,
        /// Stream for CSV (default: imu).
        #[arg(long, value_enum)]
        stream: Option<StreamName>,
        /// Only these video frames, 1-based and inclusive: A-B.
        #[arg(long, value_name = "A-B")]
        frames: Option<String>,
        /// Only from this time on, s since the first frame.
        #[arg(long)]
        from: Option<f64>,
        /// Only up to this time, s since the first frame.
        #[arg(long)]
        to: Option<f64>,
        /// Output file (default: standard output).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Mux JSONL telemetry into a video as a spec-conforming `meta`/`gyrf` track.
    Inject {
        /// The input video.
        #[arg(long)]
        video: PathBuf,
        /// JSONL telemetry, one `Main` per line (`-` for standard input).
        #[arg(long)]
        telemetry: PathBuf,
        /// The output file.
        #[arg(short, long)]
        output: PathBuf,
        /// Write even when the message count differs from the video's frame count.
        #[arg(long)]
        force: bool,
        /// Replace the video's telemetry track instead of refusing.
        #[arg(long)]
        replace: bool,
    },
    /// Write a camera's own telemetry (GoPro GPMF, Sony, Insta360, DJI, …)
    /// into the same file as a Gyroflow-protobuf track, the video untouched.
    Convert {
        /// The camera's file.
        input: PathBuf,
        /// The output file.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Rebuild a readable movie from a recording cut short (no or a cut moov):
    /// the telemetry always, the video (H.264, HEVC) and its AAC audio when a
    /// good recording gives their setup.
    Recover {
        /// The damaged recording.
        input: PathBuf,
        /// A complete recording from the same camera and mode (its H.264 or HEVC
        /// setup, and its AAC audio's).
        #[arg(long)]
        reference: Option<PathBuf>,
        /// The output file.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Print the ISO-BMFF box tree with offsets, sizes and key fields.
    Boxes {
        /// The file.
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Lens models: show, refit, export as a Gyroflow profile, compare.
    Lens {
        #[command(subcommand)]
        command: LensCommand,
    },
    /// Remap a picture (PNG or JPEG) to a pinhole camera through a lens, or
    /// a clip's whole video through its own lens data, frame by frame.
    Undistort {
        /// A Gyroflow lens profile.
        #[arg(long, conflicts_with = "clip", required_unless_present = "clip")]
        lens: Option<PathBuf>,
        /// A clip whose lens data to use (without INPUT: whose video to undistort).
        #[arg(long)]
        clip: Option<PathBuf>,
        /// 1-based frame of the clip whose lens a picture is undistorted with.
        #[arg(long, default_value_t = 1)]
        frame: usize,
        /// With a clip and no INPUT: the frames, 1-based and inclusive, A-B.
        #[arg(long, value_name = "A-B", requires = "clip", conflicts_with = "input")]
        frames: Option<String>,
        /// The input picture, PNG or JPEG (without it: the clip's video).
        #[arg(required_unless_present = "clip")]
        input: Option<PathBuf>,
        /// The output: a PNG for a picture; an .mp4 or a folder (ending in /) for a clip.
        #[arg(short, long)]
        output: PathBuf,
        /// Divide the output focal length by this (1 = the source's own camera matrix).
        #[arg(long, default_value_t = 1.0)]
        fov: f64,
        /// Draw a straight grid over the output.
        #[arg(long)]
        grid: bool,
        /// The largest picture decoded, in megapixels (a picture whose header
        /// claims more is refused before it is decoded).
        #[arg(long, value_name = "MEGAPIXELS", default_value = "100", value_parser = commands::parse_pixel_limit)]
        max_pixels: gyrolens_core::images::limits::PixelLimit,
    },
    /// Render a view of the app headlessly to a PNG.
    Screenshot {
        /// A clip (default: the bundled demo clip).
        file: Option<PathBuf>,
        /// Which view.
        #[arg(long, value_enum, default_value_t = gui::screenshot::View::Overview)]
        view: gui::screenshot::View,
        /// 1-based frame to select.
        #[arg(long, default_value_t = 10)]
        frame: usize,
        /// The PNG to write.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Sub-pixel displacements between two images (or two frames of a clip), each with its σ.
    Dic(Box<commands::dic::DicArgs>),
    /// The telemetry against the pixels: the gyro's time offset with its σ, and the IMU axes among all 48.
    Verify(Box<commands::verify::VerifyArgs>),
    /// A corrected copy of a clip: the video's bytes as they were, the
    /// telemetry restamped, set and scaled as flags or a verify report say.
    Fix(Box<commands::fix::FixArgs>),
    /// Calibrate a lens from a chessboard in a video or a folder of stills: the
    /// views chosen, the lens fitted with its uncertainty and cross-validated,
    /// a Gyroflow lens profile written.
    Calibrate(Box<commands::calibrate::CalibrateArgs>),
    /// Stabilize a clip through its telemetry (locked or smoothed) into a video or PNGs,
    /// with the residual motion of each frame: what is left shows what the telemetry gets wrong.
    Stabilize(Box<commands::stabilize::StabilizeArgs>),
    /// Render a ground-truth clip: the video a known motion, lens and rolling shutter
    /// record, with the telemetry of the same truth (faults planted on request).
    Render(Box<commands::render::RenderArgs>),
    /// Synthesize plausible telemetry as JSONL.
    Synth {
        /// Number of frames.
        #[arg(long, default_value_t = 90)]
        frames: usize,
        /// Frame rate.
        #[arg(long, default_value_t = 30.0)]
        fps: f64,
        /// Frame width in px.
        #[arg(long, default_value_t = 640)]
        width: u32,
        /// Frame height in px.
        #[arg(long, default_value_t = 360)]
        height: u32,
        /// Output file (default: standard output).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
}

/// Options of a refit.
#[derive(Debug, clap::Args)]
struct FitOptions {
    /// Target model: generic, fisheye, poly3, poly5, ptlens.
    #[arg(long)]
    to: Option<String>,
    /// GenericPolynomial terms: 1–12 or auto.
    #[arg(long, requires = "to")]
    terms: Option<String>,
    /// Worst residual allowed by auto, px.
    #[arg(long, requires = "to")]
    tolerance: Option<f64>,
    /// Fit rays up to this angle, degrees (default: the image corners).
    #[arg(long, requires = "to")]
    max_angle: Option<f64>,
}

impl FitOptions {
    /// The refit asked for, if `--to` was given.
    fn args(&self) -> Option<commands::lens::FitArgs<'_>> {
        Some(commands::lens::FitArgs {
            to: self.to.as_deref()?,
            terms: self.terms.as_deref(),
            tolerance: self.tolerance,
            max_angle: self.max_angle,
        })
    }
}

#[derive(Debug, Subcommand)]
enum LensCommand {
    /// A lens of a clip (at a frame) or of a profile: model, intrinsics, field of view, normalization.
    Show {
        /// A clip or a Gyroflow profile (.json).
        file: PathBuf,
        /// 1-based frame of a clip.
        #[arg(long, default_value_t = 1)]
        frame: usize,
        /// Read a profile's camera matrix as written, not as Gyroflow applies it.
        #[arg(long)]
        as_written: bool,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Refit a lens into another model and show the residuals.
    #[command(mut_arg("to", |a| a.required(true)))]
    Fit {
        /// A clip or a Gyroflow profile (.json).
        file: PathBuf,
        /// 1-based frame of a clip.
        #[arg(long, default_value_t = 1)]
        frame: usize,
        #[command(flatten)]
        fit: FitOptions,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Write a Gyroflow lens profile, refit first with --to.
    Export {
        /// A clip or a Gyroflow profile (.json).
        file: PathBuf,
        /// 1-based frame of a clip.
        #[arg(long, default_value_t = 1)]
        frame: usize,
        /// The refit, when --to is given (no refit without it).
        #[command(flatten)]
        fit: FitOptions,
        /// The lens's focal length, mm, written into the profile (Gyroflow uses it).
        #[arg(long, value_name = "MM")]
        focal_length: Option<f64>,
        /// Write a refit that misses its tolerance or is not monotonic.
        #[arg(long)]
        force: bool,
        /// The profile to write.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Rank a library's lens profiles for a clip: by brand, model, size and
    /// aspect, frame rate and lens mode, each with its reasons.
    Match {
        /// The clip.
        clip: PathBuf,
        /// The folder of Gyroflow lens profiles (searched with its subfolders).
        #[arg(long, value_name = "DIR")]
        library: PathBuf,
        /// How many to print.
        #[arg(long, default_value_t = 10)]
        top: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// How far two lenses' projections differ over the image.
    Diff {
        /// Lens A: a clip or a profile.
        a: PathBuf,
        /// Lens B: a clip or a profile.
        b: PathBuf,
        /// 1-based frame for clips.
        #[arg(long, default_value_t = 1)]
        frame: usize,
        /// Write a heat map of the difference.
        #[arg(long)]
        png: Option<PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

/// How a command failed, which decides the exit code.
#[derive(Debug)]
pub enum Failure {
    /// The file is unreadable as a clip (exit 1).
    Unreadable(anyhow::Error),
    /// Usage or I/O error (exit 2).
    Usage(anyhow::Error),
    /// Already reported on standard output; exit with this code.
    Silent(u8),
}

impl Failure {
    /// The error behind the failure, as words.
    pub fn message(&self) -> String {
        match self {
            Failure::Unreadable(e) | Failure::Usage(e) => format!("{e:#}"),
            Failure::Silent(code) => format!("failed (exit {code})"),
        }
    }
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure::Usage(e.into())
    }
}

fn run_lens(command: LensCommand) -> Result<(), Failure> {
    use commands::lens::{diff, export, fit, matches, show};
    match command {
        LensCommand::Show {
            file,
            frame,
            as_written,
            json,
        } => show(&file, frame, as_written, json),
        LensCommand::Fit {
            file,
            frame,
            fit: f,
            json,
        } => {
            // clap makes --to required here.
            let args = f
                .args()
                .ok_or_else(|| Failure::Usage(anyhow::anyhow!("lens fit needs --to")))?;
            fit(&file, frame, &args, json)
        }
        LensCommand::Export {
            file,
            frame,
            fit: f,
            focal_length,
            force,
            output,
        } => export(
            &file,
            frame,
            f.args().as_ref(),
            commands::lens::ExportOptions {
                focal_length_mm: focal_length,
                force,
            },
            &output,
        ),
        LensCommand::Match {
            clip,
            library,
            top,
            json,
        } => matches(&clip, &library, top, json),
        LensCommand::Diff {
            a,
            b,
            frame,
            png,
            json,
        } => diff(&a, &b, frame, png.as_deref(), json),
    }
}

/// When the first argument is no file and looks like a mistyped command
/// (`gyrolens inof`), what to say instead of opening the app on it.
fn mistyped_command(args: &[std::ffi::OsString]) -> Option<String> {
    use clap::CommandFactory as _;
    let word = args.get(1)?.to_str()?;
    let looks_like_a_command = !word.is_empty()
        && !word.starts_with('-')
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if !looks_like_a_command || std::path::Path::new(word).exists() {
        return None;
    }
    let command = Cli::command();
    let names: Vec<&str> = command.get_subcommands().map(|c| c.get_name()).collect();
    if names.contains(&word) || word == "help" {
        return None;
    }
    let best = names
        .iter()
        .map(|n| (strsim::osa_distance(word, n), *n))
        .min()
        .filter(|(d, n)| *d <= 2.max(n.len() / 3));
    Some(match best {
        Some((_, name)) => format!(
            "gyrolens: no such command or file: {word:?}; did you mean `gyrolens {name}`? (`gyrolens --help` lists the commands)"
        ),
        None => format!(
            "gyrolens: no such command or file: {word:?} (`gyrolens --help` lists the commands)"
        ),
    })
}

/// Ctrl-C, SIGTERM and SIGHUP end gyrolens with exit 130 after removing the
/// half-written files of its outputs (destructors do not run on a signal).
fn clean_up_on_signals() {
    let installed = ctrlc::set_handler(|| {
        gyrolens_core::partial::remove_unfinished();
        eprintln!("gyrolens: interrupted; the unfinished outputs were removed");
        std::process::exit(130);
    });
    if let Err(e) = installed {
        eprintln!(
            "gyrolens: cannot watch for Ctrl-C ({e}): an interrupted write may leave a hidden partial file"
        );
    }
}

/// Parses the command line and runs it.
pub fn main() -> ExitCode {
    quiet_on_closed_stdout();
    clean_up_on_signals();
    quiet_runtime_dir();
    let args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    if let Some(message) = mistyped_command(&args) {
        eprintln!("{message}");
        return ExitCode::from(2);
    }
    let cli = Cli::parse_from(args);
    let Some(command) = cli.command else {
        return finish(gui::run(cli.file, cli.lens));
    };
    let result = match command {
        Command::Check {
            files,
            jobs,
            format,
            ignore,
            severity,
            max_per_code,
            strict,
            rules,
            optical,
        } => commands::check::run(&commands::check::CheckArgs {
            files: &files,
            jobs,
            format,
            ignore: &ignore,
            severity: &severity,
            max_per_code,
            strict,
            rules,
            optical,
        }),
        Command::Info { file, json } => commands::info::run(&file, json),
        Command::Export {
            file,
            format,
            stream,
            frames,
            from,
            to,
            output,
        } => commands::export::run(&commands::export::ExportArgs {
            file: &file,
            format,
            stream,
            frames: frames.as_deref(),
            from,
            to,
            out_path: output.as_deref(),
        }),
        Command::Convert { input, output } => commands::convert::run(&input, &output),
        Command::Inject {
            video,
            telemetry,
            output,
            force,
            replace,
        } => commands::inject::run(
            &video,
            &telemetry,
            &output,
            gyrolens_core::container::InjectOptions { force, replace },
        ),
        Command::Recover {
            input,
            reference,
            output,
        } => commands::recover::run(&input, reference.as_deref(), &output),
        Command::Boxes { file, json } => commands::boxes::run(&file, json),
        Command::Lens { command } => run_lens(command),
        Command::Undistort {
            lens,
            clip,
            frame,
            frames,
            input,
            output,
            fov,
            grid,
            max_pixels,
        } => match (input, clip.as_ref().filter(|_| lens.is_none())) {
            (None, Some(clip)) => {
                commands::lens::run_undistort_clip(clip, frames.as_deref(), &output, fov, grid)
            }
            (input, _) => {
                let source = lens.or(clip).unwrap_or_default();
                let input = input.unwrap_or_default();
                commands::lens::load(&source, frame).and_then(|l| {
                    commands::lens::run_undistort(
                        &l, &input, &output, fov, grid, &source, max_pixels,
                    )
                })
            }
        },
        Command::Screenshot {
            file,
            view,
            frame,
            output,
        } => {
            let inputs: Vec<&std::path::Path> = file.iter().map(|p| p.as_path()).collect();
            let source = file.clone().map_or(
                gui::state::document::Source::Demo,
                gui::state::document::Source::File,
            );
            commands::refuse_overwriting(&output, &inputs)
                .and_then(|()| {
                    gui::screenshot::screenshot(source, view, frame.saturating_sub(1)).map_err(
                        |e| Failure::Usage(anyhow::anyhow!("cannot render the {view:?} view: {e}")),
                    )
                })
                .and_then(|image| commands::write_file(&output, &image.encode_png(), &inputs))
        }
        Command::Render(args) => commands::render::run(&args),
        Command::Dic(args) => commands::dic::run(&args),
        Command::Verify(args) => commands::verify::run(&args),
        Command::Fix(args) => commands::fix::run(&args),
        Command::Calibrate(args) => commands::calibrate::run(&args),
        Command::Stabilize(args) => commands::stabilize::run(&args),
        Command::Synth {
            frames,
            fps,
            width,
            height,
            output,
        } => commands::synth::run(frames, fps, width, height, output.as_deref()),
    };
    finish(result)
}

/// The exit code of a command's result, printing its error.
fn finish(result: Result<(), Failure>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Unreadable(e)) => {
            eprintln!("gyrolens: {e:#}");
            ExitCode::from(1)
        }
        Err(Failure::Usage(e)) => {
            eprintln!("gyrolens: {e:#}");
            ExitCode::from(2)
        }
        Err(Failure::Silent(code)) => ExitCode::from(code),
    }
}
