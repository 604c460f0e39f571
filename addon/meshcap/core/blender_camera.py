"""Calibrated OpenCV cameras (SPEC section 2) as Blender camera settings, and back.

OpenCV: x_cam = R X_world + t, camera looks down +z, image y down, top-left pixel centre (0, 0).
Blender: the camera object's local -Z looks forward, +Y is up; shift is measured in units of the
sensor's fitted dimension, positive shift_x moves the frame right (the principal point left).
"""

import os

import numpy as np

SENSOR_WIDTH_MM = 36.0

# Flips y and z: OpenCV camera axes <-> Blender camera axes.
_CV_FROM_BLENDER = np.diag([1.0, -1.0, -1.0])


def intrinsics_to_blender(K, width, height, sensor_width=SENSOR_WIDTH_MM):
    """K (3x3), image size -> dict of Blender camera data and render settings.

    The sensor is fitted to the larger image dimension so that shift units are unambiguous.
    Blender cameras have one focal length: fx is used, and `focal_mismatch` (|fy/fx - 1|) tells
    the caller how far fy is from it."""
    K = np.asarray(K, dtype=float)
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    if abs(K[0, 1]) > 1e-9 * fx:
        raise ValueError("camera skew (K[0][1] != 0) cannot be represented by a Blender camera")
    fit = "HORIZONTAL" if width >= height else "VERTICAL"
    size_px = max(width, height)
    # Principal point offset from the image centre ((W-1)/2, (H-1)/2 in pixel-centre units).
    return {
        "lens": fx * sensor_width / size_px,
        "sensor_width": sensor_width,
        "sensor_height": sensor_width,
        "sensor_fit": fit,
        "shift_x": ((width - 1) / 2.0 - cx) / size_px,
        "shift_y": (cy - (height - 1) / 2.0) / size_px,
        "resolution_x": int(width),
        "resolution_y": int(height),
        "focal_mismatch": abs(fy / fx - 1.0),
    }


def pose_to_blender(R, t):
    """cam_from_world (R, t) -> 4x4 matrix_world of the Blender camera object."""
    R = np.asarray(R, dtype=float)
    t = np.asarray(t, dtype=float).reshape(3)
    world = np.eye(4)
    world[:3, :3] = R.T @ _CV_FROM_BLENDER
    world[:3, 3] = -R.T @ t
    return world


def pose_from_blender(matrix_world):
    """4x4 matrix_world of a Blender camera (no scale) -> cam_from_world (R, t)."""
    M = np.asarray(matrix_world, dtype=float)
    R = _CV_FROM_BLENDER @ M[:3, :3].T
    t = -R @ M[:3, 3]
    return R, t


def project(K, R, t, points):
    """Pinhole projection without distortion: N x 3 world points -> N x 2 pixels."""
    p = (np.asarray(R) @ np.asarray(points, dtype=float).T).T + np.asarray(t).reshape(1, 3)
    uv = (np.asarray(K) @ (p / p[:, 2:3]).T).T
    return uv[:, :2]


def sequence_frame_offset(first_file, scene_start):
    """ImageUser settings that show capture frame f at scene frame scene_start + f, for an image
    sequence whose first file is `first_file` (Blender numbers a sequence by the last run of digits
    in the file name and shows number (scene frame - frame_start + 1 + frame_offset)). Returns
    dict frame_start, frame_offset, or None when the name holds no number (no sequence)."""
    import re

    digits = re.findall(r"\d+", os.path.splitext(os.path.basename(first_file))[0])
    if not digits:
        return None
    return {"frame_start": scene_start, "frame_offset": int(digits[-1]) - 1}
