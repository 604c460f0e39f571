"""What a bake writes, decided without bpy: shape-key names and the keyframes that make exactly
one MeshCap key active at each baked frame."""

import numpy as np

KEY_PREFIX = "MeshCap "


def key_name(capture_frame):
    """The shape key of one capture frame, e.g. 'MeshCap 0007'."""
    return f"{KEY_PREFIX}{capture_frame:04d}"


def is_meshcap_key(name):
    return name.startswith(KEY_PREFIX) and name[len(KEY_PREFIX):].isdigit()


def key_frame(name):
    return int(name[len(KEY_PREFIX):])


def keyframes(capture_frames, frame_offset):
    """For each baked capture frame: [(blender_frame, value), ...] of its key's value curve.

    The value is 1 at its own frame and 0 at the neighbouring baked frames, linear in between, so
    at every baked frame exactly one key is fully on and sub-frames blend two neighbours."""
    frames = sorted(int(f) for f in capture_frames)
    plan = {}
    for i, f in enumerate(frames):
        points = [(f + frame_offset, 1.0)]
        if i > 0:
            points.insert(0, (frames[i - 1] + frame_offset, 0.0))
        if i + 1 < len(frames):
            points.append((frames[i + 1] + frame_offset, 0.0))
        plan[f] = points
    return plan


def world_to_local(points_world, matrix_world):
    """N x 3 world positions -> the object's local coordinates (inverse of its matrix_world)."""
    M = np.asarray(matrix_world, dtype=np.float64)
    inverse = np.linalg.inv(M)
    p = np.asarray(points_world, dtype=np.float64)
    return (p @ inverse[:3, :3].T + inverse[:3, 3]).astype(np.float32)


def local_to_world(points_local, matrix_world):
    M = np.asarray(matrix_world, dtype=np.float64)
    p = np.asarray(points_local, dtype=np.float64)
    return p @ M[:3, :3].T + M[:3, 3]
