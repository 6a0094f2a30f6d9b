//! The optical tools on hostile input: pictures too small for a board, and
//! templates, search radii and points so large that their arithmetic
//! overflows, must be turned down with a reason, never panic.

use gyrolens_core::calibrate::board::Board;
use gyrolens_core::calibrate::detect::{ViewSettings, find_board};
use gyrolens_core::dic::field::{grid_points, match_field};
use gyrolens_core::dic::matcher::{Prepared, Settings, match_point};
use gyrolens_core::images::gray::GrayImage;

/// A `w × h` checker-ish texture.
fn texture(w: usize, h: usize) -> GrayImage {
    GrayImage::from_fn(w, h, |x, y| {
        if ((x / 3) + (y / 3)).is_multiple_of(2) {
            200.0
        } else {
            40.0
        }
    })
}

#[test]
fn pictures_too_small_for_a_board_are_turned_down() {
    let board = Board::parse("9x6", "30mm").unwrap();
    for (w, h) in [(1, 1), (2, 7), (4, 4), (5, 3), (7, 200), (300, 4)] {
        let found = find_board(&texture(w, h), &board, &ViewSettings::default());
        assert!(found.is_err(), "{w}×{h}: {found:?}");
    }
}

#[test]
fn templates_and_points_past_any_image_are_off_the_image() {
    let image = Prepared::new(texture(64, 48));
    for template in [usize::MAX, usize::MAX - 1, usize::MAX / 2 + 1, 1 << 40] {
        let settings = Settings {
            template,
            ..Settings::default()
        };
        assert!(grid_points(64, 48, 8, &settings).is_empty(), "{template}");
        assert!(match_point(&image, &image, [32, 24], [0, 0], &settings).is_err());
    }
    let huge_search = Settings {
        search: usize::MAX,
        ..Settings::default()
    };
    assert!(match_point(&image, &image, [32, 24], [0, 0], &huge_search).is_err());
    let settings = Settings::default();
    let far = [
        [usize::MAX, usize::MAX],
        [usize::MAX / 2, 10],
        [1 << 63, 1 << 63],
        [10, usize::MAX - 3],
    ];
    for point in far {
        assert!(match_point(&image, &image, point, [0, 0], &settings).is_err());
        assert!(match_point(&image, &image, [32, 24], [i64::MAX, i64::MIN], &settings).is_err());
    }
    let field = match_field(&image, &image, &far, |_| [0, 0], &settings);
    assert_eq!(field.len(), far.len());
    assert!(field.iter().all(|p| p.result.is_err()), "{field:?}");
}

/// `verify` on a synthesized clip whose messages `poke` spoiled: the error.
fn verify_spoiled(poke: impl Fn(&mut [gyrolens_core::schema::Main])) -> String {
    use gyrolens_core::clip::Clip;
    use gyrolens_core::container::{SampleTiming, telemetry_only_mp4};
    use gyrolens_core::synth::{SynthConfig, synthesize};
    use gyrolens_core::verify::pipeline::{VerifySettings, verify_clip};
    let mut messages = synthesize(&SynthConfig {
        frames: 20,
        ..SynthConfig::default()
    });
    poke(&mut messages);
    let bytes = telemetry_only_mp4(
        &messages,
        &SampleTiming::constant_rate(30.0, messages.len()),
    )
    .unwrap();
    let clip = Clip::read("spoiled.mp4", &bytes, &mut |_| {}).unwrap();
    let result = verify_clip(
        &clip,
        &mut |n| Err(format!("frame {n} is not decoded in this test")),
        &VerifySettings::default(),
        &mut |_, _| {},
    );
    match result {
        Ok(_) => panic!("verified"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn telemetry_no_camera_could_record_is_refused_with_its_place() {
    let said = verify_spoiled(|m| {
        let f = m[5].frame.as_mut().unwrap();
        f.imu[0].gyroscope_y = 1e30;
    });
    assert!(said.contains("(frame 6, imu[0]), gyroscope_y"), "{said}");
    assert!(said.contains("past any gyro's range"), "{said}");
    let said = verify_spoiled(|m| {
        let before = m[6].frame.as_ref().unwrap().start_timestamp_us;
        m[7].frame.as_mut().unwrap().start_timestamp_us = before - 1000.0;
    });
    assert!(said.starts_with("frame 8, start_timestamp_us"), "{said}");
    assert!(said.contains("must run forward"), "{said}");
    let said = verify_spoiled(|m| {
        let f = m[3].frame.as_mut().unwrap();
        assert!(!f.lens.is_empty(), "the synthesized clip has lens data");
        f.lens[0].camera_intrinsic_matrix[0] = 1e30;
    });
    assert!(
        said.starts_with("frame 4, lens[0].camera_intrinsic_matrix[0]"),
        "{said}"
    );
    // Untouched, the clip gets as far as decoding its first frame.
    let said = verify_spoiled(|_| {});
    assert!(said.contains("is not decoded in this test"), "{said}");
}
