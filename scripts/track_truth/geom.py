import numpy as np
Fc = []
for line in open(S + '/scan.obj'):
    if line.startswith('f '):
        Fc.append([int(w.split('/')[0]) - 1 for w in line.split()[1:4]])
Fc = np.array(Fc)
def hit(X, o, d):
    v0, v1, v2 = X[Fc[:, 0]], X[Fc[:, 1]], X[Fc[:, 2]]
    e1, e2 = v1 - v0, v2 - v0; p = np.cross(d, e2); det = e1 @ d * 0 + np.einsum('ij,ij->i', e1, p)
    inv = 1 / np.where(np.abs(det) < 1e-12, np.nan, det); s = o - v0
    u = np.einsum('ij,ij->i', s, p) * inv; q = np.cross(s, e1); v = (q @ d) * inv
    tt = np.einsum('ij,ij->i', e2, q) * inv
    ok = (u >= 0) & (v >= 0) & (u + v <= 1) & (tt > 0)
    if not ok.any(): return None
    tt = np.where(ok, tt, np.inf); f = int(np.argmin(tt))
    return f, np.array([1 - u[f] - v[f], u[f], v[f]]), o + tt[f] * d
def at(X, f, b): return b @ X[Fc[f]]
def closest(X, P):
    # exact closest point on the triangle soup (vectorised over faces), signed by face normal
    a, b, c = X[Fc[:, 0]], X[Fc[:, 1]], X[Fc[:, 2]]
    n = np.cross(b - a, c - a); n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-20
    d0 = np.einsum('ij,ij->i', P - a, n); Q = P - d0[:, None] * n
    # barycentric of projection
    v0, v1, v2 = b - a, c - a, Q - a
    d00 = np.einsum('ij,ij->i', v0, v0); d01 = np.einsum('ij,ij->i', v0, v1); d11 = np.einsum('ij,ij->i', v1, v1)
    d20 = np.einsum('ij,ij->i', v2, v0); d21 = np.einsum('ij,ij->i', v2, v1); den = d00 * d11 - d01 * d01
    v = (d11 * d20 - d01 * d21) / den; w = (d00 * d21 - d01 * d20) / den
    inside = (v >= 0) & (w >= 0) & (v + w <= 1)
    dist = np.where(inside, np.abs(d0), np.inf)
    # edges/vertices: distance to vertices as fallback
    dv = np.min(np.stack([np.linalg.norm(P - a, axis=1), np.linalg.norm(P - b, axis=1), np.linalg.norm(P - c, axis=1)]), 0)
    for e0, e1 in ((a, b), (b, c), (c, a)):
        ed = e1 - e0; s = np.clip(np.einsum('ij,ij->i', P - e0, ed) / np.einsum('ij,ij->i', ed, ed), 0, 1)
        dv = np.minimum(dv, np.linalg.norm(P - (e0 + s[:, None] * ed), axis=1))
    i = int(np.argmin(np.minimum(dist, dv))); dd = min(dist[i], dv[i])
    # sign: ray parity is robust; use normals of faces within dd+1mm weighted
    near = np.where(np.minimum(dist, dv) < dd + 1e-3)[0]
    sgn = np.sign(np.mean(np.einsum('ij,ij->i', n[near], P[near] - a[near])))
    return sgn * dd
def signed(X, p): return closest(X, np.asarray(p)[None].repeat(len(Fc), 0))
