"""meshcap.core.blender_camera: OpenCV calibration <-> Blender camera settings, without bpy."""

import numpy as np
import pytest

from meshcap.core import blender_camera


def random_rotation(rng):
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def test_pose_round_trip():
    rng = np.random.default_rng(3)
    for _ in range(20):
        R, t = random_rotation(rng), rng.normal(size=3)
        R2, t2 = blender_camera.pose_from_blender(blender_camera.pose_to_blender(R, t))
        np.testing.assert_allclose(R2, R, atol=1e-12)
        np.testing.assert_allclose(t2, t, atol=1e-12)


def test_blender_camera_looks_along_opencv_z_with_y_up():
    R = random_rotation(np.random.default_rng(5))
    t = np.array([0.3, -0.2, 4.0])
    M = blender_camera.pose_to_blender(R, t)
    forward_cv, down_cv = R.T @ [0, 0, 1], R.T @ [0, 1, 0]
    np.testing.assert_allclose(M[:3, :3] @ [0, 0, -1], forward_cv, atol=1e-12)  # Blender -Z
    np.testing.assert_allclose(M[:3, :3] @ [0, 1, 0], -down_cv, atol=1e-12)  # Blender +Y up
    np.testing.assert_allclose(M[:3, 3], -R.T @ t, atol=1e-12)  # camera centre
    assert np.linalg.det(M[:3, :3]) == pytest.approx(1.0)


def test_intrinsics_of_the_spec_example():
    K = [[1200.0, 0.0, 502.0], [0.0, 1200.0, 502.0], [0.0, 0.0, 1.0]]
    s = blender_camera.intrinsics_to_blender(K, 1004, 1004)
    assert s["lens"] == pytest.approx(1200.0 * 36.0 / 1004.0)
    assert s["sensor_fit"] == "HORIZONTAL"
    # The image centre is at 501.5 in pixel-centre coordinates: cx = 502 is half a pixel right.
    assert s["shift_x"] == pytest.approx(-0.5 / 1004.0)
    assert s["shift_y"] == pytest.approx(0.5 / 1004.0)
    assert s["focal_mismatch"] == 0.0


def test_portrait_images_fit_the_sensor_vertically():
    K = [[800.0, 0.0, 239.5], [0.0, 808.0, 400.0], [0.0, 0.0, 1.0]]
    s = blender_camera.intrinsics_to_blender(K, 480, 640)
    assert s["sensor_fit"] == "VERTICAL"
    assert s["lens"] == pytest.approx(800.0 * 36.0 / 640.0)
    assert s["shift_x"] == pytest.approx(0.0)
    assert s["shift_y"] == pytest.approx((400.0 - 319.5) / 640.0)
    assert s["focal_mismatch"] == pytest.approx(0.01)


def test_skew_is_rejected():
    with pytest.raises(ValueError, match="skew"):
        blender_camera.intrinsics_to_blender([[800, 2, 320], [0, 800, 240], [0, 0, 1]], 640, 480)
