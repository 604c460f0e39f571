"""The contour fit on a dense scan, side by side in one run: the sample's scan midpoint-subdivided
twice (74,752 triangles; its own 3,273 vertices keep their indices, so the ground truth still
applies to them) run through `meshcap run` on the sample's first frames, fitted on the default
proxy and on the whole scan (--contour-proxy 0), next to the scan itself. Prints the deformation
time per frame and the mean / p95 error of the original vertices.

  /usr/bin/python3 bench/dense_scan.py [--frames 0:4] [--build build] [--out out/bench/dense_scan]
"""

import argparse
import json
import os
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SAMPLE = os.path.join(ROOT, "blend_samples", "cesium_walk")


def subdivide(V, F):
    """Splits each triangle into 4; the new (midpoint) vertices come after the old ones."""
    edges = {}
    for a, b, c in F:
        for u, v in ((a, b), (b, c), (c, a)):
            edges.setdefault((min(u, v), max(u, v)), len(V) + len(edges))
    mid = lambda u, v: edges[(min(u, v), max(u, v))]
    out = []
    for a, b, c in F:
        ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
        out += [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
    keys = sorted(edges, key=edges.get)
    midpoints = (V[[k[0] for k in keys]] + V[[k[1] for k in keys]]) / 2
    return np.vstack([V, midpoints]), np.array(out, dtype=np.int32)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", default="0:4")
    parser.add_argument("--build", default=os.path.join(ROOT, "build"))
    parser.add_argument("--out", default=os.path.join(ROOT, "out", "bench", "dense_scan"))
    args = parser.parse_args()
    sys.path.insert(0, os.path.join(args.build, "addon"))
    from meshcap import _core
    from meshcap.core import pc2

    os.makedirs(args.out, exist_ok=True)
    scan = _core.read_mesh(os.path.join(SAMPLE, "scan.obj"))
    V, F = np.asarray(scan["V"], float), np.asarray(scan["F"])
    for _ in range(2):
        V, F = subdivide(V, F)
    dense = os.path.join(args.out, "scan_dense.obj")
    _core.write_mesh(dense, V, F)
    truth = np.load(os.path.join(SAMPLE, "ground_truth", "vertices.npy"))
    cache = os.path.join(args.out, "cache")
    rows = []
    for name, path, extra in (("scan, 4,672 triangles", os.path.join(SAMPLE, "scan.obj"), []),
                              (f"dense, {len(F):,} triangles, proxy (default)", dense, []),
                              (f"dense, {len(F):,} triangles, whole scan", dense,
                               ["--contour-proxy", "0"])):
        out = os.path.join(args.out, f"run{len(rows)}")
        subprocess.run([os.path.join(args.build, "bin", "meshcap"), "run", SAMPLE, "--scan", path,
                        "-o", out, "--frames", args.frames, "--cache", cache, "--quiet",
                        "--no-report"] + extra, check=True)
        metrics = json.load(open(os.path.join(out, "metrics.json")))
        anim = pc2.read(os.path.join(out, "anim.pc2"))[0]
        frames = anim.shape[0]
        first = int(args.frames.split(":")[0])
        error = np.linalg.norm(anim[:, :truth.shape[1]] - truth[first:first + frames], axis=2)
        rows.append((name, metrics["timing"]["deform"] / frames, error.mean(),
                     np.percentile(error, 95), metrics["summary"]["overlap"]))
    print(f"\n{'scan':44s} {'deform s/frame':>14s} {'mean mm':>8s} {'p95 mm':>8s} {'overlap':>8s}")
    for name, seconds, mean, p95, overlap in rows:
        print(f"{name:44s} {seconds:14.2f} {1e3 * mean:8.1f} {1e3 * p95:8.1f} {overlap:8.3f}")
    print(f"\nproxy vs whole scan: {rows[2][1] / rows[1][1]:.1f}x faster; error "
          f"{1e3 * rows[1][2]:.1f} vs {1e3 * rows[2][2]:.1f} mm (the scan itself: "
          f"{1e3 * rows[0][2]:.1f} mm)")


if __name__ == "__main__":
    main()
