//! Pictures for the preview: the demo clip's frames through ffmpeg and through
//! the built-in H.264 decoder must be the same frames, and stills decode.

use gyrolens_core::clip::Clip;
use gyrolens_core::images::limits::PixelLimit;
use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::media::ffmpeg::{FfmpegFrames, find_ffmpeg};
use gyrolens_core::media::frames::{DecoderPreference, FrameReader};
use gyrolens_core::media::still::{decode_still, read_still};
use gyrolens_testkit::pictures::huge_png_header;
use gyrolens_testkit::run::{demo_clip, workspace_root};

/// Mean absolute difference per channel (RGB).
fn mean_difference(a: &RgbaImage, b: &RgbaImage) -> f64 {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let mut sum = 0u64;
    for (pa, pb) in a.data.chunks_exact(4).zip(b.data.chunks_exact(4)) {
        for k in 0..3 {
            sum += u64::from(pa[k].abs_diff(pb[k]));
        }
    }
    sum as f64 / (a.data.len() / 4 * 3) as f64
}

#[test]
fn ffmpeg_and_the_built_in_decoder_give_the_same_frames() {
    if find_ffmpeg().is_none() {
        eprintln!("ffmpeg is not on PATH: skipping the decoder comparison");
        assert!(std::env::var_os("CI").is_none(), "CI installs ffmpeg");
        return;
    }
    let path = demo_clip();
    let clip = Clip::open(&path, &mut |_| {}).unwrap();
    let reader = |preference| FrameReader::open_file(&path, "avc1", preference).unwrap();
    let mut built_in = reader(DecoderPreference::BuiltIn);
    let mut ff = reader(DecoderPreference::Ffmpeg);
    // Frames on both sides of the GOP boundary at 30, and the last one.
    for index in [0, 1, 29, 30, 59, 89] {
        let ours = built_in.clip_frame(&clip, index).unwrap();
        let theirs = ff.clip_frame(&clip, index).unwrap();
        let same = mean_difference(&ours, &theirs);
        // The decoders agree on YUV; the RGB conversions differ by rounding.
        assert!(same < 1.5, "frame {index}: mean difference {same:.2}");
        for neighbour in [index.wrapping_sub(1), index + 1] {
            if neighbour < 90 {
                let other = built_in.clip_frame(&clip, neighbour).unwrap();
                let d = mean_difference(&other, &theirs);
                assert!(
                    d > same,
                    "frame {index} from ffmpeg is as close to {neighbour}: {d:.2} vs {same:.2}"
                );
            }
        }
    }
    let e = ff.clip_frame(&clip, 90).unwrap_err();
    assert!(e.to_string().contains("has 90 frames"), "{e}");
}

#[test]
fn stepping_through_ffmpeg_gives_the_frames_a_fresh_seek_gives() {
    if find_ffmpeg().is_none() {
        eprintln!("ffmpeg is not on PATH: skipping");
        assert!(std::env::var_os("CI").is_none(), "CI installs ffmpeg");
        return;
    }
    let path = demo_clip();
    let clip = Clip::open(&path, &mut |_| {}).unwrap();
    let reader = || FrameReader::open_file(&path, "avc1", DecoderPreference::Ffmpeg).unwrap();
    let mut stepping = reader();
    // One frame at a time, across the keyframe at 30; a little ahead; back.
    let order: Vec<usize> = (25..=33).chain([36, 44, 88, 89, 3]).collect();
    for index in order {
        let stepped = stepping.clip_frame(&clip, index).unwrap();
        let fresh = reader().clip_frame(&clip, index).unwrap();
        assert!(
            stepped == fresh,
            "frame {index} differs between stepping and seeking"
        );
    }
}

#[test]
fn ffmpeg_errors_name_the_file() {
    let Some(ffmpeg) = find_ffmpeg() else {
        eprintln!("ffmpeg is not on PATH: skipping");
        return;
    };
    let missing = std::env::temp_dir().join("gyrolens-no-such-file.mp4");
    let e = FfmpegFrames::default()
        .frame(&ffmpeg, &missing, &[0.0], 0)
        .unwrap_err();
    assert!(e.to_string().contains("gyrolens-no-such-file.mp4"), "{e}");
}

#[test]
fn a_jpeg_still_decodes_as_ffmpeg_decodes_it() {
    let dir = workspace_root().join("testkit/fixtures/still");
    let limit = PixelLimit::default();
    let jpeg = read_still(&dir.join("frame1.jpg"), limit).unwrap();
    let png = read_still(&dir.join("frame1_ffmpeg.png"), limit).unwrap();
    assert_eq!((jpeg.width, jpeg.height), (320, 180));
    let d = mean_difference(&jpeg, &png);
    // Decoders may differ in IDCT and chroma upsampling, by about a level.
    assert!(d < 1.0, "our JPEG decode vs FFmpeg's: {d:.2}");
    let bytes = std::fs::read(dir.join("frame1.jpg")).unwrap();
    let e = decode_still(&bytes[..40], "cut.jpg", limit).unwrap_err();
    assert!(e.to_string().contains("cut.jpg"), "{e}");
}

#[test]
fn a_truncated_jpeg_is_an_error_not_a_grey_lower_half() {
    let dir = workspace_root().join("testkit/fixtures/still");
    let bytes = std::fs::read(dir.join("frame1.jpg")).unwrap();
    let cut = &bytes[..bytes.len() * 6 / 10];
    let e = decode_still(cut, "cut.jpg", PixelLimit::default()).unwrap_err();
    assert!(e.to_string().contains("truncated"), "{e}");
    assert!(e.to_string().contains("cut.jpg"), "{e}");
}

#[test]
fn a_picture_over_the_pixel_limit_is_refused_from_its_header() {
    let png = huge_png_header(20_000, 20_000);
    let e = decode_still(&png, "huge.png", PixelLimit::default()).unwrap_err();
    let text = e.to_string();
    assert!(text.contains("huge.png"), "{text}");
    assert!(text.contains("20000×20000 px (400.0 megapixels)"), "{text}");
    // The limit is what refuses: a lower one refuses a small picture too.
    let small = RgbaImage::new(30, 20).encode_png();
    assert!(decode_still(&small, "s.png", PixelLimit::default()).is_ok());
    let e = decode_still(&small, "s.png", PixelLimit::megapixels(0.0005)).unwrap_err();
    assert!(e.to_string().contains("30×20 px"), "{e}");
}
