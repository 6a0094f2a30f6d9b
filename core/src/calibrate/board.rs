//! The calibration target: a chessboard counted by its inner corners, as
//! OpenCV and Gyroflow's calibrator count them, with its square size.

use serde::Serialize;

/// A chessboard target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Board {
    /// Inner corners, columns × rows.
    pub inner: [u32; 2],
    /// Side of a square, m.
    pub square_m: f64,
}

/// Why a board description is not understood.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BadBoard {
    /// The corner count is not COLSxROWS with both at least 2.
    #[error(
        "board {0:?}: give the inner corners as COLSxROWS, both at least 2 (a 10×7-square board is 9x6)"
    )]
    Corners(String),
    /// The square size is not a positive length with its unit.
    #[error("square {0:?}: give the side of a square with its unit, e.g. 25mm, 2.5cm or 0.025m")]
    Square(String),
}

impl Board {
    /// The board of `corners` ("9x6", inner corners) and `square` ("25mm",
    /// "2.5cm", "0.025m"; a bare number is mm).
    pub fn parse(corners: &str, square: &str) -> Result<Self, BadBoard> {
        let bad_corners = || BadBoard::Corners(corners.to_string());
        let (cols, rows) = corners
            .trim()
            .split_once(['x', 'X', '×'])
            .ok_or_else(bad_corners)?;
        let count = |s: &str| {
            s.trim()
                .parse::<u32>()
                .ok()
                .filter(|&n| (2..=1000).contains(&n))
        };
        let inner = [
            count(cols).ok_or_else(bad_corners)?,
            count(rows).ok_or_else(bad_corners)?,
        ];
        let text = square.trim();
        // A unit is always asked for: a bare 30 could be millimetres or
        // centimetres, and a wrong guess scales every pose.
        let (number, metres_per_unit) = [("mm", 1e-3), ("cm", 1e-2), ("m", 1.0)]
            .into_iter()
            .find_map(|(unit, scale)| text.strip_suffix(unit).map(|n| (n, scale)))
            .ok_or_else(|| BadBoard::Square(square.to_string()))?;
        let square_m = number
            .trim()
            .parse::<f64>()
            .ok()
            .map(|v| v * metres_per_unit)
            .filter(|v| v.is_finite() && *v > 0.0)
            .ok_or_else(|| BadBoard::Square(square.to_string()))?;
        Ok(Self { inner, square_m })
    }

    /// Inner corners in all.
    pub fn corners(&self) -> usize {
        self.inner[0] as usize * self.inner[1] as usize
    }

    /// The position on the board's plane (m, z = 0) of inner corner
    /// (`column`, `row`), the first at the origin.
    pub fn point(&self, column: u32, row: u32) -> [f64; 3] {
        [
            f64::from(column) * self.square_m,
            f64::from(row) * self.square_m,
            0.0,
        ]
    }
}

impl std::fmt::Display for Board {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}x{} inner corners, {} mm squares",
            self.inner[0],
            self.inner[1],
            self.square_m * 1e3
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boards_are_read_with_their_units() {
        let b = Board::parse("9x6", "25mm").unwrap();
        assert_eq!(b.inner, [9, 6]);
        assert!((b.square_m - 0.025).abs() < 1e-15);
        assert!((Board::parse("9X6", "2.5cm").unwrap().square_m - 0.025).abs() < 1e-15);
        assert!((Board::parse(" 9 x 6 ", "0.025m").unwrap().square_m - 0.025).abs() < 1e-15);
        assert!((Board::parse("9×6", "30mm").unwrap().square_m - 0.03).abs() < 1e-15);
        assert_eq!(b.corners(), 54);
        assert_eq!(b.point(2, 1), [0.05, 0.025, 0.0]);
        assert_eq!(b.to_string(), "9x6 inner corners, 25 mm squares");
    }

    #[test]
    fn bad_boards_say_what_is_wrong() {
        for corners in ["9", "9x", "1x6", "ax6", "9x6x2", ""] {
            assert!(
                matches!(Board::parse(corners, "25mm"), Err(BadBoard::Corners(_))),
                "{corners}"
            );
        }
        for square in ["", "mm", "-3mm", "0", "30", "NaNmm", "inf", "3 furlongs"] {
            assert!(
                matches!(Board::parse("9x6", square), Err(BadBoard::Square(_))),
                "{square}"
            );
        }
    }
}
