"""meshcap._core without Blender: errors map to Python types, calibration and capture load."""

import json
import os

import numpy as np
import pytest

from conftest import SAMPLE
from meshcap import _core


def test_error_types():
    assert issubclass(_core.Error, RuntimeError)
    assert issubclass(_core.CancelledError, _core.Error)


def test_missing_capture_is_a_value_error_naming_the_folder(tmp_path):
    missing = tmp_path / "nowhere"
    with pytest.raises(ValueError, match="nowhere: not a capture folder"):
        _core.open_capture(str(missing))


def test_bad_rotation_names_file_camera_and_field(tmp_path):
    path = tmp_path / "calibration.json"
    path.write_text(json.dumps({
        "format": "meshcap.calibration.v1",
        "cameras": [{"name": "left", "width": 64, "height": 48,
                     "K": [[50, 0, 31.5], [0, 50, 23.5], [0, 0, 1]],
                     "R": [[1, 0, 0], [0, 1, 0], [0, 0, 2]], "t": [0, 0, 1]}]}))
    with pytest.raises(ValueError, match=r"calibration.json: camera 'left': field 'R'"):
        _core.read_calibration(str(path))


def test_camera_projects_numpy_points():
    camera = _core.Camera()
    camera.width, camera.height = 640, 480
    camera.K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    camera.t = np.array([0.0, 0.0, 2.0])
    pixels = camera.project(np.array([[0.0, 0.0, 0.0], [0.2, -0.1, 0.0], [0.0, 0.0, -3.0]]))
    np.testing.assert_allclose(pixels[0], [319.5, 239.5])
    np.testing.assert_allclose(pixels[1], [319.5 + 50.0, 239.5 - 25.0])
    assert np.isnan(pixels[2]).all()  # behind the camera


@pytest.mark.skipif(not os.path.isdir(SAMPLE), reason="sample capture not rendered")
def test_sample_capture_opens():
    capture = _core.open_capture(SAMPLE)
    assert [c.name for c in capture.cameras] == [f"cam{i:02d}" for i in range(8)]
    assert capture.frame_count >= 24
    assert all(c.background is not None for c in capture.cameras)
    assert capture.has_ground_truth


def test_mesh_functions_refuse_face_indices_outside_the_vertices():
    """signed_volume, mean_triangle_quality and deform_metrics indexed V by F unchecked: an
    index past the end crashed Python (segfault), a negative one read garbage."""
    tetra = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], np.int32)
    assert _core.signed_volume(tetra, faces) == pytest.approx(1 / 6)
    assert _core.deform_metrics(tetra, 2 * tetra, faces)["volume_change"] == pytest.approx(7)
    for bad in (4, -1, 99999):
        broken = faces.copy()
        broken[2, 1] = bad
        for call in (lambda: _core.signed_volume(tetra, broken),
                     lambda: _core.mean_triangle_quality(tetra, broken),
                     lambda: _core.deform_metrics(tetra, tetra, broken)):
            with pytest.raises(ValueError, match=f"triangle 2 has vertex index {bad} outside 0..3"):
                call()
    with pytest.raises(ValueError, match="V has 3 vertices, V_scan 4"):
        _core.deform_metrics(tetra, tetra[:3], faces[:1])


def test_scan_parts_counts_pieces_through_faces_with_seams_welded():
    tetra = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], np.int32)
    assert _core.scan_parts(tetra, faces) == 1
    two = np.vstack([tetra, tetra + (3, 0, 0)])
    assert _core.scan_parts(two, np.vstack([faces, faces + 4])) == 2
    # Face 3 on copies of its vertices (a UV seam): welded, still one piece; unwelded, two.
    seam = np.vstack([tetra, tetra[1:]])
    split = np.vstack([faces[:3], [[4, 5, 6]]]).astype(np.int32)
    assert _core.scan_parts(seam, split) == 1
    assert _core.scan_parts(seam, split, weld_distance=0) == 2
    # A vertex of no face is no part.
    assert _core.scan_parts(np.vstack([tetra, [[5, 5, 5]]]), faces) == 1
    # Held: the parts that hold none of those vertices, which the part fit poses.
    pair = np.vstack([faces, faces + 4])
    assert _core.scan_parts(two, pair, held=[0]) == 1
    assert _core.scan_parts(two, pair, held=[1, 6]) == 0
    assert _core.scan_parts(two, pair, held=[]) == 2
    with pytest.raises(ValueError, match="held vertex 8 outside 0..7"):
        _core.scan_parts(two, pair, held=[8])
    broken = faces.copy()
    broken[2, 1] = 9
    with pytest.raises(ValueError, match="scan_parts: triangle 2 has vertex index 9 outside 0..3"):
        _core.scan_parts(tetra, broken)


def test_frame_fits_leave_a_scan_in_one_piece_and_check_the_frame():
    tetra = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], np.int32)
    fits = _core.FrameFits(SAMPLE)
    moved = tetra + 0.1
    # One piece: nothing to pose (no frame read, so even a frame past the capture's end).
    np.testing.assert_array_equal(fits.parts(tetra, faces, [0], moved, 10**6), moved)
    two = np.vstack([tetra, tetra + (0, 0, 0.5)])
    both = np.vstack([faces, faces + 4])
    with pytest.raises(ValueError, match="frame 1000000 is outside the capture's 24 frames"):
        fits.parts(two, both, [0], two, 10**6)
    with pytest.raises(ValueError, match="previous must be 8 x 3"):
        fits.parts(two, both, [0], two, 0, previous=tetra)
