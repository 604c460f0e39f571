"""meshcap.core.bake: key names and keyframes, without Blender."""

import numpy as np

from meshcap.core import bake


def test_key_names_round_trip():
    assert bake.key_name(7) == "MeshCap 0007"
    assert bake.is_meshcap_key("MeshCap 0123") and bake.key_frame("MeshCap 0123") == 123
    assert not bake.is_meshcap_key("Smile") and not bake.is_meshcap_key("MeshCap extra")


def test_each_frame_is_on_alone_at_its_own_frame():
    plan = bake.keyframes([0, 1, 2, 5], frame_offset=1)
    assert plan[0] == [(1, 1.0), (2, 0.0)]
    assert plan[1] == [(1, 0.0), (2, 1.0), (3, 0.0)]
    assert plan[5] == [(3, 0.0), (6, 1.0)]
    # At every baked Blender frame, the values of all keys sum to exactly one.
    for frame in (1, 2, 3, 6):
        total = 0.0
        for points in plan.values():
            total += sum(v for f, v in points if f == frame)
        assert total == 1.0


def test_world_local_round_trip():
    M = np.array([[0.0, -2.0, 0.0, 1.0], [2.0, 0.0, 0.0, -3.0], [0.0, 0.0, 2.0, 0.5], [0, 0, 0, 1]])
    points = np.random.default_rng(1).normal(size=(10, 3))
    local = bake.world_to_local(points, M)
    np.testing.assert_allclose(bake.local_to_world(local, M), points, atol=1e-5)
