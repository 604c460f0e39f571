"""A bake in Blender written as a `meshcap run` output folder (SPEC section 3), so the native
report (meshcap._core.write_report) can show it exactly as it shows a CLI run. Without bpy."""

import json
import os

import numpy as np

from .text import count


def write_pc2(path, vertices, start_frame=0.0):
    """vertices float [samples, points, 3] -> a PC2 point cache (little endian)."""
    vertices = np.ascontiguousarray(vertices, dtype="<f4")
    samples, points = vertices.shape[:2]
    with open(path, "wb") as f:
        f.write(b"POINTCACHE2\0")
        f.write(np.array([1, points], dtype="<i4").tobytes())
        f.write(np.array([start_frame, 1.0], dtype="<f4").tobytes())
        f.write(np.array([samples], dtype="<i4").tobytes())
        f.write(vertices.tobytes())


def write_obj(path, V, F):
    """The scan's rest shape (V #V x 3 world, F #F x 3 triangles) as a plain OBJ, in the
    vertex order of the animation."""
    with open(path, "w") as f:
        f.write("# MeshCap scan as baked in Blender\n")
        np.savetxt(f, np.asarray(V, dtype=np.float64), fmt="v %.9g %.9g %.9g")
        np.savetxt(f, np.asarray(F, dtype=np.int64) + 1, fmt="f %d %d %d")


def write_run_folder(folder, capture, V, F, vertices, tracks, frame_metrics, features=None,
                     mean_confidence=None):
    """Writes tracks.npz, anim.pc2, metrics.json, run.json and scan.obj into `folder`.

    capture: the capture folder; V, F: the scan at rest (world) and its triangles; vertices:
    float [frames, #V, 3] world positions per processed frame; tracks: dict positions,
    confidence, frames, selected (meshcap.core.tracks); frame_metrics: the list of dicts of
    meshcap._core.measure_frames. features defaults to the track count, mean_confidence to the
    mean of the known confidences."""
    frames = np.asarray(tracks["frames"], dtype=np.int32)
    vertices = np.asarray(vertices, dtype=np.float32)
    if vertices.shape != (len(frames), len(V), 3):
        raise ValueError(f"vertices must be [{len(frames)}, {len(V)}, 3], got {vertices.shape}")
    if len(frame_metrics) != len(frames):
        raise ValueError(f"{count(len(frame_metrics), 'frame')} of metrics for "
                         f"{count(len(frames), 'frame')}")
    os.makedirs(folder, exist_ok=True)
    confidence = np.asarray(tracks["confidence"], dtype=np.float32)
    selected = np.asarray(tracks["selected"], dtype=bool)
    np.savez(os.path.join(folder, "tracks.npz"),
             positions=np.asarray(tracks["positions"], dtype=np.float32),
             confidence=confidence, frames=frames, selected=selected)
    write_pc2(os.path.join(folder, "anim.pc2"), vertices, float(frames[0]) if len(frames) else 0)
    scan = os.path.join(folder, "scan.obj")
    write_obj(scan, V, F)
    known = confidence[confidence > 0]
    if features is None:
        features = confidence.shape[1]
    if mean_confidence is None:
        mean_confidence = float(known.mean()) if known.size else 0.0
    n = max(1, len(frame_metrics))
    summary = {
        "overlap": sum(m["overlap"] for m in frame_metrics) / n,
        "volume_change": sum(abs(m["volume_change"]) for m in frame_metrics) / n,
        "triangle_quality": sum(m["triangle_quality"] for m in frame_metrics) / n,
        "triangle_quality_change": sum(m["triangle_quality_change"] for m in frame_metrics) / n,
    }
    metrics = {"format": "meshcap.metrics.v1", "frames": list(frame_metrics),
               "features": int(features), "selected": int(selected.sum()),
               "mean_confidence": float(mean_confidence), "timing": {}, "summary": summary}
    with open(os.path.join(folder, "metrics.json"), "w") as f:
        json.dump(metrics, f, indent=2)
    run = {"format": "meshcap.run.v1", "capture": os.path.abspath(capture),
           "scan": os.path.abspath(scan), "frames": frames.tolist(), "source": "blender",
           "warnings": []}
    with open(os.path.join(folder, "run.json"), "w") as f:
        json.dump(run, f, indent=2)
    return folder
