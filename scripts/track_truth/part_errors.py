# The vertex error of a `meshcap run` by mesh part (connected component after welding
# coincident vertices): per part its trajectories, constraints and mean error, and the error on
# the parts where no trajectory starts (docs/second_subject.md).
# usage: part_errors.py RUN_OUT CAPTURE [ROWS]
import json, sys
import numpy as np

out, capture = sys.argv[1], sys.argv[2]
rows_shown = int(sys.argv[3]) if len(sys.argv) > 3 else 15
run = json.load(open(out + '/run.json'))
raw = open(out + '/anim.pc2', 'rb').read()
vertex_count = int(np.frombuffer(raw[16:20], '<i4')[0])
samples = int(np.frombuffer(raw[28:32], '<i4')[0])
anim = np.frombuffer(raw[32:], '<f4').reshape(samples, vertex_count, 3)
truth = np.load(capture + '/ground_truth/vertices.npy')[run['frames']]

V, F = [], []
for line in open(capture + '/scan.obj'):
    if line.startswith('v '):
        V.append([float(x) for x in line.split()[1:4]])
    elif line.startswith('f '):
        F.append([int(x.split('/')[0]) - 1 for x in line.split()[1:]])
V = np.array(V)
# Union-find over the faces, coincident vertices (UV seams) welded first.
weld, first_at = np.zeros(len(V), int), {}
for i, v in enumerate(np.round(V, 5)):
    weld[i] = first_at.setdefault(tuple(v), i)
parent = list(range(len(V)))
def root(a):
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a
for f in F:
    for b in f[1:]:
        x, y = root(weld[f[0]]), root(weld[b])
        if x != y:
            parent[x] = y
_, part = np.unique([root(weld[i]) for i in range(len(V))], return_inverse=True)
parts = part.max() + 1

constraints = np.bincount(part[run['target_vertices']], minlength=parts)
tracks = np.load(out + '/tracks.npz')['positions']
known = np.isfinite(tracks[:, :, 0])
trajectories = np.zeros(parts, int)
for n in range(tracks.shape[1]):
    f = int(np.argmax(known[:, n]))
    trajectories[part[np.argmin(np.linalg.norm(anim[f] - tracks[f, n], axis=1))]] += 1
error = np.linalg.norm(anim - truth, axis=2)  # frames x vertices
total = error.sum()
order = sorted(range(parts), key=lambda c: -error[:, part == c].mean())
print('%d parts, %d vertices, mean error %.1f mm' % (parts, len(V), 1e3 * error.mean()))
for c in order[:rows_shown]:
    m = part == c
    print('part %2d: %4d vertices, %3d trajectories, %2d constraints, mean error %4.0f mm, '
          '%4.1f %% of the error' % (c, m.sum(), trajectories[c], constraints[c],
                                     1e3 * error[:, m].mean(), 100 * error[:, m].sum() / total))
for name, empty in (('trajectory', trajectories == 0), ('constraint', constraints == 0)):
    m = empty[part]
    if m.any() and (~m).any():
        print('parts with no %s: %d, %d vertices, mean error %.0f mm (the others %.0f), '
              '%.0f %% of the error' % (name, empty.sum(), m.sum(), 1e3 * error[:, m].mean(),
                                        1e3 * error[:, ~m].mean(), 100 * error[:, m].sum() / total))
