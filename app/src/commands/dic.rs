//! `gyrolens dic`: sub-pixel displacements between two images (PNG or JPEG
//! stills, or two frames of a clip) on a grid or at given points, each with its
//! σ, or the reason it was rejected.

use std::path::Path;

use anyhow::{Context as _, anyhow};
use gyrolens_core::clip::Clip;
use gyrolens_core::dic::draw::field_image;
use gyrolens_core::dic::field::{FieldPoint, grid_points, match_field};
use gyrolens_core::dic::matcher::{Prepared, Settings, SubPixel};
use gyrolens_core::dic::peak::Quadratic;
use gyrolens_core::dic::surface::Normalization;
use gyrolens_core::images::gray::GrayImage;
use gyrolens_core::images::limits::PixelLimit;
use gyrolens_core::media::still::read_still;

use crate::Failure;

/// The sub-pixel method asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// Gauss–Newton on the interpolated intensities (the default).
    Refined,
    /// The six-term quadratic fitted to the correlation peak.
    Quadratic,
    /// The thesis's five-term quadratic (eq. 8.1).
    Quadratic5,
}

/// What `gyrolens dic` was asked.
#[derive(Debug, clap::Args)]
pub struct DicArgs {
    /// Image A (PNG or JPEG), or a clip with --frames.
    pub a: std::path::PathBuf,
    /// Image B (PNG or JPEG); not with --frames.
    pub b: Option<std::path::PathBuf>,
    /// Two 1-based frames of the clip, e.g. 10,11.
    #[arg(long, value_delimiter = ',', num_args = 1)]
    pub frames: Vec<usize>,
    /// Grid spacing, px.
    #[arg(long, default_value_t = 32, conflicts_with = "points")]
    pub grid: usize,
    /// A file of points, one "x y" per line (px in image A).
    #[arg(long)]
    pub points: Option<std::path::PathBuf>,
    /// Template side, px (odd).
    #[arg(long, default_value_t = 21)]
    pub template: usize,
    /// Search radius, px (2–256).
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u64).range(2..=256))]
    pub search: u64,
    /// Sub-pixel method.
    #[arg(long, value_enum, default_value_t = MethodArg::Refined)]
    pub method: MethodArg,
    /// The thesis's plain normalized correlation (eq. 7.6) instead of ZNCC.
    #[arg(long)]
    pub plain_ncc: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Draw the field on image B into this PNG.
    #[arg(long)]
    pub png: Option<std::path::PathBuf>,
    /// The largest picture decoded, in megapixels (a picture whose header
    /// claims more is refused before it is decoded).
    #[arg(long, value_name = "MEGAPIXELS", default_value = "100", value_parser = super::parse_pixel_limit)]
    pub max_pixels: gyrolens_core::images::limits::PixelLimit,
}

fn usage(message: String) -> Failure {
    Failure::Usage(anyhow!(message))
}

fn still(path: &Path, limit: PixelLimit) -> Result<GrayImage, Failure> {
    let img = read_still(path, limit).map_err(|e| usage(e.to_string()))?;
    Ok(GrayImage::from_rgba(&img))
}

fn frames(path: &Path, wanted: &[usize]) -> Result<(GrayImage, GrayImage), Failure> {
    let &[fa, fb] = wanted else {
        return Err(usage(format!(
            "--frames takes two frame numbers, got {}",
            wanted.len()
        )));
    };
    let clip = super::open_clip(path)?;
    let mut video = super::ClipPictures::open(path, &clip)?;
    let mut frame = |n: usize, clip: &Clip| -> Result<GrayImage, Failure> {
        let index = n
            .checked_sub(1)
            .ok_or_else(|| usage("frames are numbered from 1".into()))?;
        video
            .gray(clip, index)
            .map_err(|e| Failure::Unreadable(anyhow!("frame {n}: {e}")))
    };
    Ok((frame(fa, &clip)?, frame(fb, &clip)?))
}

fn read_points(path: &Path) -> Result<Vec<[usize; 2]>, Failure> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .map(|(i, l)| {
            let v: Vec<usize> = l
                .split([' ', ',', '\t'])
                .filter(|t| !t.is_empty())
                .map(|t| {
                    t.parse::<f64>()
                        .ok()
                        .filter(|v| *v >= 0.0)
                        .map(|v| v.round() as usize)
                })
                .collect::<Option<_>>()
                .ok_or_else(|| {
                    usage(format!(
                        "{} line {}: expected \"x y\" in px",
                        path.display(),
                        i + 1
                    ))
                })?;
            match v[..] {
                [x, y] => Ok([x, y]),
                _ => Err(usage(format!(
                    "{} line {}: expected two numbers",
                    path.display(),
                    i + 1
                ))),
            }
        })
        .collect()
}

/// The largest template side, px (a template is matched inside one picture).
const MAX_TEMPLATE: usize = 1001;

/// Runs the command.
pub fn run(args: &DicArgs) -> Result<(), Failure> {
    if args.template < 5 || args.template > MAX_TEMPLATE || args.template.is_multiple_of(2) {
        return Err(usage(format!(
            "--template must be odd, from 5 to {MAX_TEMPLATE} px, got {}",
            args.template
        )));
    }
    if args.grid == 0 {
        return Err(usage("--grid must be at least 1 px".into()));
    }
    if let Some(png) = &args.png {
        let inputs: Vec<&Path> = [
            Some(args.a.as_path()),
            args.b.as_deref(),
            args.points.as_deref(),
        ]
        .into_iter()
        .flatten()
        .collect();
        super::refuse_overwriting(png, &inputs)?;
    }
    let (a, b) = match (&args.b, args.frames.is_empty()) {
        (Some(b), true) => (still(&args.a, args.max_pixels)?, still(b, args.max_pixels)?),
        (None, false) => frames(&args.a, &args.frames)?,
        (Some(_), false) => return Err(usage("give image B or --frames, not both".into())),
        (None, true) => {
            return Err(usage(
                "give image B, or two frames of a clip with --frames".into(),
            ));
        }
    };
    if (a.width, a.height) != (b.width, b.height) {
        return Err(usage(format!(
            "the images differ in size: {}×{} and {}×{}",
            a.width, a.height, b.width, b.height
        )));
    }
    let settings = Settings {
        template: args.template,
        search: args.search as usize,
        normalization: if args.plain_ncc {
            Normalization::Plain
        } else {
            Normalization::ZeroMean
        },
        sub_pixel: match args.method {
            MethodArg::Refined => SubPixel::Refined,
            MethodArg::Quadratic => SubPixel::Quadratic(Quadratic::SixTerm),
            MethodArg::Quadratic5 => SubPixel::Quadratic(Quadratic::FiveTerm),
        },
        ..Settings::default()
    };
    let points = match &args.points {
        Some(p) => read_points(p)?,
        None => grid_points(a.width, a.height, args.grid, &settings),
    };
    let (a, b) = (Prepared::new(a), Prepared::new(b));
    let start = std::time::Instant::now();
    let field = match_field(&a, &b, &points, |_| [0, 0], &settings);
    let elapsed = start.elapsed().as_secs_f64();
    if let Some(png) = &args.png {
        super::write_file(
            png,
            &field_image(&b.image, &field, 10.0, 0.1).encode_png(),
            &[],
        )?;
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json(&field)).unwrap_or_default()
        );
    } else {
        print_text(&field, elapsed);
    }
    Ok(())
}

fn json(field: &[FieldPoint]) -> serde_json::Value {
    serde_json::Value::Array(
        field
            .iter()
            .map(|f| match &f.result {
                Ok(m) => serde_json::json!({
                    "x": f.point[0], "y": f.point[1],
                    "dx": m.displacement[0], "dy": m.displacement[1],
                    "covariance": m.covariance, "sigma": m.sigma,
                    "correlation": m.correlation,
                    "peak_ratio": if m.peak_ratio.is_finite() { serde_json::json!(m.peak_ratio) } else { serde_json::Value::Null },
                    "texture": m.texture,
                }),
                Err(e) => serde_json::json!({ "x": f.point[0], "y": f.point[1], "rejected": e.to_string() }),
            })
            .collect(),
    )
}

fn print_text(field: &[FieldPoint], elapsed: f64) {
    let matched = field.iter().filter(|f| f.result.is_ok()).count();
    println!(
        "{matched} of {} points matched in {:.1} ms ({:.0} matches/s)",
        field.len(),
        elapsed * 1e3,
        field.len() as f64 / elapsed.max(1e-9)
    );
    println!(
        "{:>6} {:>6} {:>9} {:>9} {:>8} {:>8} {:>6} {:>6} {:>8}",
        "x", "y", "dx px", "dy px", "σx px", "σy px", "zncc", "ratio", "texture"
    );
    for f in field {
        match &f.result {
            Ok(m) => println!(
                "{:>6} {:>6} {:>9.4} {:>9.4} {:>8.4} {:>8.4} {:>6.3} {:>6.2} {:>8.1}",
                f.point[0],
                f.point[1],
                m.displacement[0],
                m.displacement[1],
                m.sigma[0],
                m.sigma[1],
                m.correlation,
                m.peak_ratio,
                m.texture
            ),
            Err(e) => println!("{:>6} {:>6} rejected: {e}", f.point[0], f.point[1]),
        }
    }
}
