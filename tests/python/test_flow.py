"""meshcap._core.compute_flow and friends: numpy in and out, known synthetic shifts."""

import numpy as np
import pytest

from meshcap import _core


def _texture(h, w, shift_x=0.0, shift_y=0.0):
    """A smooth periodic texture sampled at (x - shift_x, y - shift_y), uint8."""
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    x -= shift_x
    y -= shift_y
    value = (128 + 50 * np.sin(0.31 * x + 0.17 * y) + 35 * np.cos(0.23 * y - 0.29 * x)
             + 20 * np.sin(0.11 * x * 0.7 + 0.41 * y))
    return np.clip(value, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("backend", ["fast", "brox"])
def test_recovers_a_subpixel_shift(backend):
    # b(x) = T(x - s): a(x) = b(x + s), so the flow a -> b is s everywhere.
    a = _texture(96, 128)
    b = _texture(96, 128, shift_x=1.5, shift_y=-0.75)
    flow = _core.compute_flow(a, b, backend=backend)
    assert flow.shape == (96, 128, 2)
    assert flow.dtype == np.float32
    inner = flow[10:-10, 10:-10]
    assert abs(float(np.median(inner[..., 0])) - 1.5) < 0.05
    assert abs(float(np.median(inner[..., 1])) + 0.75) < 0.05


def test_colour_input_and_keyword_options():
    a = np.dstack([_texture(64, 80), _texture(64, 80, 3, 1), _texture(64, 80, -2, 5)])
    b = np.dstack([_texture(64, 80, 1, 0), _texture(64, 80, 4, 1), _texture(64, 80, -1, 5)])
    flow = _core.compute_flow(a, b, backend="brox", outer_iterations=2, alpha=10.0)
    assert abs(float(np.median(flow[8:-8, 8:-8, 0])) - 1.0) < 0.05
    assert abs(float(np.median(flow[8:-8, 8:-8, 1]))) < 0.05


def test_bad_input_is_a_value_error():
    a = _texture(40, 50)
    with pytest.raises(ValueError, match="differ in size"):
        _core.compute_flow(a, a[:30], backend="fast")
    with pytest.raises(ValueError, match="not one of"):
        _core.compute_flow(a, a, backend="tvl1")
    with pytest.raises(ValueError, match="alpha is not finite"):
        _core.compute_flow(a, a, backend="brox", alpha=float("nan"))
    with pytest.raises(ValueError, match="no numeric field 'colour'"):
        _core.compute_flow(a, a, colour=1.0)
    with pytest.raises(ValueError, match="uint8 or float32"):
        _core.compute_flow(a.astype(np.int16), a.astype(np.int16))


def test_validity_mask_and_flo_round_trip(tmp_path):
    a = _texture(48, 64)
    b = _texture(48, 64, shift_x=2)
    forward = np.zeros((48, 64, 2), np.float32)
    forward[..., 0] = 2
    backward = -forward
    backward[10:20, 12:22] = (3, 0)  # inconsistent where a's pixels (10:20, 10:20) land
    mask = _core.flow_validity_mask(forward, backward, a, b)
    expected = np.full((48, 64), 255, np.uint8)
    expected[:, -2:] = 0
    expected[10:20, 10:20] = 0
    np.testing.assert_array_equal(mask, expected)

    path = tmp_path / "f.flo"
    forward[0, 0] = np.nan
    _core.write_flo(str(path), forward)
    back = _core.read_flo(str(path))
    assert np.isnan(back[0, 0]).all()
    np.testing.assert_array_equal(back[1:], forward[1:])


@pytest.mark.parametrize("backend", ["fast", "brox"])
@pytest.mark.parametrize("shape", [(2, 2), (3, 17), (8, 8), (16, 16)])
def test_tiny_images_give_finite_flow(backend, shape):
    rng = np.random.default_rng(1)
    a = rng.integers(0, 255, shape, dtype=np.uint8)
    flow = _core.compute_flow(a, np.roll(a, 1, axis=1), backend=backend)
    assert flow.shape == shape + (2,)
    assert np.isfinite(flow).all()
