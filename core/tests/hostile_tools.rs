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
