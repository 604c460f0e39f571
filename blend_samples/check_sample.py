"""Check a capture folder written by studio.py against its own ground truth.

    blender -b --factory-startup --python-exit-code 1 \
        --python blend_samples/check_sample.py -- CAPTURE [--sheet PNG] [--frames N]

For every camera and frame it projects ground_truth/vertices.npy with calibration.json
(OpenCV pinhole, centre of the top-left pixel at (0, 0)) and compares with the rendered
ground_truth/masks:
  - inside: fraction of vertices whose nearest pixel is subject in the mask (strict), and
    whose bilinear footprint touches the mask, i.e. any of the 4 pixel centres around
    the projected point is subject (footprint; the pass criterion, --min-inside).
    The vertices on the outline lie exactly on the silhouette boundary, so their
    nearest pixel falls outside about half of the time at any resolution; with thin
    limbs this keeps "strict" near 0.91-0.94 at 320 px (0.93-0.96 at 1280 px) even
    for the exact projection (the rasterised mesh itself scores the same);
  - the triangles of scan.obj rasterised at pixel centres vs the mask: IoU and the offset
    of the mask's centroid / bounding box from the projection's (a half-pixel error in
    the principal point shows up as a 0.5 px offset here).
It runs inside Blender only to read PNG/JPEG. Exit code 1 when a check fails.
"""

import argparse
import json
import os
import sys

import bpy
import numpy as np


def load_gray(path):
    img = bpy.data.images.load(path)
    w, h = img.size
    px = np.empty(w * h * 4, dtype=np.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    return px.reshape(h, w, 4)[::-1]          # Blender stores rows bottom-up


def load_faces(obj_path):
    faces = []
    with open(obj_path) as fh:
        for line in fh:
            if line.startswith("f "):
                idx = [int(t.split("/")[0]) - 1 for t in line.split()[1:]]
                for k in range(1, len(idx) - 1):      # fan-triangulate
                    faces.append((idx[0], idx[k], idx[k + 1]))
    return np.array(faces, dtype=np.int64)


def project(cam, X, pp_offset=(0.0, 0.0)):
    K, R, t = (np.array(cam[k], dtype=np.float64) for k in ("K", "R", "t"))
    K[0, 2] += pp_offset[0]
    K[1, 2] += pp_offset[1]
    x = X @ R.T + t
    uv = x[:, :2] / x[:, 2:3]
    return uv * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]] + uv[:, ::-1] * [K[0, 1], 0.0]


def rasterise(uv, faces, w, h):
    """Pixels whose centre (integer coordinates) lies inside any triangle."""
    out = np.zeros((h, w), dtype=bool)
    tri = uv[faces]                                   # [T,3,2]
    lo = np.floor(tri.min(1)).astype(int)
    hi = np.ceil(tri.max(1)).astype(int)
    for (a, b, c), (x0, y0), (x1, y1) in zip(tri, lo, hi):
        x0, y0 = max(x0, 0), max(y0, 0)
        x1, y1 = min(x1, w - 1), min(y1, h - 1)
        if x1 < x0 or y1 < y0:
            continue
        gx, gy = np.meshgrid(np.arange(x0, x1 + 1), np.arange(y0, y1 + 1))
        d = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        if abs(d) < 1e-12:
            continue
        l1 = ((gx - a[0]) * (c[1] - a[1]) - (gy - a[1]) * (c[0] - a[0])) / d
        l2 = ((b[0] - a[0]) * (gy - a[1]) - (b[1] - a[1]) * (gx - a[0])) / d
        ins = (l1 >= 0) & (l2 >= 0) & (l1 + l2 <= 1)
        out[y0:y1 + 1, x0:x1 + 1] |= ins
    return out


def lookup(mask, pix):
    h, w = mask.shape
    inb = (pix[:, 0] >= 0) & (pix[:, 0] < w) & (pix[:, 1] >= 0) & (pix[:, 1] < h)
    hit = np.zeros(len(pix), dtype=bool)
    hit[inb] = mask[pix[inb, 1], pix[inb, 0]]
    return hit


def stats(m):
    ys, xs = np.nonzero(m)
    return np.array([xs.mean(), ys.mean()]), np.array([xs.min(), ys.min(), xs.max(), ys.max()])


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="check_sample.py")
    p.add_argument("capture")
    p.add_argument("--sheet", help="write a contact sheet PNG (frame 0 of every camera, mask edge in red)")
    p.add_argument("--frames", type=int, default=0, help="check only the first N frames (0: all)")
    p.add_argument("--min-inside", type=float, default=0.98)
    p.add_argument("--pp-offset", type=float, nargs=2, default=(0.0, 0.0), metavar=("DX", "DY"),
                   help="negative control: move the principal point by DX DY pixels first")
    a = p.parse_args(argv)
    cap = a.capture
    calib = json.load(open(os.path.join(cap, "calibration.json")))
    assert calib["format"] == "meshcap.calibration.v1"
    V = np.load(os.path.join(cap, "ground_truth", "vertices.npy")).astype(np.float64)
    faces = load_faces(os.path.join(cap, "scan.obj"))
    with open(os.path.join(cap, "scan.obj")) as fh:
        sv = np.array([[float(x) for x in l.split()[1:4]] for l in fh if l.startswith("v ")])
    dev = np.abs(sv - V[0]).max() if sv.shape == V[0].shape else np.inf
    print("frames %d, vertices %d, triangles %d; scan.obj vs vertices.npy[0]: max |diff| %.2e m"
          % (V.shape[0], V.shape[1], len(faces), dev))
    nf = V.shape[0] if a.frames <= 0 else min(a.frames, V.shape[0])
    ok = dev < 1e-5
    all_off = []
    print("inside = fraction of projected vertices in the mask (min / mean over frames)")
    print("camera  strict_min strict_mean  footprint_min footprint_mean  min_IoU  centroid_dx  centroid_dy"
          "  bbox_dx0 dy0 dx1 dy1 (mask - projection, px)")
    sheet_tiles = []
    for cam in calib["cameras"]:
        w, h = cam["width"], cam["height"]
        ins, foot, ious, offs, boffs = [], [], [], [], []
        for f in range(nf):
            mask = load_gray(os.path.join(cap, "ground_truth", "masks", cam["name"], "%06d.png" % f))[..., 0] > 0.5
            uv = project(cam, V[f], a.pp_offset)
            ins.append(lookup(mask, np.rint(uv).astype(int)).mean())
            fl = np.floor(uv).astype(int)
            fp = np.zeros(len(uv), dtype=bool)
            for dx in (0, 1):
                for dy in (0, 1):
                    fp |= lookup(mask, fl + [dx, dy])
            foot.append(fp.mean())
            r = rasterise(uv, faces, w, h)
            ious.append((mask & r).sum() / max((mask | r).sum(), 1))
            cm, bm = stats(mask)
            cr, br = stats(r)
            offs.append(cm - cr)
            boffs.append(bm - br)
            if f == 0 and a.sheet:
                cams_dir = os.path.join(cap, "cameras", cam["name"])
                first = sorted(os.listdir(cams_dir))[0]
                rgb = load_gray(os.path.join(cams_dir, first))[..., :3].copy()
                edge = mask & ~(np.roll(mask, 1, 0) & np.roll(mask, -1, 0) & np.roll(mask, 1, 1) & np.roll(mask, -1, 1))
                rgb[edge] = (1.0, 0.0, 0.0)
                sheet_tiles.append(rgb)
        offs, boffs = np.array(offs), np.array(boffs)
        all_off.append(offs)
        print("%-6s  %10.4f %11.4f  %13.4f %14.4f  %7.4f  %+11.3f  %+11.3f  %+.2f %+.2f %+.2f %+.2f" % (
            cam["name"], min(ins), np.mean(ins), min(foot), np.mean(foot), min(ious),
            offs[:, 0].mean(), offs[:, 1].mean(), *boffs.mean(0)))
        if min(foot) < a.min_inside or min(ious) < 0.98:
            ok = False
    mean_off = np.concatenate(all_off).mean(0)
    print("mean centroid offset over all views: dx %+.3f dy %+.3f px" % tuple(mean_off))
    if np.any(np.abs(mean_off) > 0.15):
        ok = False
    if a.sheet and sheet_tiles:
        n = len(sheet_tiles)
        cols = min(n, 4)
        rows = (n + cols - 1) // cols
        th, tw = sheet_tiles[0].shape[:2]
        S = np.zeros((rows * th, cols * tw, 4), dtype=np.float32)
        S[..., 3] = 1.0
        for k, tile in enumerate(sheet_tiles):
            r, c = divmod(k, cols)
            S[r * th:(r + 1) * th, c * tw:(c + 1) * tw, :3] = tile
        img = bpy.data.images.new("sheet", cols * tw, rows * th)
        img.pixels.foreach_set(S[::-1].ravel())
        img.filepath_raw = os.path.abspath(a.sheet)
        img.file_format = "PNG"
        img.save()
        print("wrote " + a.sheet)
    print("RESULT: " + ("ok" if ok else "FAILED"))
    if not ok:
        sys.exit(1)


main()
