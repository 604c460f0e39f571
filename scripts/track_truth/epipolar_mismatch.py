import sys
import os
HERE = os.path.dirname(os.path.abspath(__file__))
exec(open(os.path.join(HERE, 'tracks2d.py')).read().split("mis_b = []")[0])
rows = []
for ti in range(len(tracks)):
    T = tracks[ti]; a, b = pairs[T['pair']]; t0 = T['birth']; i0 = t0 - T['first']
    pa, pb = T['seq'][0][i0].astype(float), T['seq'][1][i0].astype(float)
    ha = hit(gt[t0], *ray(cams[a], pa)); hb = hit(gt[t0], *ray(cams[b], pb))
    if ha is None or hb is None: continue
    oa, da = ray(cams[a], pa); ob, db = ray(cams[b], pb); w = np.cross(da, db)
    if abs((ob - oa) @ w) / np.linalg.norm(w) > 0.0033: continue
    # epipolar direction in b at pb: project points along ray a near A
    A = ha[2]; e = proj(cams[b], (A + 0.01 * da)[None])[0] - proj(cams[b], (A - 0.01 * da)[None])[0]; e /= np.linalg.norm(e)
    m = pb - proj(cams[b], A[None])[0]
    ea = proj(cams[a], (hb[2] + 0.01 * db)[None])[0] - proj(cams[a], (hb[2] - 0.01 * db)[None])[0]; ea /= np.linalg.norm(ea)
    ma = pa - proj(cams[a], hb[2][None])[0]
    # sign convention: positive = farther along ray a (deeper) 
    rows.append((T['pair'], m @ e, ma @ ea, np.linalg.norm(m)))
rows = np.array(rows)
print('n', len(rows), 'mismatch along epipolar (b: + = deeper on ray a): median %.2f mean %.2f; in a: median %.2f mean %.2f' % (np.median(rows[:, 1]), rows[:, 1].mean(), np.median(rows[:, 2]), rows[:, 2].mean()))
for p in sorted(set(rows[:, 0].astype(int))):
    s = rows[:, 0] == p
    print(' pair', pairs[p], 'n', s.sum(), 'b-along-epi median %.2f' % np.median(rows[s, 1]), 'a-along-epi median %.2f' % np.median(rows[s, 2]))
