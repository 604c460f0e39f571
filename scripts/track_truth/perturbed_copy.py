# A copy of a capture whose frames carry invisible noise: each channel of each pixel moved by a
# uniform integer in [-AMPLITUDE, AMPLITUDE] (seeded), written as PNG; calibration, plates and
# scan copied as they are. For the sensitivity of a run to pixel changes no one can see
# (docs/measurements.md, "Sensitivity"). AMPLITUDE 0 writes the decoded frames exactly.
# ground_truth/ is not copied: evaluate with `meshcap eval RUN --ground-truth CAPTURE/ground_truth`.
# usage: PYTHONPATH=build/addon python3 perturbed_copy.py CAPTURE OUT AMPLITUDE SEED
import os, shutil, struct, sys, zlib
import numpy as np
from meshcap import _core

source, target, amplitude, seed = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])


def write_png(path, bgr):
    rgb = np.ascontiguousarray(bgr[:, :, ::-1])
    height, width = rgb.shape[:2]
    rows = b''.join(b'\x00' + rgb[y].tobytes() for y in range(height))

    def chunk(kind, data):
        return (struct.pack('>I', len(data)) + kind + data
                + struct.pack('>I', zlib.crc32(kind + data) & 0xffffffff))
    header = struct.pack('>IIBBBBB', width, height, 8, 2, 0, 0, 0)
    with open(path, 'wb') as f:
        f.write(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', header) + chunk(b'IDAT', zlib.compress(rows, 1))
                + chunk(b'IEND', b''))


if os.path.exists(target):
    sys.exit(f'{target} exists')
os.makedirs(os.path.join(target, 'cameras'))
for name in os.listdir(source):
    if name in ('cameras', 'ground_truth'):
        continue
    path = os.path.join(source, name)
    (shutil.copytree if os.path.isdir(path) else shutil.copy)(path, os.path.join(target, name))
capture = _core.open_capture(source)
reader = _core.SilhouetteExtractor(capture)
rng = np.random.default_rng(seed)
for camera in capture.cameras:
    folder = os.path.join(target, 'cameras', camera.name)
    os.makedirs(folder)
    for frame in range(capture.frame_count):
        image = reader.frame(camera.name, frame).astype(np.int16)
        if amplitude:
            image += rng.integers(-amplitude, amplitude + 1, image.shape).astype(np.int16)
        write_png(os.path.join(folder, '%06d.png' % frame), np.clip(image, 0, 255).astype(np.uint8))
