#!/usr/bin/env python3
"""OpenCV's fisheye calibration on the calibrate bench's views, judged as the
bench judges gyrolens: corners against the truth, and the fitted lens's
projection against the truth's wherever corners were seen.

    CALIBRATE_VIEWS=/tmp/views cargo bench -p gyrolens-core --bench calibrate
    /usr/bin/python3 core/benches/opencv_fisheye.py /tmp/views

Needs OpenCV's Python bindings (Debian: python3-opencv). Corners are found by
findChessboardCorners and refined by cornerSubPix (11×11 window), as OpenCV's
calibration samples and Gyroflow's calibrator do. The truth's corners come
with each view (view##.json, as the truth projects them).
"""

import glob
import json
import math
import os
import sys
import time

import cv2
import numpy as np

BOARD = (9, 6)
SQUARE_M = 0.03


def truth_lens(folder):
    with open(os.path.join(folder, "truth.json")) as f:
        t = json.load(f)
    return np.array(t["camera_matrix"], float), np.array(t["distortion_coeffs"], float)


def board_points():
    grid = np.zeros((1, BOARD[0] * BOARD[1], 3), np.float64)
    grid[0, :, :2] = np.mgrid[0 : BOARD[0], 0 : BOARD[1]].T.reshape(-1, 2) * SQUARE_M
    return grid


def main(folder):
    k_true, d_true = truth_lens(folder)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-6)
    object_points, image_points, truths, size = [], [], [], None
    start = time.time()
    for path in sorted(glob.glob(os.path.join(folder, "view*.png"))):
        gray = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
        size = gray.shape[::-1]
        found, corners = cv2.findChessboardCorners(gray, BOARD)
        if not found:
            continue
        corners = cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), criteria)
        object_points.append(board_points())
        image_points.append(corners.reshape(1, -1, 2).astype(np.float64))
        with open(path[: -len(".png")] + ".json") as f:
            truths.append(np.array(json.load(f), float))
    detection = time.time() - start
    start = time.time()
    flags = (
        cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC
        | cv2.fisheye.CALIB_CHECK_COND
        | cv2.fisheye.CALIB_FIX_SKEW
    )
    rms, k, d, rvecs, tvecs = cv2.fisheye.calibrate(
        object_points, image_points, size, None, None, flags=flags, criteria=criteria
    )
    fit = time.time() - start
    # Corner error: each of OpenCV's corners against the nearest of the
    # truth's projections of the board's corners in its view.
    errors = []
    for img, truth in zip(image_points, truths):
        for p in img.reshape(-1, 2):
            q = truth[np.argmin(np.linalg.norm(truth - p, axis=1))]
            errors.append(p - q)
    seen = [p for truth in truths for p in truth]
    errors = np.array(errors)
    # The fitted lens against the truth where corners were seen: each truth
    # pixel's direction through the truth, back through the fit.
    seen = np.array(seen).reshape(1, -1, 2)
    directions = cv2.fisheye.undistortPoints(seen, k_true, d_true)
    homogeneous = np.concatenate([directions, np.ones((1, directions.shape[1], 1))], axis=2)
    again, _ = cv2.fisheye.projectPoints(homogeneous, np.zeros(3), np.zeros(3), k, d)
    miss = np.linalg.norm(again.reshape(-1, 2) - seen.reshape(-1, 2), axis=1)
    print(f"opencv {cv2.__version__}: {len(image_points)} views, {len(errors)} corners")
    print(
        f"  detection and cornerSubPix: {detection:.2f} s; corner error against the truth: "
        f"bias ({errors[:, 0].mean():+.4f}, {errors[:, 1].mean():+.4f}) px, "
        f"rms {math.sqrt((errors ** 2).sum(axis=1).mean()):.4f} px"
    )
    print(
        f"  cv2.fisheye.calibrate: {fit:.2f} s; rms {rms:.4f} px; fx {k[0, 0]:.3f} (truth {k_true[0, 0]:.3f}), "
        f"cx {k[0, 2]:.3f} (truth {k_true[0, 2]:.3f})"
    )
    print(
        f"  worst miss of the truth where corners were seen {miss.max():.4f} px, "
        f"median {np.median(miss):.4f} px"
    )


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "/tmp/views")
