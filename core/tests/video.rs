//! The built-in H.264 decoder against FFmpeg on the bundled demo clip (x264
//! High profile with B-frames), and the colour conversion on known values.

use gyrolens_core::container::{BoxTree, Movie};
use gyrolens_core::media::h264::{VideoError, YuvFrame, decode_frame, decode_frames};
use gyrolens_core::source::FileSource;
use sha2::{Digest, Sha256};

fn demo() -> (FileSource, Movie) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/demo.mp4");
    let source = FileSource::open(&path).unwrap();
    let tree = BoxTree::read(&source);
    let movie = Movie::read(&source, &tree);
    (source, movie)
}

/// SHA-256 of all 90 frames as yuv420p from
/// `ffmpeg -i assets/demo.mp4 -map 0:v -f rawvideo -pix_fmt yuv420p - | sha256sum` (FFmpeg 5.1).
const FFMPEG_YUV420P_SHA256: &str =
    "c2565c2c53a34e6fc0256fb13165d7bf9d98bce43a2f0cc9ffe4dc5e73347417";

#[test]
fn every_frame_is_bit_exact_with_ffmpeg() {
    let (source, movie) = demo();
    let video = movie
        .tracks
        .iter()
        .position(|t| &t.handler_type.0 == b"vide")
        .unwrap();
    let frames = decode_frames(&source, &movie, video, usize::MAX).unwrap();
    assert_eq!(frames.len(), 90);
    let mut hash = Sha256::new();
    for f in &frames {
        assert_eq!((f.width, f.height), (640, 360));
        hash.update(&f.y);
        hash.update(&f.u);
        hash.update(&f.v);
    }
    let hex: String = hash.finalize().iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(hex, FFMPEG_YUV420P_SHA256);
    // A frame alone, decoded from its GOP's sync sample (keyframes at 0, 30, 60),
    // is the same picture as in the full decode — across GOP boundaries too.
    let syncs: Vec<usize> = movie.tracks[video]
        .samples
        .iter()
        .enumerate()
        .filter(|(_, s)| s.sync)
        .map(|(i, _)| i)
        .collect();
    assert_eq!(syncs, [0, 30, 60]);
    for n in [0, 1, 29, 30, 31, 37, 59, 60, 61, 88, 89] {
        assert_eq!(
            decode_frame(&source, &movie, video, n).unwrap(),
            frames[n],
            "frame {n}"
        );
    }
    assert!(matches!(
        decode_frame(&source, &movie, video, 90),
        Err(VideoError::NoFrame {
            wanted: 90,
            decoded: 90
        })
    ));
    let telemetry = movie
        .tracks
        .iter()
        .position(|t| &t.handler_type.0 == b"meta")
        .unwrap();
    assert!(matches!(
        decode_frames(&source, &movie, telemetry, 1),
        Err(VideoError::Unsupported(_))
    ));
}

#[test]
fn bt601_limited_range_maps_the_reference_colours() {
    let frame = |y: u8, u: u8, v: u8| YuvFrame {
        width: 2,
        height: 2,
        y: vec![y; 4],
        u: vec![u],
        v: vec![v],
    };
    assert_eq!(frame(16, 128, 128).to_rgba().pixel(0, 0), [0, 0, 0, 255]);
    assert_eq!(
        frame(235, 128, 128).to_rgba().pixel(1, 1),
        [255, 255, 255, 255]
    );
    // BT.601 red (255, 0, 0) is Y 81, Cb 90, Cr 240 in limited range.
    let red = frame(81, 90, 240).to_rgba().pixel(0, 1);
    assert!(red[0] >= 253 && red[1] <= 2 && red[2] <= 2, "{red:?}");
}
