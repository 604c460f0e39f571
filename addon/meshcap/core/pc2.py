"""PC2 point caches in numpy, the layout of the CLI's anim.pc2 (native/io/pc2.h) and of
Blender's Mesh Cache modifier: little endian "POINTCACHE2\\0", int32 version 1, int32 points,
float32 start frame, float32 sample rate, int32 samples, then samples x points x 3 float32.

Also the Mesh Cache frame mapping of a bake, decided without bpy."""

import os
import struct
import tempfile

import numpy as np

MAGIC = b"POINTCACHE2\0"
_HEADER = struct.Struct("<12siiffi")


def write(path, samples, start_frame=0.0, sample_rate=1.0):
    """Writes samples [S, P, 3] to `path`. The file appears complete or not at all (written
    beside it, then renamed), so Blender never reads half a cache."""
    samples = np.asarray(samples)
    if samples.ndim != 3 or samples.shape[2] != 3 or samples.shape[0] == 0:
        raise ValueError(f"{path}: a point cache needs samples x points x 3, got {samples.shape}")
    if not np.isfinite(samples).all():
        raise ValueError(f"{path}: the point cache would contain NaN or infinite positions")
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=".meshcap_", suffix=".pc2", dir=folder)
    try:
        with os.fdopen(handle, "wb") as out:
            out.write(_HEADER.pack(MAGIC, 1, samples.shape[1], float(start_frame),
                                   float(sample_rate), samples.shape[0]))
            out.write(np.ascontiguousarray(samples, dtype="<f4").tobytes())
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.remove(temporary)
        raise


def read(path):
    """(samples float32 [S, P, 3], start_frame, sample_rate); ValueError naming the file when it
    is not a complete PC2 cache."""
    with open(path, "rb") as f:
        data = f.read()
    if len(data) < _HEADER.size or data[:12] != MAGIC:
        raise ValueError(f"{path}: not a PC2 point cache")
    _, version, points, start, rate, count = _HEADER.unpack_from(data)
    body = len(data) - _HEADER.size
    if version != 1 or points < 0 or count < 0 or body != count * points * 12:
        raise ValueError(f"{path}: PC2 header says {count} samples of {points} points, the file "
                         f"holds {body} bytes of positions")
    samples = np.frombuffer(data, "<f4", offset=_HEADER.size).reshape(count, points, 3)
    return samples.astype(np.float32), start, rate


def frame_mapping(capture_frames, frame_offset):
    """Mesh Cache settings (time_mode FRAME, play_mode SCENE) that play capture frame f at scene
    frame frame_offset + f, given one PC2 sample per capture frame in order.

    Blender reads sample (frame_scale * scene_frame - frame_start), linear in between and held
    at both ends, so evenly spaced frames map exactly; uneven ones cannot be expressed."""
    frames = [int(f) for f in capture_frames]
    if not frames:
        raise ValueError("nothing to bake: no frames")
    steps = {b - a for a, b in zip(frames, frames[1:])}
    if len(steps) > 1 or (steps and min(steps) <= 0):
        raise ValueError(f"a Mesh Cache bake needs evenly spaced, increasing frames; got "
                         f"{frames[:6]}{'...' if len(frames) > 6 else ''} (bake shape keys)")
    step = steps.pop() if steps else 1
    first = frames[0] + frame_offset
    return {"frame_start": first / step, "frame_scale": 1.0 / step, "start_frame": first,
            "sample_rate": step}
