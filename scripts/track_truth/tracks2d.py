# 2D drift and correspondence mismatch of the tracker's 2D tracks against the ground truth.
import os
HERE = os.path.dirname(os.path.abspath(__file__))
import sys, json, struct, numpy as np
S, CACHE = sys.argv[1], sys.argv[2]
MAXN = int(sys.argv[3]) if len(sys.argv) > 3 else 600
RD = float(sys.argv[4]) if len(sys.argv) > 4 else 0.0033
cal = json.load(open(S + '/calibration.json'))
cams = []
for c in cal['cameras']:
    K = np.array(c['K']); R = np.array(c['R']); t = np.array(c['t'])
    cams.append(dict(K=K, R=R, t=t, C=-R.T @ t, Ki=np.linalg.inv(K), name=c['name']))
def proj(c, X):
    x = (c['R'] @ X.T).T + c['t']; p = (c['K'] @ x.T).T
    return p[:, :2] / p[:, 2:3]
def ray(c, p):
    d = c['R'].T @ (c['Ki'] @ np.array([p[0], p[1], 1.0])); return c['C'], d / np.linalg.norm(d)
gt = np.load(S + '/ground_truth/vertices.npy').astype(float)
exec(open(os.path.join(HERE, 'geom.py')).read())  # Fc, hit, at, closest, signed
raw = open(CACHE + '/state.bin', 'rb').read(); o = 8
ks, = struct.unpack_from('<i', raw, o); o += 4 + ks
phase, step, bd = struct.unpack_from('<iii', raw, o); o += 12
feat, corr, cnt = struct.unpack_from('<qqq', raw, o); o += 24
tracks = []
def pts(o):
    n, = struct.unpack_from('<i', raw, o); a = np.frombuffer(raw, '<f4', 2 * n, o + 4).reshape(n, 2); return a, o + 4 + 8 * n
for _ in range(cnt):
    birth, pair = struct.unpack_from('<ii', raw, o); o += 10
    sides = []
    for s in range(2):
        af, o = pts(o); bf, o = pts(o); sides.append((af, bf))
    first = birth - len(sides[0][1])
    seq = [np.concatenate([sd[1][::-1], sd[0]]) for sd in sides]
    tracks.append(dict(birth=birth, pair=pair, first=first, seq=seq))
print('tracks', len(tracks), 'phase', phase)
# infer camera pairs from epipolar residual
def Fm(a, b):
    ca, cb = cams[a], cams[b]; R = cb['R'] @ ca['R'].T; t = cb['t'] - R @ ca['t']
    tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
    return cb['Ki'].T @ tx @ R @ ca['Ki']
A = np.zeros((3, 3)); rhs = np.zeros(3)
for c in cams:
    d = c['R'][2] / np.linalg.norm(c['R'][2]); P = np.eye(3) - np.outer(d, d); A += P; rhs += P @ c['C']
focus = np.linalg.solve(A, rhs); lim = np.cos(np.radians(95)); pl = []
for a in range(len(cams)):
    for b in range(a + 1, len(cams)):
        da = focus - cams[a]['C']; db = focus - cams[b]['C']
        if da @ db / np.linalg.norm(da) / np.linalg.norm(db) >= lim - 1e-12: pl.append((a, b))
pairs = dict(enumerate(pl))
rng = np.random.default_rng(0)
idx = rng.permutation(len(tracks))[:MAXN]
mis_b = []; mis_a = []; sd_birth = []; sd_truepair = []; drift = {}; depthdiff = []; sepA = []
for ti in idx:
    T = tracks[ti]; a, b = pairs[T['pair']]; t0 = T['birth']; i0 = t0 - T['first']
    pa, pb = T['seq'][0][i0].astype(float), T['seq'][1][i0].astype(float)
    X = gt[t0]
    ha = hit(X, *ray(cams[a], pa)); hb = hit(X, *ray(cams[b], pb))
    if ha is None or hb is None: continue
    A, B = ha[2], hb[2]
    mis_b.append(pb - proj(cams[b], A[None])[0]); mis_a.append(pa - proj(cams[a], B[None])[0])
    sepA.append(np.linalg.norm(A - B))
    # midpoint triangulation
    oa, da = ray(cams[a], pa); ob, db = ray(cams[b], pb)
    M = np.eye(3) * 2 - np.outer(da, da) - np.outer(db, db); Xm = np.linalg.solve(M, (np.eye(3) - np.outer(da, da)) @ oa + (np.eye(3) - np.outer(db, db)) @ ob)
    w = np.cross(da, db); rd = abs((ob - oa) @ w) / np.linalg.norm(w)
    if rd > RD: 
        mis_b.pop(); mis_a.pop(); sepA.pop(); continue
    sd_birth.append(closest(X, Xm[None].repeat(len(Fc), 0)))
    # per camera drift in px: surface point carried by GT, projected
    for s, (cam, h) in enumerate(((a, ha), (b, hb))):
        for k, p in enumerate(T['seq'][s]):
            t = T['first'] + k; age = t - t0
            q = proj(cams[cam], at(gt[t], h[0], h[1])[None])[0]
            drift.setdefault(abs(age), []).append(p - q)
mis_b = np.array(mis_b); mis_a = np.array(mis_a); sd_birth = np.array(sd_birth)
print('n', len(mis_b))
print('birth mismatch |pb - proj_b(A)| px: median %.2f p90 %.2f, mean vec %s' % (np.median(np.linalg.norm(mis_b, axis=1)), np.percentile(np.linalg.norm(mis_b, axis=1), 90), mis_b.mean(0)))
print('surface separation |A-B| mm: median %.1f p90 %.1f' % (np.median(sepA) * 1e3, np.percentile(sepA, 90) * 1e3))
print('birth triangulated signed distance (exact closest point) mm: median %.1f mean %.1f p10 %.1f p90 %.1f' % tuple(np.array([np.median(sd_birth), sd_birth.mean(), np.percentile(sd_birth, 10), np.percentile(sd_birth, 90)]) * 1e3))
for age in sorted(drift)[::3]:
    e = np.array(drift[age]); n = np.linalg.norm(e, axis=1)
    print('age %2d n %5d 2D offset px median %.2f p90 %.2f' % (age, len(e), np.median(n), np.percentile(n, 90)))
# per-step: tracked step vs ground-truth step, and error by distance to the silhouette outline
exec(open(os.path.join(HERE, 'png.py')).read())
class Image:
    @staticmethod
    def open(p): return read_png(p)
steps = []
for ti in idx:
    T = tracks[ti]; a, b = pairs[T['pair']]; t0 = T['birth']; i0 = t0 - T['first']
    for s, cam in enumerate((a, b)):
        p0 = T['seq'][s][i0].astype(float)
        h = hit(gt[t0], *ray(cams[cam], p0))
        if h is None: continue
        q = np.array([proj(cams[cam], at(gt[T['first'] + k], h[0], h[1])[None])[0] for k in range(len(T['seq'][s]))])
        p = T['seq'][s].astype(float)
        for k in range(len(p) - 1):
            fwd = T['first'] + k >= t0
            steps.append((cam, T['first'] + k, fwd, *(p[k + 1] - p[k]), *(q[k + 1] - q[k]), *p[k]))
steps = np.array(steps)
ts, gs = steps[:, 3:5], steps[:, 5:7]
k = (ts * gs).sum() / (gs * gs).sum()
err = ts - gs
print('step fit tracked = k * gt: k %.3f; |gt step| median %.2f px; |step error| median %.3f mean vec %s' % (k, np.median(np.linalg.norm(gs, axis=1)), np.median(np.linalg.norm(err, axis=1)), err.mean(0)))
gn = gs / np.maximum(np.linalg.norm(gs, axis=1, keepdims=True), 1e-9)
along = (err * gn).sum(1)
for lo, hi in ((0, 0.5), (0.5, 1), (1, 2), (2, 4), (4, 100)):
    m = (np.linalg.norm(gs, axis=1) >= lo) & (np.linalg.norm(gs, axis=1) < hi)
    if m.any(): print('  gt step %g-%g px: n %d, error along motion mean %.3f, |err| median %.3f' % (lo, hi, m.sum(), along[m].mean(), np.median(np.linalg.norm(err[m], axis=1))))
if Image is not None:
    dist = []
    cache = {}
    for row in steps:
        cam, t = int(row[0]), int(row[1])
        key = (cam, t)
        if key not in cache:
            m = np.array(Image.open('%s/silhouettes/%s/%d.png' % (CACHE, cams[cam]['name'], t))) > 0
            edge = m & ~(np.roll(m, 1, 0) & np.roll(m, -1, 0) & np.roll(m, 1, 1) & np.roll(m, -1, 1))
            cache[key] = np.argwhere(edge)[:, ::-1].astype(float)
        e = cache[key]; dist.append(np.min(np.linalg.norm(e - row[7:9], axis=1)))
    dist = np.array(dist); en = np.linalg.norm(err, axis=1)
    for lo, hi in ((0, 2), (2, 4), (4, 8), (8, 16), (16, 1000)):
        m = (dist >= lo) & (dist < hi)
        if m.any(): print('  outline distance %g-%g px: n %d |step err| median %.3f p90 %.3f, along-motion mean %.3f' % (lo, hi, m.sum(), np.median(en[m]), np.percentile(en[m], 90), along[m].mean()))
for lo, hi in ((1, 2), (2, 4), (4, 100)):
    m = (np.linalg.norm(gs, axis=1) >= lo) & (np.linalg.norm(gs, axis=1) < hi)
    a_ = along[m]; print('  gt step %g-%g: along-motion median %.3f, p25 %.3f p75 %.3f, frac < -0.5px %.2f' % (lo, hi, np.median(a_), np.percentile(a_, 25), np.percentile(a_, 75), (a_ < -0.5).mean()))
