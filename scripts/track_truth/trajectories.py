# 3D trajectories vs ground truth: drift of the offset (as /work/exp/drift.py), exact signed
import os
HERE = os.path.dirname(os.path.abspath(__file__))
# distance to the true surface, pairwise-distance ratio of the selected constraints.
import sys, numpy as np
S, R = sys.argv[1], sys.argv[2]
exec(open(os.path.join(HERE, 'geom.py')).read())
S, R = sys.argv[1], sys.argv[2]
gt = np.load(S + '/ground_truth/vertices.npy').astype(float)
tr = np.load(R + '/tracks.npz'); P = tr['positions'].astype(float); C = tr['confidence'].astype(float)
sel = tr['selected']
T, H = C.shape; first = np.argmax(C > 0, 0)
assoc = np.array([int(np.argmin(np.linalg.norm(gt[first[h]] - P[first[h], h], axis=1))) for h in range(H)])
out = {}
for h in range(H):
    s = first[h]; o0 = P[s, h] - gt[s][assoc[h]]
    for t in range(T):
        if C[t, h] > 0: out.setdefault(abs(t - s), []).append(np.linalg.norm(P[t, h] - gt[t][assoc[h]] - o0))
print('trajectories', H, 'selected', sel.sum())
print('drift of offset: ' + '  '.join('age %d: %.1f/%.1f' % (a, np.median(out[a]) * 1e3, np.percentile(out[a], 90) * 1e3) for a in (3, 6, 12, 18) if a in out) + ' mm (median/p90)')
sd0 = []; sda = []
for h in range(H):
    s = first[h]; sd0.append(signed(gt[s], P[s, h]))
for t in range(0, T, 3):
    for h in np.where(C[t] > 0)[0]: sda.append(signed(gt[t], P[t, h]))
sd0 = np.array(sd0) * 1e3; sda = np.array(sda) * 1e3
print('signed distance (exact) first frame: median %.1f mean %.1f mm; all (every 3rd frame): median %.1f mean %.1f |.| median %.1f p90 %.1f mm' % (np.median(sd0), sd0.mean(), np.median(sda), sda.mean(), np.median(np.abs(sda)), np.percentile(np.abs(sda), 90)))
if sel.sum() > 2:
    idx = np.where(sel)[0]; rat = []
    for t in range(T):
        k = [h for h in idx if C[t, h] > 0]
        for i in range(len(k)):
            for j in range(i + 1, len(k)):
                a, b = k[i], k[j]
                dt = np.linalg.norm(gt[t][assoc[a]] - gt[t][assoc[b]])
                if dt > 0.05: rat.append(np.linalg.norm(P[t, a] - P[t, b]) / dt)
    print('selected pairwise distance ratio median %.4f' % np.median(rat))
