#!/usr/bin/env python3
"""OpenCV's calibration of real chessboard stills, the figures the calibrate
bench's real-stills run is compared with (`GYROLENS_CALIBRATION_STILLS`).

    /usr/bin/python3 core/benches/opencv_stills.py DIR 9x6 25mm standard|fisheye

Needs OpenCV's Python bindings (Debian: python3-opencv). Three detectors, each
calibrated with the model named (`calibrateCamera` with k1 k2 p1 p2 k3, or
`fisheye.calibrate`):

- classic: findChessboardCorners, then cornerSubPix with the 11×11 half-window
  OpenCV's samples and Gyroflow's calibrator use;
- classic, fitted window: the same corners refined with a half-window of a
  sixth of the view's median square (at least 2 px), so that it never reaches
  the neighbouring corners;
- SB: findChessboardCornersSB, OpenCV's newer sub-pixel detector.

Each classic corner is also placed against the nearest SB corner of its view:
a corner that lands more than 1 px from it has wandered (the window took in a
neighbouring corner's edges), which is how a detector can be dishonest on a
view while calibrating without complaint.
"""

import glob
import os
import sys

import cv2
import numpy as np

CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)


def board_points(cols, rows, square):
    grid = np.zeros((cols * rows, 3), np.float64)
    grid[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square
    return grid


def median_square(corners, cols):
    c = corners.reshape(-1, 2)
    steps = [np.linalg.norm(c[i + 1] - c[i]) for i in range(len(c) - 1) if (i + 1) % cols]
    return float(np.median(steps))


def detect(paths, pattern):
    """Per picture: (classic 11, classic fitted window, SB), each None when not found."""
    out = []
    for path in paths:
        gray = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
        found, rough = cv2.findChessboardCorners(gray, pattern)
        classic = fitted = None
        if found:
            classic = cv2.cornerSubPix(gray, rough.copy(), (11, 11), (-1, -1), CRITERIA)
            half = max(2, int(round(median_square(rough, pattern[0]) / 6)))
            fitted = cv2.cornerSubPix(gray, rough.copy(), (half, half), (-1, -1), CRITERIA)
        found, sb = cv2.findChessboardCornersSB(gray, pattern)
        out.append((classic, fitted, sb if found else None, gray.shape[::-1]))
    return out


def calibrate(model, views, points, size):
    objects = [points.reshape(1, -1, 3) if model == "fisheye" else points.astype(np.float32) for _ in views]
    if model == "fisheye":
        images = [v.reshape(1, -1, 2).astype(np.float64) for v in views]
        flags = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
        rms, k, d, _, _ = cv2.fisheye.calibrate(
            objects, images, size, np.zeros((3, 3)), np.zeros((4, 1)), flags=flags,
            criteria=(cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-9),
        )
    else:
        images = [v.reshape(-1, 2).astype(np.float32) for v in views]
        rms, k, d, _, _ = cv2.calibrateCamera(objects, images, size, None, None)
    return rms, k, d.ravel()


def wandering(classic, sb):
    """The distance of each classic corner from the nearest SB corner of its view."""
    distances = []
    for c, s in zip(classic, sb):
        if c is None or s is None:
            continue
        s = s.reshape(-1, 2)
        distances += [np.min(np.linalg.norm(s - p, axis=1)) for p in c.reshape(-1, 2)]
    return np.array(distances)


def main(folder, corners, square, model):
    cols, rows = (int(n) for n in corners.split("x"))
    # The square's size scales the poses only, never the intrinsics.
    square = float(square.rstrip("cm"))
    paths = sorted(p for p in glob.glob(os.path.join(folder, "*")) if p.lower().endswith((".jpg", ".jpeg", ".png")))
    found = detect(paths, (cols, rows))
    size = found[0][3]
    points = board_points(cols, rows, square)
    print(f"opencv {cv2.__version__} on {folder}: {len(paths)} stills, {model}")
    names = ["classic, cornerSubPix 11x11", "classic, window a sixth of a square", "SB"]
    for i, name in enumerate(names):
        views = [f[i] for f in found if f[i] is not None]
        rms, k, d = calibrate(model, views, points, size)
        print(
            f"  {name}: {len(views)} of {len(paths)} views; rms {rms:.3f} px; "
            f"fx {k[0, 0]:.2f} fy {k[1, 1]:.2f} cx {k[0, 2]:.2f} cy {k[1, 2]:.2f}; "
            f"coefficients {np.array2string(d[:5], precision=4)}"
        )
    for i, name in enumerate(["11x11", "fitted-window"]):
        d = wandering([f[i] for f in found], [f[2] for f in found])
        print(
            f"  classic {name} corners from SB's: median {np.median(d):.3f} px, "
            f"{np.sum(d > 1)} of {len(d)} past 1 px (at most {d.max():.2f} px)"
        )


if __name__ == "__main__":
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    main(*sys.argv[1:])
