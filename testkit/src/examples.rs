//! The broken files the README's examples run on, built byte by byte here and
//! shipped in `assets/examples/` (a test checks that the shipped files are
//! what these builders make, so neither can drift).

use gyrolens_core::schema::Main;
use gyrolens_core::synth::{SynthConfig, synthesize};
use prost::Message as _;

use crate::mp4::{Layout, TrackSpec, movie};

/// `n` synthetic telemetry samples, encoded.
pub fn samples(n: usize) -> Vec<Vec<u8>> {
    synthesize(&SynthConfig {
        frames: n,
        ..SynthConfig::default()
    })
    .iter()
    .map(|m| m.encode_to_vec())
    .collect()
}

/// A telemetry-only movie of four samples laid out by `layout`.
pub fn telemetry_file(layout: &Layout) -> Vec<u8> {
    movie(&[TrackSpec::telemetry(1, samples(4), 1001, 30000)], layout)
}

/// Offset of the `nth` (0-based) box of type `fourcc` in `file`.
pub fn find(file: &[u8], fourcc: &[u8; 4], nth: usize) -> usize {
    file.windows(4)
        .enumerate()
        .filter(|(_, w)| w == fourcc)
        .nth(nth)
        .map(|(i, _)| i - 4)
        .expect("the box is there")
}

/// A camera under development: gyro in rad/s, an OIS frame without its last guard,
/// a repeated header, a GPS speed that disagrees with its velocity, no pixel pitch y.
pub fn firmware_bug() -> Vec<u8> {
    let mut m: Vec<Main> = synthesize(&SynthConfig {
        frames: 12,
        ..SynthConfig::default()
    });
    for msg in &mut m {
        if let Some(frame) = msg.frame.as_mut() {
            for s in &mut frame.imu {
                s.gyroscope_x = s.gyroscope_x.to_radians();
                s.gyroscope_y = s.gyroscope_y.to_radians();
                s.gyroscope_z = s.gyroscope_z.to_radians();
            }
        }
    }
    if let Some(f) = m[4].frame.as_mut() {
        f.ois.pop();
    }
    m[6].header = m[0].header.clone();
    if let Some(f) = m[0].frame.as_mut() {
        f.gps[0].speed_mps = Some(12.5);
    }
    if let Some(c) = m[0].header.as_mut().and_then(|h| h.camera.as_mut()) {
        c.pixel_pitch_y_nm = 0;
    }
    let samples = m.iter().map(|x| x.encode_to_vec()).collect();
    movie(
        &[
            TrackSpec::video(1, 12, 512, 15360),
            TrackSpec::telemetry(2, samples, 512, 15360),
        ],
        &Layout::default(),
    )
}

/// A size-0 box inside `moov`, before the traks (only a top-level box may extend to the end).
pub fn size0() -> Vec<u8> {
    let mut bad_child = vec![0, 0, 0, 0];
    bad_child.extend_from_slice(b"udta");
    bad_child.extend_from_slice(&[1, 2, 3, 4]);
    telemetry_file(&Layout {
        moov_extra_before_traks: bad_child,
        ..Layout::default()
    })
}

/// The third `stsz` entry claims 4 GiB.
pub fn stsz4g() -> Vec<u8> {
    let mut file = telemetry_file(&Layout::default());
    let stsz = find(&file, b"stsz", 0);
    // header 8, version/flags 4, sample_size 4, sample_count 4, then entries: the third.
    file[stsz + 28..stsz + 32].copy_from_slice(&u32::MAX.to_be_bytes());
    file
}

/// A shipped example: its file name and its builder.
pub type Example = (&'static str, fn() -> Vec<u8>);

/// The shipped examples.
pub fn all() -> [Example; 3] {
    [
        ("firmware-bug.mp4", firmware_bug),
        ("size0.mp4", size0),
        ("stsz4g.mp4", stsz4g),
    ]
}
