"""meshcap.core.pc2: the PC2 layout of native/io/pc2.h, and the Mesh Cache frame mapping."""

import os
import struct
import subprocess

import numpy as np
import pytest

from meshcap.core import pc2


def test_header_and_body_are_the_documented_bytes(tmp_path):
    samples = np.arange(2 * 3 * 3, dtype=np.float32).reshape(2, 3, 3) / 8
    path = tmp_path / "a.pc2"
    pc2.write(path, samples, start_frame=5, sample_rate=2)
    data = path.read_bytes()
    assert data[:12] == b"POINTCACHE2\0"
    assert struct.unpack("<iiffi", data[12:32]) == (1, 3, 5.0, 2.0, 2)
    assert len(data) == 32 + 2 * 3 * 3 * 4
    assert np.array_equal(np.frombuffer(data[32:], "<f4").reshape(2, 3, 3), samples)
    read, start, rate = pc2.read(path)
    assert np.array_equal(read, samples) and (start, rate) == (5.0, 2.0)
    assert [p.name for p in tmp_path.iterdir()] == ["a.pc2"]  # no temporary left behind


def test_rewrite_replaces_the_file(tmp_path):
    path = tmp_path / "a.pc2"
    pc2.write(path, np.zeros((4, 2, 3)))
    pc2.write(path, np.ones((1, 2, 3)))
    read, _, _ = pc2.read(path)
    assert read.shape == (1, 2, 3) and read.max() == 1.0


def test_bad_input_names_the_file(tmp_path):
    path = tmp_path / "bad.pc2"
    with pytest.raises(ValueError, match="bad.pc2.*NaN"):
        pc2.write(path, np.full((1, 2, 3), np.nan))
    assert not path.exists()
    path.write_bytes(b"POINTCACHE2\0" + struct.pack("<iiffi", 1, 2, 0, 1, 3) + b"\0" * 24)
    with pytest.raises(ValueError, match="bad.pc2.*3 samples of 2 points"):
        pc2.read(path)
    path.write_bytes(b"not a cache")
    with pytest.raises(ValueError, match="not a PC2"):
        pc2.read(path)


def test_reads_the_clis_anim_pc2(tmp_path):
    """The same reader on the native writer's output: header and size agree with the scan."""
    from conftest import SAMPLE, meshcap_cli

    cli = meshcap_cli()
    out = tmp_path / "cli"
    subprocess.run([cli, "run", SAMPLE, "-o", str(out), "--frames", "0:2", "--cache",
                    str(tmp_path / "cache"), "-q"], check=True)
    samples, start, rate = pc2.read(out / "anim.pc2")
    vertices = sum(1 for line in open(os.path.join(SAMPLE, "scan.obj")) if line.startswith("v "))
    assert samples.shape == (2, vertices, 3) and rate == 1.0 and start == 0.0
    rewritten = tmp_path / "again.pc2"
    pc2.write(rewritten, samples, start, rate)
    assert rewritten.read_bytes() == (out / "anim.pc2").read_bytes()


def test_frame_mapping_plays_capture_frame_f_at_offset_plus_f():
    for frames, offset in (([0, 1, 2, 3], 1), ([4, 5, 6], 10), ([2, 4, 6, 8], 1), ([7], -3)):
        mapping = pc2.frame_mapping(frames, offset)
        for sample, f in enumerate(frames):
            # Blender's Mesh Cache reads sample frame_scale * scene_frame - frame_start.
            played = mapping["frame_scale"] * (offset + f) - mapping["frame_start"]
            assert abs(played - sample) < 1e-9, (frames, offset, f, played)
        assert mapping["start_frame"] == offset + frames[0]


def test_uneven_frames_are_refused():
    with pytest.raises(ValueError, match="evenly spaced"):
        pc2.frame_mapping([0, 1, 3], 1)
    with pytest.raises(ValueError, match="no frames"):
        pc2.frame_mapping([], 1)


def test_batch_mesh_cache_option():
    from meshcap import batch

    base = ["--capture", "c", "--save", "o.blend"]
    assert batch.parse_args(base).mesh_cache is None  # shape keys
    assert batch.parse_args(base + ["--mesh-cache"]).mesh_cache == ""  # next to the .blend
    assert batch.parse_args(base + ["--mesh-cache", "a.pc2"]).mesh_cache == "a.pc2"
