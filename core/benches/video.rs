//! Frame decode time for the demo clip through each decoder: the built-in
//! H.264 decoder (all 90 frames, and one frame by seeking from its sync
//! sample) and the system ffmpeg (one frame through a pipe, as the preview
//! asks for it), when ffmpeg is on PATH; and what verify decodes of a long
//! 4K clip (32 windows of 46 frames, each by a seek, scaled to 1920 wide).
//! Run with `cargo bench -p gyrolens-core --bench video`.

use gyrolens_core::clip::Clip;
use gyrolens_core::container::{BoxTree, Movie};
use gyrolens_core::media::ffmpeg::find_ffmpeg;
use gyrolens_core::media::frames::{DecoderPreference, FrameReader};
use gyrolens_core::media::h264::{decode_frame, decode_frames};
use gyrolens_core::source::FileSource;

// Shared bench helpers; not every bench uses all of them.
#[allow(dead_code)]
mod common;

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/demo.mp4");
    let source = FileSource::open(&path).expect("demo clip");
    let movie = Movie::read(&source, &BoxTree::read(&source));
    let video = movie
        .tracks
        .iter()
        .position(|t| &t.handler_type.0 == b"vide")
        .expect("video track");
    let (all, _) = common::time(5, || {
        decode_frames(&source, &movie, video, usize::MAX).expect("decodes")
    });
    let (one, _) = common::time(11, || {
        decode_frame(&source, &movie, video, 59).expect("decodes")
    });
    let (rgba, _) = common::time(11, || {
        decode_frame(&source, &movie, video, 0)
            .expect("decodes")
            .to_rgba()
    });
    println!("demo.mp4 (640×360 H.264 High, B-frames) through rust_h264:");
    println!(
        "  all 90 frames: {:.1} ms ({:.2} ms per frame)",
        all * 1e3,
        all * 1e3 / 90.0
    );
    println!(
        "  frame 60 alone (seek from the sync sample at 30): {:.1} ms",
        one * 1e3
    );
    println!("  frame 1 alone, to RGBA: {:.2} ms", rgba * 1e3);
    let clip = Clip::open(&path, &mut |_| {}).expect("demo clip");
    // A jump: a fresh decoder seeks to the frame.
    let reader = |preference| FrameReader::open_file(&path, "avc1", preference).expect("a decoder");
    let jump = |preference: DecoderPreference, frame: usize| {
        common::time(11, || {
            reader(preference)
                .clip_frame(&clip, frame)
                .expect("decodes")
        })
        .0
    };
    // Stepping: frames 31 to 60 one after another through one decoder.
    let step = |preference: DecoderPreference| {
        let mut frames = reader(preference);
        frames.clip_frame(&clip, 30).expect("decodes");
        let start = std::time::Instant::now();
        for n in 31..=60 {
            std::hint::black_box(frames.clip_frame(&clip, n).expect("decodes"));
        }
        start.elapsed().as_secs_f64() / 30.0
    };
    println!(
        "  as the preview asks (RGBA): jump to frame 1 {:.1} ms, to frame 60 {:.1} ms; step forward {:.1} ms per frame",
        jump(DecoderPreference::BuiltIn, 0) * 1e3,
        jump(DecoderPreference::BuiltIn, 59) * 1e3,
        step(DecoderPreference::BuiltIn) * 1e3
    );
    match find_ffmpeg() {
        Some(ffmpeg) => {
            let ff = DecoderPreference::Ffmpeg;
            println!(
                "demo.mp4 through {} (PAM over a pipe; a jump starts a new process):",
                ffmpeg.display()
            );
            println!(
                "  jump to frame 1 {:.1} ms, to frame 60 {:.1} ms; step forward {:.1} ms per frame",
                jump(ff, 0) * 1e3,
                jump(ff, 59) * 1e3,
                step(ff) * 1e3
            );
        }
        None => println!("notice: ffmpeg is not on PATH; its decode time is not measured"),
    }
    if let Some(ffmpeg) = find_ffmpeg() {
        four_k_windows(&ffmpeg);
    }
}

/// What `verify` decodes of a long 4K clip: 32 windows of 46 frames spread
/// over a 60 s 3840×2160 60 fps H.264 file (a keyframe each second, as
/// cameras write), each reached by seeking, scaled to 1280 px wide by ffmpeg (verify's default)
/// and turned grey. The file is made once into `target/` by ffmpeg's own
/// test source. A 10-minute clip costs the same per window: the seek lands on
/// the keyframe before it, wherever that is.
fn four_k_windows(ffmpeg: &std::path::Path) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/bench-4k60.mp4");
    if !path.is_file() {
        let made = std::process::Command::new(ffmpeg)
            .args(["-v", "error", "-y", "-f", "lavfi", "-i"])
            .arg("testsrc2=size=3840x2160:rate=60")
            .args([
                "-t",
                "60",
                "-c:v",
                "libx264",
                "-preset",
                "ultrafast",
                "-g",
                "60",
            ])
            .args(["-pix_fmt", "yuv420p"])
            .arg(&path)
            .status();
        if !made.is_ok_and(|s| s.success()) {
            println!("notice: ffmpeg could not make the 4K test file; not measured");
            return;
        }
    }
    let source = FileSource::open(&path).expect("the 4K file");
    let movie = Movie::read(&source, &BoxTree::read(&source));
    let video = gyrolens_core::clip::VideoInfo::of_movie(&movie).expect("a video track");
    let mut reader =
        FrameReader::open_file(&path, &video.codec, DecoderPreference::Ffmpeg).expect("ffmpeg");
    reader.limit_width(Some(1280));
    let (windows, length) = (32, 46);
    let frames = video.frame_times_us.len();
    let start = std::time::Instant::now();
    let mut size = (0, 0);
    for k in 0..windows {
        let first = k * (frames - length) / (windows - 1);
        for n in first..first + length {
            let picture = reader.frame(&movie, &video, n).expect("decodes");
            size = (picture.width, picture.height);
            std::hint::black_box(gyrolens_core::images::gray::GrayImage::from_rgba(&picture));
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    println!(
        "60 s 3840×2160 60 fps H.264 (keyframe each second) through ffmpeg, scaled to {}×{}: {windows} windows of {length} frames, each by a seek: {seconds:.1} s ({:.1} ms per frame)",
        size.0,
        size.1,
        seconds * 1e3 / (windows * length) as f64
    );
}
