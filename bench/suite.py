"""MeshCap's benchmark suite: every figure next to its peer measured in the same run, the ratio
and the target, as printed tables, markdown (to paste into docs/measurements.md) and JSON.

  python3 bench/suite.py                 the suite (flow silhouette track deform blender accuracy)
  python3 bench/suite.py scaling         time and memory against frames, cameras and mesh size
  python3 bench/suite.py all             both
  python3 bench/suite.py flow accuracy   only these

Run through scripts/bench.sh (which builds first). Writes OUT/<benchmark>.json and .log,
OUT/results.json (everything measured, merged with earlier runs of other benchmarks),
OUT/summary.md and OUT/scaling.md. Never part of CI; nothing here asserts a time.
Standard library only (Debian's python3), so it runs before anything else is installed.
"""

import argparse
import collections
import datetime
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SAMPLE = os.path.join(ROOT, "blend_samples", "cesium_walk")
SUITE = ["flow", "silhouette", "track", "deform", "blender", "accuracy"]

# The paper's Table 1 (de Aguiar et al.; ANCHORS.md): FEAT, CV [1/m], OVLP, VOL, QLT.
PAPER_TABLE1 = [
    ("CAPO", 1207, 65.18, 0.954, 0.032, 0.03),
    ("DANC", 1232, 58.30, 0.956, 0.018, 0.01),
    ("YOGA", 1457, 112.23, 0.937, 0.036, 0.10),
    ("WALK", 2920, 71.78, 0.955, 0.015, 0.01),
    ("DRSS", 3132, 45.72, 0.944, 0.020, 0.01),
]
PAPER_WALK = PAPER_TABLE1[3]
PAPER_TRACK_S = (180.0, 300.0)  # per multi-view frame, Pentium IV 3 GHz
PAPER_DEFORM_FPS = 5.0          # 20k-50k triangles


# ---- running programs


class Failed(Exception):
    pass


Measured = collections.namedtuple("Measured", "wall_s peak_rss_mib cpu_s")


def run(cmd, log_path, echo=True, keep=None, env=None):
    """Runs `cmd` as its own process, copying its output to `log_path` (and to the terminal when
    `echo`, only lines for which `keep(line)` is true if given). Returns its wall seconds, peak
    RSS in MiB and CPU seconds (user + system, less disturbed by a busy machine than wall time),
    from wait4, so every run reports its own maximum."""
    start = time.perf_counter()
    with open(log_path, "w") as log:
        log.write("$ " + " ".join(cmd) + "\n")
        process = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                   text=True, cwd=ROOT, env=env)
        tail = []
        for line in process.stdout:
            log.write(line)
            tail = (tail + [line])[-20:]
            if echo and (keep is None or keep(line)):
                sys.stdout.write("  " + line)
                sys.stdout.flush()
        _, status, usage = os.wait4(process.pid, 0)
        process.returncode = os.waitstatus_to_exitcode(status)
    seconds = time.perf_counter() - start
    if process.returncode != 0:
        raise Failed(f"{' '.join(cmd)} exited with {process.returncode}; last lines:\n"
                     + "".join(tail) + f"(whole output: {log_path})")
    return Measured(seconds, usage.ru_maxrss / 1024.0, usage.ru_utime + usage.ru_stime)


def read_json(path):
    with open(path) as f:
        return json.load(f)


def write_json(path, data):
    with open(path, "w") as f:
        json.dump(data, f, indent=2)
        f.write("\n")


class Context:
    def __init__(self, build, out):
        self.build = os.path.abspath(build)
        self.out = os.path.abspath(out)
        self.cli = os.path.join(self.build, "bin", "meshcap")

    def bench(self, name):
        return os.path.join(self.build, "bench", name)

    def path(self, *parts):
        return os.path.join(self.out, *parts)


# ---- the suite's benchmarks: each returns a dict stored under its name in results.json


def bench_flow(ctx):
    json_path = ctx.path("flow.json")
    # Least of 3 repeats per pair: the first call of a backend also pays its one-off set-up
    # (allocations, thread start), which a tracker's thousands of calls do not.
    seconds, rss, _ = run([ctx.cli, "flow-eval", "--repeat", "3", "--json", json_path],
                          ctx.path("flow.log"))
    data = read_json(json_path)
    data["wall_s"], data["peak_rss_mib"] = seconds, rss
    return data


def bench_silhouette(ctx):
    json_path = ctx.path("silhouette.json")
    seconds, rss, _ = run([ctx.bench("meshcap_silhouette_bench"), "--json", json_path],
                       ctx.path("silhouette.log"))
    data = read_json(json_path)
    data["wall_s"], data["peak_rss_mib"] = seconds, rss
    return data


def bench_track(ctx, frames=4):
    json_path = ctx.path("track.json")
    seconds, rss, _ = run([ctx.bench("meshcap_track_bench"), str(frames), "fast", "--json",
                        json_path], ctx.path("track.log"))
    data = read_json(json_path)
    data["wall_s"], data["process_peak_rss_mib"] = seconds, rss
    return data


def bench_deform(ctx):
    json_path = ctx.path("deform.json")
    seconds, rss, _ = run([ctx.bench("meshcap_deform_bench"), "--frames", "100", "--json",
                        json_path], ctx.path("deform.log"))
    data = read_json(json_path)
    data["wall_s"] = seconds
    return data


def bench_blender(ctx):
    zips = sorted(f for f in os.listdir(ctx.build) if f.startswith("meshcap-addon-")
                  and f.endswith(".zip"))
    if not zips:
        raise Failed(f"{ctx.build}: no meshcap-addon-*.zip (build the add-on first)")
    profile = ctx.path("blender_profile")
    env = dict(os.environ, BLENDER_USER_SCRIPTS=os.path.join(profile, "scripts"),
               BLENDER_USER_CONFIG=os.path.join(profile, "config"))
    blender = ["blender", "-b", "--factory-startup", "--python-exit-code", "1", "--python"]
    run(blender + [os.path.join(ROOT, "scripts", "blender_batch.py"), "--", "--install",
                   os.path.join(ctx.build, zips[-1]), "--only-install"],
        ctx.path("blender_install.log"), echo=False, env=env)
    json_path = ctx.path("deform_vs_blender.json")
    bench = os.path.join(ROOT, "bench", "blender_laplacian_bench.py")
    seconds, rss, _ = run(blender + [bench, "--", "--json", json_path], ctx.path("blender.log"),
                          keep=lambda line: line.startswith("MeshCap bench"), env=env)
    data = read_json(json_path)
    data["wall_s"], data["peak_rss_mib"] = seconds, rss
    return data


def bench_accuracy(ctx):
    out = ctx.path("accuracy")
    shutil.rmtree(out, ignore_errors=True)
    run_s, run_rss, _ = run([ctx.cli, "run", SAMPLE, "-o", out, "--quiet"],
                         ctx.path("accuracy_run.log"))
    run([ctx.cli, "eval", out, "--ground-truth", os.path.join(SAMPLE, "ground_truth")],
        ctx.path("accuracy_eval.log"))
    metrics = read_json(os.path.join(out, "metrics.json"))
    evaluation = read_json(os.path.join(out, "eval.json"))
    frames = len(metrics["frames"])
    summary = metrics["summary"]
    mean_abs_volume = (sum(abs(f["volume_change"]) for f in metrics["frames"]) / frames
                       if frames else float("nan"))
    return {
        "capture": os.path.relpath(SAMPLE, ROOT), "frames": frames,
        "features": metrics["features"], "constraints": metrics["selected"],
        "mean_confidence": metrics["mean_confidence"],
        "overlap": summary["overlap"],
        "volume_change": mean_abs_volume,
        "triangle_quality": summary["triangle_quality"],
        "triangle_quality_change": summary.get("triangle_quality_change"),
        "scan_triangle_quality": metrics.get("scan_triangle_quality"),
        "vertex_error": evaluation["vertex_error"],
        "all_tracks": evaluation.get("all_tracks"),
        "selected_tracks": evaluation.get("selected_tracks"),
        "ground_truth_metrics": evaluation.get("ground_truth_metrics"),
        "timing_s": metrics["timing"], "run_wall_s": run_s, "run_peak_rss_mib": run_rss,
    }


BENCHMARKS = {"flow": bench_flow, "silhouette": bench_silhouette, "track": bench_track,
              "deform": bench_deform, "blender": bench_blender, "accuracy": bench_accuracy}


# ---- the summary: figure, ours, peer, ratio (ours / peer), target, met


def row(figure, ours, peer, ratio, target, met, ours_value=None, peer_value=None):
    return {"figure": figure, "ours": ours, "peer": peer,
            "ratio": None if ratio is None or not math.isfinite(ratio) else ratio,
            "target": target, "met": met, "ours_value": ours_value, "peer_value": peer_value}


def summary_rows(results):
    rows = []
    flow = results.get("flow")
    if flow:
        mean = flow["mean"]
        brox, fast = mean["brox"], mean["fast"]
        deep, dis, farneback = mean["deepflow"], mean["dis"], mean["farneback"]
        rows.append(row("flow brox: mean AEPE, 4 Middlebury pairs", f"{brox['aepe']:.3f} px",
                        f"DeepFlow {deep['aepe']:.3f} px", brox["aepe"] / deep["aepe"],
                        "<= DeepFlow", brox["aepe"] <= deep["aepe"], brox["aepe"], deep["aepe"]))
        rows.append(row("flow brox: s per pair", f"{brox['seconds']:.3f} s",
                        f"DeepFlow {deep['seconds']:.3f} s", brox["seconds"] / deep["seconds"],
                        "<= 0.5 x DeepFlow", brox["seconds"] <= 0.5 * deep["seconds"],
                        brox["seconds"], deep["seconds"]))
        rows.append(row("flow fast: mean AEPE", f"{fast['aepe']:.3f} px",
                        f"DIS medium {dis['aepe']:.3f} px (Farneback {farneback['aepe']:.3f})",
                        fast["aepe"] / dis["aepe"], f"<= 1.5 x brox ({1.5 * brox['aepe']:.3f})",
                        fast["aepe"] <= 1.5 * brox["aepe"], fast["aepe"], dis["aepe"]))
        speedup = brox["seconds"] / fast["seconds"]
        rows.append(row("flow fast: s per pair", f"{fast['seconds']:.3f} s ({speedup:.1f}x brox)",
                        f"DIS medium {dis['seconds']:.3f} s", fast["seconds"] / dis["seconds"],
                        ">= 10x brox's speed", speedup >= 10, fast["seconds"], dis["seconds"]))
    track = results.get("track")
    if track:
        single = track.get("single_image", {})
        size = f"{track['width']}x{track['height']}"
        for ours_key, peer_key, name, peer_name, aim in (
                ("fast_s", "dis_s", "fast", "DIS medium", 0.15),
                ("brox_s", "deepflow_s", "brox", "DeepFlow", 1.5)):
            flow_1004 = single.get("flow_pair", {})
            if ours_key in flow_1004 and peer_key in flow_1004:
                ours, peer = flow_1004[ours_key], flow_1004[peer_key]
                rows.append(row(f"flow {name} at {size}: s per pair (sample frame)",
                                f"{ours:.3f} s", f"{peer_name} {peer:.3f} s", ours / peer,
                                f"<= {aim} s", ours <= aim, ours, peer))
        per_frame = track["s_per_frame"]
        stages = ", ".join(f"{k} {v:.2f}" for k, v in track["stages_s_per_frame"].items())
        rows.append(row(f"tracking (fast): s per multi-view frame, {track['cameras']} x {size} "
                        f"({stages})", f"{per_frame:.2f} s",
                        f"paper {PAPER_TRACK_S[0]:.0f}-{PAPER_TRACK_S[1]:.0f} s",
                        per_frame / PAPER_TRACK_S[0], "<= 5 s", per_frame <= 5.0, per_frame,
                        PAPER_TRACK_S[0]))
        rows.append(row(f"tracking: peak memory, {track['frames']} frames at {size}",
                        f"{track['peak_rss_mib']:.0f} MiB", "", None,
                        "<= 3 GiB at 200 frames (see scaling)", None, track["peak_rss_mib"]))
        if "sift_opencv_s" in single:
            rows.append(row(f"SIFT, one {size} frame (whole image)",
                            f"{single['sift_whole_s']:.3f} s",
                            f"OpenCV SIFT {single['sift_opencv_s']:.3f} s",
                            single["sift_whole_s"] / single["sift_opencv_s"], "", None,
                            single["sift_whole_s"], single["sift_opencv_s"]))
    blender = results.get("blender")
    if blender:
        rows.append(row(f"deformation in Blender, {blender['triangles']:,} triangles, "
                        f"{blender['anchors']} anchors: fps", f"{blender['meshcap_fps']:.1f} fps",
                        f"Laplacian Deform {blender['blender_fps']:.1f} fps",
                        blender["meshcap_fps"] / blender["blender_fps"], ">= 10x Blender",
                        blender["meshcap_fps"] >= 10 * blender["blender_fps"],
                        blender["meshcap_fps"], blender["blender_fps"]))
    deform = results.get("deform")
    if deform:
        rows.append(row(f"deformation native, {deform['triangles']:,} triangles, "
                        f"{deform['constraints']} constraints: fps", f"{deform['fps']:.0f} fps",
                        f"paper {PAPER_DEFORM_FPS:.0f} fps (20k-50k tri)",
                        deform["fps"] / PAPER_DEFORM_FPS, ">= 200 fps", deform["fps"] >= 200,
                        deform["fps"], PAPER_DEFORM_FPS))
    silhouette = results.get("silhouette")
    if silhouette:
        ours, peer = silhouette["per_second"], silhouette["mog2_per_second"]
        size = f"{silhouette['width']}x{silhouette['height']}"
        rows.append(row(f"silhouettes per second at {size}, one image, colour alone",
                        f"{ours:.1f}/s", f"OpenCV MOG2 {peer:.1f}/s", ours / peer, "", None,
                        ours, peer))
        if "per_second_without_recovery" in silhouette:
            # The default pipeline: whole frames of 8 cameras with the multi-view recovery.
            whole = silhouette["per_second_with_recovery"]
            alone = silhouette["per_second_without_recovery"]
            rows.append(row(f"silhouettes per second at {size}, whole frames with the recovery",
                            f"{whole:.1f}/s", f"without the recovery {alone:.1f}/s",
                            whole / alone, ">= 50/s", whole >= 50, whole, alone))
    accuracy = results.get("accuracy")
    if accuracy:
        _, feat, cv, ovlp, vol, qlt = PAPER_WALK
        a = accuracy
        rows.append(row("sample: trajectories (FEAT)", f"{a['features']}", f"paper WALK {feat}",
                        a["features"] / feat, ">= 1000", a["features"] >= 1000, a["features"],
                        feat))
        rows.append(row("sample: mean confidence (CV)", f"{a['mean_confidence']:.1f} 1/m",
                        f"paper WALK {cv:.2f}", a["mean_confidence"] / cv, "", None,
                        a["mean_confidence"], cv))
        rows.append(row("sample: multi-view overlap (OVLP)", f"{100 * a['overlap']:.1f}%",
                        f"paper WALK {100 * ovlp:.1f}%", a["overlap"] / ovlp, ">= 95%",
                        a["overlap"] >= 0.95, a["overlap"], ovlp))
        rows.append(row("sample: mean volume change (VOL)", f"{100 * a['volume_change']:.1f}%",
                        f"paper WALK {100 * vol:.1f}%", a["volume_change"] / vol, "<= 2%",
                        a["volume_change"] <= 0.02, a["volume_change"], vol))
        # The scan's own triangles are far from equilateral (about 0.5 on the sample), so the
        # paper's 0.01-0.10 can only be a change: the mean |quality - the scan's| per triangle.
        change = a["triangle_quality_change"]
        rows.append(row("sample: triangle quality change (QLT)", f"{change:.3f} (absolute "
                        f"{a['triangle_quality']:.3f}, scan {a['scan_triangle_quality']:.3f})",
                        f"paper WALK {qlt:.2f}", change / qlt, "<= 0.02", change <= 0.02,
                        change, qlt))
        # The same measures with ground truth: what the capture lets each reach.
        truth = a.get("ground_truth_metrics") or {}
        if "truth_overlap" in truth:
            rows.append(row("sample: overlap against the exact masks",
                            f"{100 * truth['overlap']:.1f}%",
                            f"the true mesh {100 * truth['truth_overlap']:.1f}%",
                            truth["overlap"] / truth["truth_overlap"], "", None,
                            truth["overlap"], truth["truth_overlap"]))
            rows.append(row("sample: the true mesh's own VOL / QLT change against the scan",
                            f"{100 * truth['truth_volume_change']:.1f}% / "
                            f"{truth['truth_triangle_quality_change']:.3f}", "", None,
                            "", None, truth["truth_triangle_quality_change"]))
        error = a["vertex_error"]
        rows.append(row("sample: mean vertex error", f"{100 * error['mean']:.2f} cm",
                        "paper 1.0-2.2 cm", error["mean"] / 0.022, "<= 2 cm",
                        error["mean"] <= 0.02, error["mean"], 0.022))
        rows.append(row("sample: p95 vertex error", f"{100 * error['p95']:.2f} cm", "", None, "",
                        None, error["p95"]))
        tracks = a.get("all_tracks") or {}
        if tracks.get("count"):
            rows.append(row(f"sample: track error, median ({tracks['count']} points)",
                            f"{100 * tracks['median']:.2f} cm", "paper 1.0-2.2 cm",
                            tracks["median"] / 0.022, "<= 1 cm", tracks["median"] <= 0.01,
                            tracks["median"], 0.022))
            rows.append(row("sample: track error, p95", f"{100 * tracks['p95']:.2f} cm", "", None,
                            "<= 3 cm", tracks["p95"] <= 0.03, tracks["p95"]))
    return rows


def met_text(met):
    return "met" if met is True else "missed" if met is False else "-"


def markdown_table(header, lines):
    out = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    out += ["| " + " | ".join(str(c) for c in line) + " |" for line in lines]
    return "\n".join(out) + "\n"


def summary_markdown(rows):
    return markdown_table(
        ["figure", "MeshCap", "peer", "ratio", "target", ""],
        [[r["figure"], r["ours"], r["peer"] or "-",
          "-" if r["ratio"] is None else f"{r['ratio']:.3g}", r["target"] or "-",
          met_text(r["met"])] for r in rows])


def table1_markdown(accuracy):
    lines = [[name, feat, f"{cv:.2f}", f"{100 * o:.1f}%", f"{100 * v:.1f}%", f"{q:.2f}", "-"]
             for name, feat, cv, o, v, q in PAPER_TABLE1]
    a = accuracy
    error = a["vertex_error"]
    lines.append([f"**MeshCap, {os.path.basename(a['capture'])}** ({a['frames']} frames)",
                  a["features"], f"{a['mean_confidence']:.2f}", f"{100 * a['overlap']:.1f}%",
                  f"{100 * a['volume_change']:.1f}%", f"{a['triangle_quality_change']:.3f}",
                  f"{100 * error['mean']:.2f} / {100 * error['p95']:.2f} cm"])
    return markdown_table(["SEQ", "FEAT", "CV [1/m]", "OVLP", "VOL", "QLT (change)",
                           "vertex error mean / p95"], lines)


# ---- scaling: time and memory against frames, cameras and mesh size


def fit_growth(sizes, values):
    """Least-squares slope of log(value) against log(size): 1 is linear. Also the factor per
    doubling of the size (2 ** slope)."""
    points = [(math.log(s), math.log(v)) for s, v in zip(sizes, values) if s > 0 and v > 0]
    if len(points) < 2:
        return {"slope": None, "per_doubling": None, "steps": []}
    mx = sum(p[0] for p in points) / len(points)
    my = sum(p[1] for p in points) / len(points)
    sxx = sum((p[0] - mx) ** 2 for p in points)
    if sxx == 0:
        return {"slope": None, "per_doubling": None, "steps": []}
    slope = sum((p[0] - mx) * (p[1] - my) for p in points) / sxx
    # Between neighbouring sizes, per doubling: a fixed cost shows as steps rising towards 2.
    steps = [math.exp((b[1] - a[1]) * math.log(2) / (b[0] - a[0]))
             for a, b in zip(points, points[1:]) if b[0] != a[0]]
    return {"slope": slope, "per_doubling": 2.0 ** slope, "steps": steps}


def fit_line(sizes, values):
    """Least-squares value = intercept + rate * size (memory: a fixed base plus a per-unit cost)."""
    n = len(sizes)
    if n < 2:
        return {"intercept": None, "rate": None}
    mx, my = sum(sizes) / n, sum(values) / n
    sxx = sum((x - mx) ** 2 for x in sizes)
    if sxx == 0:
        return {"intercept": None, "rate": None}
    rate = sum((x - mx) * (y - my) for x, y in zip(sizes, values)) / sxx
    return {"intercept": my - rate * mx, "rate": rate}


def growth_words(slope):
    if slope is None:
        return "?"
    if slope < 0.85:
        return "sub-linear"
    if slope <= 1.15:
        return "linear"
    return "super-linear"


# The capture's cameras stand on a ring 45 degrees apart: subsets spread around it.
CAMERA_SUBSETS = {2: "0,4", 3: "0,3,5", 4: "0,2,4,6", 5: "0,2,3,5,6", 6: "0,1,3,4,5,7",
                  7: "0,1,2,3,4,5,6", 8: ""}


def scaling_capture_run(ctx, size, frames, cameras, keep):
    name = f"f{frames}_c{cameras}_{size}px"
    capture = ctx.path("scaling", name)
    command = [ctx.bench("meshcap_bench_capture"), SAMPLE, capture, "--size", str(size),
               "--frames", str(frames)]
    if CAMERA_SUBSETS[cameras]:
        command += ["--cameras", CAMERA_SUBSETS[cameras]]
    run(command, ctx.path("scaling", name + "_make.log"), echo=False)
    out = capture + "_out"
    shutil.rmtree(out, ignore_errors=True)
    wall, rss, cpu = run([ctx.cli, "run", capture, "-o", out, "--quiet"],
                         ctx.path("scaling", name + "_run.log"), echo=False)
    timing = read_json(os.path.join(out, "metrics.json"))["timing"]
    result = {"frames": frames, "cameras": cameras, "size": size, "wall_s": wall,
              "cpu_s": cpu, "peak_rss_mib": rss, "timing_s": timing}
    if not keep:
        shutil.rmtree(capture, ignore_errors=True)
        shutil.rmtree(out, ignore_errors=True)
    print(f"  {frames:4d} frames x {cameras} cameras at {size}px: track {timing['track']:7.1f} s "
          f"({timing['track'] / frames:.2f} s/frame), deform {timing['deform']:6.2f} s, "
          f"run {wall:6.1f} s (CPU {cpu:6.1f} s), peak {rss:6.0f} MiB")
    sys.stdout.flush()
    return result


def scaling_mesh_run(ctx, triangles, frames):
    json_path = ctx.path("scaling", f"mesh_{triangles}.json")
    wall, rss, cpu = run([ctx.bench("meshcap_deform_bench"), "--triangles", str(triangles),
                          "--frames", str(frames), "--json", json_path],
                         ctx.path("scaling", f"mesh_{triangles}.log"), echo=False)
    data = read_json(json_path)
    result = {"triangles": data["triangles"], "vertices": data["vertices"],
              "precompute_s": data["precompute_s"], "ms_per_frame": data["ms_per_frame"],
              "cpu_ms_per_frame": data.get("cpu_ms_per_frame"),
              "wall_s": wall, "cpu_s": cpu, "peak_rss_mib": rss}
    print(f"  {data['triangles']:7d} triangles: precompute {data['precompute_s']:6.2f} s, "
          f"{data['ms_per_frame']:7.2f} ms/frame (CPU {data.get('cpu_ms_per_frame', 0):.2f}), "
          f"peak {rss:6.0f} MiB")
    sys.stdout.flush()
    return result


def bench_scaling(ctx, size, frames_list, cameras_list, triangles_list, parts, previous,
                  keep=False):
    """Runs the `parts` (frames, cameras, mesh) asked for; the others' runs come from `previous`
    (the last results), so one part can be re-measured and all fits recomputed."""
    os.makedirs(ctx.path("scaling"), exist_ok=True)
    previous = previous or {}
    base_frames = min(frames_list)
    if "frames" in parts or "cameras" in parts:
        print(f"captures: the sample ({os.path.relpath(SAMPLE, ROOT)}, 24 frames x 8 cameras at "
              f"320x320) at {size}x{size}, extended by ping-pong, written to "
              f"{os.path.relpath(ctx.path('scaling'), ROOT)}/ and removed after each run")
    if "frames" in parts:
        by_frames = [scaling_capture_run(ctx, size, frames, max(cameras_list), keep)
                     for frames in frames_list]
    else:
        by_frames = previous.get("frames", {}).get("runs", [])
    if "cameras" in parts:
        by_cameras = []
        for cameras in cameras_list:
            reuse = [r for r in by_frames if r["frames"] == base_frames
                     and r["cameras"] == cameras and r["size"] == size]
            by_cameras.append(reuse[0] if reuse else
                              scaling_capture_run(ctx, size, base_frames, cameras, keep))
    else:
        by_cameras = previous.get("cameras", {}).get("runs", [])
    if "mesh" in parts:
        by_mesh = [scaling_mesh_run(ctx, t, 100) for t in triangles_list]
    else:
        by_mesh = previous.get("mesh", {}).get("runs", [])

    def fits(runs, key):
        sizes = [r[key] for r in runs]
        return {
            "track_s": fit_growth(sizes, [r["timing_s"]["track"] for r in runs]),
            "deform_s": fit_growth(sizes, [r["timing_s"]["deform"] for r in runs]),
            "run_s": fit_growth(sizes, [r["wall_s"] for r in runs]),
            "run_cpu_s": fit_growth(sizes, [r["cpu_s"] for r in runs]),
            "peak_rss": fit_growth(sizes, [r["peak_rss_mib"] for r in runs]),
            "peak_rss_line_mib": fit_line(sizes, [r["peak_rss_mib"] for r in runs]),
        }

    mesh_sizes = [r["triangles"] for r in by_mesh]
    return {
        "size": size, "source": os.path.relpath(SAMPLE, ROOT),
        "inputs": "sample frames resized and extended by ping-pong (0..23..0..); camera subsets "
                  "spread around the ring; meshes: the scan midpoint-subdivided then decimated",
        "frames": {"runs": by_frames, "fit": fits(by_frames, "frames")},
        "cameras": {"runs": by_cameras, "fit": fits(by_cameras, "cameras")},
        "mesh": {"runs": by_mesh, "fit": {
            "ms_per_frame": fit_growth(mesh_sizes, [r["ms_per_frame"] for r in by_mesh]),
            "cpu_ms_per_frame": fit_growth(mesh_sizes,
                                           [r.get("cpu_ms_per_frame") or 0 for r in by_mesh]),
            "precompute_s": fit_growth(mesh_sizes, [r["precompute_s"] for r in by_mesh]),
            "peak_rss": fit_growth(mesh_sizes, [r["peak_rss_mib"] for r in by_mesh]),
            "peak_rss_line_mib": fit_line(mesh_sizes, [r["peak_rss_mib"] for r in by_mesh])}},
    }


def slope_text(fit):
    if fit["slope"] is None:
        return "-"
    steps = ", ".join(f"{x:.2f}x" for x in fit.get("steps", []))
    return (f"{fit['per_doubling']:.2f}x per doubling, slope {fit['slope']:.2f} "
            f"({growth_words(fit['slope'])}; steps {steps})")


def scaling_markdown(scaling):
    size = scaling["size"]
    lines = []
    for kind, unit in (("frames", "frames"), ("cameras", "cameras")):
        block = scaling[kind]
        for r in block["runs"]:
            t = r["timing_s"]
            lines.append([f"{r['frames']} frames x {r['cameras']} cameras, {size}px",
                          f"{t['track']:.1f} s ({t['track'] / r['frames']:.2f} s/frame)",
                          f"{t['deform']:.2f} s",
                          f"{r['wall_s']:.1f} s (CPU {r['cpu_s']:.1f} s)",
                          f"{r['peak_rss_mib']:.0f} MiB"])
        fit = block["fit"]
        line = fit["peak_rss_line_mib"]
        memory = slope_text(fit["peak_rss"])
        if line["rate"] is not None:
            memory += f"; {line['intercept']:.0f} MiB + {line['rate']:.1f} MiB per {unit[:-1]}"
        lines.append([f"growth with {unit}", slope_text(fit["track_s"]),
                      slope_text(fit["deform_s"]),
                      slope_text(fit["run_s"]) + "; CPU " + slope_text(fit["run_cpu_s"]), memory])
    table = markdown_table(
        ["input", "tracking (fast)", "deformation", "whole `meshcap run`", "peak RSS"], lines)
    mesh_lines = []
    for r in scaling["mesh"]["runs"]:
        cpu = r.get("cpu_ms_per_frame")
        mesh_lines.append([f"{r['triangles']:,} triangles ({r['vertices']:,} vertices)",
                           f"{r['precompute_s']:.2f} s",
                           f"{r['ms_per_frame']:.2f} ms" + (f" (CPU {cpu:.2f} ms)" if cpu else ""),
                           f"{r['peak_rss_mib']:.0f} MiB"])
    fit = scaling["mesh"]["fit"]
    line = fit["peak_rss_line_mib"]
    memory = slope_text(fit["peak_rss"])
    if line["rate"] is not None:
        memory += f"; {line['intercept']:.0f} MiB + {1000 * line['rate']:.2f} MiB per 1k triangles"
    per_frame = slope_text(fit["ms_per_frame"])
    if fit.get("cpu_ms_per_frame", {}).get("slope") is not None:
        per_frame += "; CPU " + slope_text(fit["cpu_ms_per_frame"])
    mesh_lines.append(["growth with triangles", slope_text(fit["precompute_s"]), per_frame,
                       memory])
    table += "\n" + markdown_table(
        ["mesh (50 constraints, 100 frames)", "precompute", "per frame", "peak RSS"], mesh_lines)
    return table


# ---- machine and main


def machine():
    info = {"cores": os.cpu_count(), "python": platform.python_version(),
            "kernel": platform.release()}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
        with open("/proc/meminfo") as f:
            info["memory_gib"] = round(int(f.readline().split()[1]) / 2**20, 1)
        with open("/etc/debian_version") as f:
            info["debian"] = f.read().strip()
        info["load_average"] = os.getloadavg()
    except OSError:
        pass
    return info


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*",
                        help=f"benchmarks: {' '.join(SUITE)}, scaling, all (default: the suite)")
    parser.add_argument("--build", default=os.environ.get("BUILD_DIR", "build"))
    parser.add_argument("--out", default=os.environ.get("OUT", "out/bench"))
    parser.add_argument("--track-frames", type=int, default=4,
                        help="frames of the 8 x 1004x1004 tracking run")
    parser.add_argument("--scaling-size", type=int, default=320,
                        help="frame size of the scaling captures [px]")
    parser.add_argument("--scaling-frames", default="50,100,200")
    parser.add_argument("--scaling-cameras", default="4,6,8")
    parser.add_argument("--scaling-triangles", default="10000,50000,200000")
    parser.add_argument("--scaling-parts", default="frames,cameras,mesh",
                        help="which scaling series to measure now (the others are kept from "
                             "the last results.json; empty: only recompute the fits)")
    parser.add_argument("--keep", action="store_true", help="keep the scaling captures")
    args = parser.parse_args(argv)
    names = args.names or SUITE
    if "all" in names:
        names = SUITE + ["scaling"]
    for name in names:
        if name not in BENCHMARKS and name != "scaling":
            parser.error(f"unknown benchmark '{name}' (one of {', '.join(SUITE)}, scaling, all)")
    os.chdir(ROOT)
    ctx = Context(args.build, args.out)
    os.makedirs(ctx.out, exist_ok=True)
    results_path = ctx.path("results.json")
    results = read_json(results_path) if os.path.exists(results_path) else {}
    results.setdefault("benchmarks", {})
    results["machine"] = machine()
    started = time.perf_counter()
    failures = []
    for name in names:
        print(f"== {name}")
        sys.stdout.flush()
        t0 = time.perf_counter()
        load_at_start = os.getloadavg()[0]
        try:
            if name == "scaling":
                data = bench_scaling(
                    ctx, args.scaling_size, [int(x) for x in args.scaling_frames.split(",")],
                    [int(x) for x in args.scaling_cameras.split(",")],
                    [int(x) for x in args.scaling_triangles.split(",")],
                    [p for p in args.scaling_parts.split(",") if p],
                    results["benchmarks"].get("scaling"), args.keep)
            elif name == "track":
                data = bench_track(ctx, args.track_frames)
            else:
                data = BENCHMARKS[name](ctx)
        except Failed as e:
            print(f"  FAILED: {e}")
            failures.append(name)
            continue
        data["measured_at"] = datetime.datetime.now(datetime.timezone.utc).isoformat(
            timespec="seconds")
        data["benchmark_s"] = time.perf_counter() - t0
        # Other jobs on the machine slow wall times down: keep the load each figure ran under.
        data["load_average"] = [load_at_start, os.getloadavg()[0]]
        results["benchmarks"][name] = data
        write_json(ctx.path(name + ".json"), data)
        print(f"  ({data['benchmark_s']:.0f} s)")
    results["last_run_s"] = time.perf_counter() - started

    measured = results["benchmarks"]
    rows = summary_rows(measured)
    results["summary"] = rows
    write_json(results_path, results)
    m = results["machine"]
    loads = [x for name, data in measured.items() if name != "scaling"
             for x in data.get("load_average", [])]
    heading = (f"Measured {datetime.date.today().isoformat()} on {m.get('cores')} cores "
               f"({m.get('cpu', '?')}), {m.get('memory_gib', '?')} GiB, Debian "
               f"{m.get('debian', '?')}"
               + (f", load average {min(loads):.0f}" if loads else "")
               + (f"-{max(loads):.0f}" if loads and round(max(loads)) > round(min(loads))
                  else "")
               + "; ratio = MeshCap / peer.\n\n")
    markdown = heading + summary_markdown(rows)
    if "accuracy" in measured:
        markdown += "\n" + table1_markdown(measured["accuracy"])
    with open(ctx.path("summary.md"), "w") as f:
        f.write(markdown)
    if rows:
        print("\n== summary (markdown, also in " + os.path.relpath(ctx.path("summary.md"), ROOT)
              + ")")
        print(markdown)
    if "scaling" in measured:
        table = scaling_markdown(measured["scaling"])
        with open(ctx.path("scaling.md"), "w") as f:
            f.write(table)
        print("== scaling (markdown, also in " + os.path.relpath(ctx.path("scaling.md"), ROOT)
              + ")")
        print(table)
    print(f"this run: {results['last_run_s']:.0f} s; results: "
          f"{os.path.relpath(results_path, ROOT)}")
    if failures:
        print("FAILED: " + ", ".join(failures))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
