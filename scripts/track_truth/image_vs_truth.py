# Blender: blender -b --factory-startup --python image_vs_truth.py -- CAPTURE [TRIALS]. Is the rendered
# texture where the ground truth says? Aligns (9 x 9 window, translation + brightness) the image
# around a visible ground-truth surface point at frame t into frame t+1 or t+3, starting at the
# point's true projection: the offset left is the window's own error plus any image/truth skew.
import sys, json, numpy as np, bpy
S = 'blend_samples/cesium_walk'
argv = sys.argv[sys.argv.index('--') + 1:] if '--' in sys.argv else []
if argv: S = argv[0]
cal = json.load(open(S + '/calibration.json'))
gt = np.load(S + '/ground_truth/vertices.npy').astype(float)
Fc = np.array([[int(w.split('/')[0]) - 1 for w in l.split()[1:4]] for l in open(S + '/scan.obj') if l.startswith('f ')])
cams = []
for c in cal['cameras']:
    K = np.array(c['K']); R = np.array(c['R']); t = np.array(c['t']); cams.append((K, R, t, c['name']))
def proj(c, X):
    K, R, t, _ = c; x = R @ X + t; p = K @ x; return p[:2] / p[2], x[2]
imgs = {}
def grey(ci, f):
    key = (ci, f)
    if key not in imgs:
        import os
        d = S + '/cameras/' + cams[ci][3]; name = sorted(os.listdir(d))[f]
        im = bpy.data.images.load(d + '/' + name); w, h = im.size
        px = np.array(im.pixels[:]).reshape(h, w, 4)[::-1]
        g = (0.299 * px[..., 0] + 0.587 * px[..., 1] + 0.114 * px[..., 2]) * 255
        # gaussian blur sigma 1
        k = np.exp(-np.arange(-3, 4) ** 2 / 2.0); k /= k.sum()
        g = np.apply_along_axis(lambda r: np.convolve(np.pad(r, 3, mode='edge'), k, 'valid'), 1, g)
        g = np.apply_along_axis(lambda r: np.convolve(np.pad(r, 3, mode='edge'), k, 'valid'), 0, g)
        imgs[key] = g; bpy.data.images.remove(im)
    return imgs[key]
def bil(g, x, y):
    x0 = np.floor(x).astype(int); y0 = np.floor(y).astype(int); fx = x - x0; fy = y - y0
    ok = (x0 >= 0) & (y0 >= 0) & (x0 < g.shape[1] - 1) & (y0 < g.shape[0] - 1)
    x0 = np.clip(x0, 0, g.shape[1] - 2); y0 = np.clip(y0, 0, g.shape[0] - 2)
    v = (g[y0, x0] * (1 - fx) + g[y0, x0 + 1] * fx) * (1 - fy) + (g[y0 + 1, x0] * (1 - fx) + g[y0 + 1, x0 + 1] * fx) * fy
    return v, ok
r = 4; dy, dx = np.mgrid[-r:r + 1, -r:r + 1]; dx = dx.ravel().astype(float); dy = dy.ravel().astype(float)
def lk(gA, pa, gB, pb):
    T, _ = bil(gA, pa[0] + dx, pa[1] + dy)
    gx = (bil(gA, pa[0] + dx + .5, pa[1] + dy)[0] - bil(gA, pa[0] + dx - .5, pa[1] + dy)[0])
    gy = (bil(gA, pa[0] + dx, pa[1] + dy + .5)[0] - bil(gA, pa[0] + dx, pa[1] + dy - .5)[0])
    J = np.stack([gx, gy, -np.ones_like(gx)], 1); H = J.T @ J
    if np.linalg.eigvalsh(H[:2, :2])[0] / len(T) < 0.5: return None
    Hi = np.linalg.inv(H); p = pb.copy(); b = 0
    for _ in range(20):
        I, _ = bil(gB, p[0] + dx, p[1] + dy); e = I - T - b; s = -Hi @ (J.T @ e); p += s[:2]; b += s[2]
        if np.linalg.norm(p - pb) > 3: return None
        if np.linalg.norm(s[:2]) < 0.01: break
    I, _ = bil(gB, p[0] + dx, p[1] + dy); rms = np.sqrt(np.mean((I - T - b) ** 2))
    return p, rms
rng = np.random.default_rng(1)
def normals(X):
    n = np.cross(X[Fc[:, 1]] - X[Fc[:, 0]], X[Fc[:, 2]] - X[Fc[:, 0]]); return n / np.linalg.norm(n, axis=1, keepdims=True)
res = []
for trial in range(int(argv[1]) if len(argv) > 1 else 300):
    ci = rng.integers(len(cams)); f0 = int(rng.integers(0, gt.shape[0] - 4)); f1 = f0 + int(rng.choice([1, 3]))
    fi = rng.integers(len(Fc)); b = rng.dirichlet([2, 2, 2])
    X0 = b @ gt[f0][Fc[fi]]; X1 = b @ gt[f1][Fc[fi]]
    K, R, t, _ = cams[ci]; C = -R.T @ t
    # visible: facing the camera at both frames (no occlusion test beyond that)
    n0 = normals(gt[f0])[fi]; n1 = normals(gt[f1])[fi]
    if n0 @ (C - X0) / np.linalg.norm(C - X0) < 0.5 or n1 @ (C - X1) / np.linalg.norm(C - X1) < 0.5: continue
    # occlusion: ray from C to X hits another face first?
    def visible(X, V):
        d = X - C; L = np.linalg.norm(d); d /= L
        v0, v1, v2 = V[Fc[:, 0]], V[Fc[:, 1]], V[Fc[:, 2]]; e1, e2 = v1 - v0, v2 - v0; p = np.cross(d, e2)
        det = np.einsum('ij,ij->i', e1, p); inv = 1 / np.where(np.abs(det) < 1e-12, np.nan, det); s = C - v0
        u = np.einsum('ij,ij->i', s, p) * inv; q = np.cross(s, e1); v = (q @ d) * inv; tt = np.einsum('ij,ij->i', e2, q) * inv
        ok = (u >= 0) & (v >= 0) & (u + v <= 1) & (tt > 0) & (tt < L - 0.005); return not ok.any()
    if not visible(X0, gt[f0]) or not visible(X1, gt[f1]): continue
    q0, _ = proj(cams[ci], X0); q1, _ = proj(cams[ci], X1)
    out = lk(grey(ci, f0), q0, grey(ci, f1), q1)
    if out is None or out[1] > 12: continue
    res.append((*(out[0] - q1), *(q1 - q0), f1 - f0))
res = np.array(res); e = res[:, :2]; m = res[:, 2:4]; mn = m / np.maximum(np.linalg.norm(m, axis=1, keepdims=True), 1e-9)
al = (e * mn).sum(1)
print('n', len(res), 'image-LK minus GT projection: |e| median %.3f px, along motion mean %.3f median %.3f, mean vec %s' % (np.median(np.linalg.norm(e, axis=1)), al.mean(), np.median(al), e.mean(0)))
for lo, hi in ((0, 1), (1, 2), (2, 4), (4, 100)):
    s = (np.linalg.norm(m, axis=1) >= lo) & (np.linalg.norm(m, axis=1) < hi)
    if s.any(): print('  gt motion %g-%g px: n %d along-motion median %.3f mean %.3f ratio %.3f' % (lo, hi, s.sum(), np.median(al[s]), al[s].mean(), np.median(al[s] / np.linalg.norm(m[s], axis=1))))
