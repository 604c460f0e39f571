# The selected constraints of a `meshcap run` against the ground truth, by body part: each
# constraint's track position against the true position of its target vertex at its first
# known frame (for a late trajectory: what its association pass left it) and over its life,
# the largest drift of that offset, and the share that start after the first frame.
import json
import sys

import numpy as np

run_dir, capture = sys.argv[1], sys.argv[2]
truth = np.load(capture + '/ground_truth/vertices.npy').astype(float)
run = json.load(open(run_dir + '/run.json'))
selected, targets = np.array(run['selected_tracks']), np.array(run['target_vertices'])
tracks = np.load(run_dir + '/tracks.npz')
P, C = tracks['positions'].astype(float), tracks['confidence'].astype(float)
# Parts of the rest pose (z up): legs below half the height, head the top 25 cm, arms beside.
V0 = truth[0]
z, top, side = V0[:, 2], V0[:, 2].max(), np.abs(V0[:, 0] - V0[:, 0].mean())
part = np.where(z <= 0.5 * top, 'legs',
                np.where(z > top - 0.25, 'head', np.where(side > 0.22, 'arms', 'torso')))
rows = {}
for n, v in zip(selected, targets):
    alive = np.where(C[:, n] > 0)[0]
    offset = P[alive, n] - truth[alive, v]
    error = np.linalg.norm(offset, axis=1)
    drift = np.linalg.norm(offset - offset[0], axis=1).max()
    rows.setdefault(part[v], []).append((len(alive), error[0], error.mean(), drift, alive[0] > 0))
for name, values in rows.items():
    r = np.array(values, dtype=float)
    first, mean, drift = (np.median(r[:, k]) * 1e3 for k in (1, 2, 3))
    print(f'{name:6s} n {len(r):3d}  frames alive {r[:, 0].mean():4.1f}  medians: error at the '
          f'first frame {first:5.1f} mm, mean error {mean:5.1f} mm, largest drift {drift:5.1f} mm'
          f'  late {r[:, 4].mean():.2f}')
