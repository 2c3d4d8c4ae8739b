#!/usr/bin/env python3
"""Generates the bundled example inputs of the rangepose CLI (pure python3).

  python3 generate_two_robots.py [OUTDIR]

Writes two_robots.json, two_robots_correlated.json and
two_robots_odometry.json, and prints the truth and the SD-WLS global minimum
(eq. 13, found here by multi-start Gauss-Newton, independently of the C++
solver) of each, as recorded in README.md. Fixed seed: the output does not
change from run to run.
"""
import json
import math
import os
import random
import sys

TRUTH = (1.2, -0.9, 2.1)  # frame {2} in frame {1}: x, y (m), theta (rad).
N = 8
SIGMA = 0.05  # m
RHO = 0.5  # correlation of consecutive ranges in the correlated file.


def transform(pose, v):
    x, y, t = pose
    c, s = math.cos(t), math.sin(t)
    return (x + c * v[0] - s * v[1], y + s * v[0] + c * v[1])


def trajectories(rng):
    """u_i, v_i and headings with u_1 = v_1 = 0, 1-2 m apart, 3-6 m steps."""
    u, v = [(0.0, 0.0)], [(0.0, 0.0)]
    h1, h2 = [0.0], [0.0]
    while len(u) < N:
        a1, l1 = rng.uniform(-math.pi, math.pi), rng.uniform(3.0, 6.0)
        a2, l2 = rng.uniform(-math.pi, math.pi), rng.uniform(3.0, 6.0)
        un = (u[-1][0] + l1 * math.cos(a1), u[-1][1] + l1 * math.sin(a1))
        vn = (v[-1][0] + l2 * math.cos(a2), v[-1][1] + l2 * math.sin(a2))
        w = transform(TRUTH, vn)
        d = math.hypot(w[0] - un[0], w[1] - un[1])
        if 1.0 <= d <= 2.0:
            u.append(un)
            v.append(vn)
            h1.append(a1)
            h2.append(a2)
    return u, v, h1, h2


def distances(u, v, pose):
    out = []
    for ui, vi in zip(u, v):
        w = transform(pose, vi)
        out.append(math.hypot(w[0] - ui[0], w[1] - ui[1]))
    return out


def cholesky(a):
    n = len(a)
    l = [[0.0] * n for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            s = a[i][j] - sum(l[i][k] * l[j][k] for k in range(j))
            l[i][j] = math.sqrt(s) if i == j else s / l[j][j]
    return l


def solve_lower(l, b):
    x = []
    for i in range(len(b)):
        x.append((b[i] - sum(l[i][k] * x[k] for k in range(i))) / l[i][i])
    return x


def solve3(a, b):
    """Gaussian elimination with partial pivoting, 3 x 3."""
    m = [row[:] + [bi] for row, bi in zip(a, b)]
    for c in range(3):
        p = max(range(c, 3), key=lambda r: abs(m[r][c]))
        m[c], m[p] = m[p], m[c]
        for r in range(c + 1, 3):
            f = m[r][c] / m[c][c]
            for k in range(c, 4):
                m[r][k] -= f * m[c][k]
    x = [0.0] * 3
    for r in (2, 1, 0):
        x[r] = (m[r][3] - sum(m[r][k] * x[k] for k in range(r + 1, 3))) / m[r][r]
    return x


def sdwls_minimum(u, v, z, cov):
    """Global minimum of (13), R' from (21-22), by multi-start Gauss-Newton."""
    n = len(z)
    zsq = [z[i] ** 2 - cov[i][i] for i in range(n)]
    rp = [[cov[i][j] * (4 * z[i] * z[j] + 2 * cov[i][j]) for j in range(n)]
          for i in range(n)]
    l = cholesky(rp)

    def residuals(pose):
        x, y, t = pose
        c, s = math.cos(t), math.sin(t)
        e, jac = [], []
        for ui, vi, zi in zip(u, v, zsq):
            cv = (c * vi[0] - s * vi[1], s * vi[0] + c * vi[1])
            w = (x + cv[0] - ui[0], y + cv[1] - ui[1])
            e.append(w[0] ** 2 + w[1] ** 2 - zi)
            jcv = (-cv[1], cv[0])  # J C v
            jac.append([2 * w[0], 2 * w[1], 2 * (w[0] * jcv[0] + w[1] * jcv[1])])
        ew = solve_lower(l, e)
        cols = [solve_lower(l, [row[k] for row in jac]) for k in range(3)]
        jw = [[cols[k][i] for k in range(3)] for i in range(n)]
        return ew, jw

    def cost(pose):
        return 0.5 * sum(r * r for r in residuals(pose)[0])

    best = None
    for gx in range(-3, 4):
        for gy in range(-3, 4):
            for gt in range(12):
                pose = [gx * 1.0, gy * 1.0, -math.pi + gt * math.pi / 6]
                lam = 1e-3
                f = cost(pose)
                for _ in range(200):
                    e, jw = residuals(pose)
                    h = [[sum(jw[i][a] * jw[i][b] for i in range(n))
                          for b in range(3)] for a in range(3)]
                    g = [sum(jw[i][a] * e[i] for i in range(n)) for a in range(3)]
                    for a in range(3):
                        h[a][a] *= 1 + lam
                    step = solve3(h, [-gi for gi in g])
                    trial = [pose[k] + step[k] for k in range(3)]
                    ft = cost(trial)
                    if ft < f:
                        done = f - ft < 1e-15 * (1 + f)
                        pose, f, lam = trial, ft, lam * 0.3
                        if done:
                            break
                    else:
                        lam *= 10
                        if lam > 1e12:
                            break
                if best is None or f < best[1]:
                    best = (pose, f)
    pose, f = best
    pose[2] = math.atan2(math.sin(pose[2]), math.cos(pose[2]))
    return pose, f


def r(x):
    return round(x, 6)


def main():
    outdir = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(
        os.path.abspath(__file__))
    rng = random.Random(20100503)
    u, v, h1, h2 = trajectories(rng)
    u = [(r(a), r(b)) for a, b in u]
    v = [(r(a), r(b)) for a, b in v]
    d = distances(u, v, TRUTH)

    # Independent noise, sigma = 0.05 m.
    z = [r(di + rng.gauss(0.0, SIGMA)) for di in d]
    cov = [[SIGMA ** 2 if i == j else 0.0 for j in range(N)] for i in range(N)]
    doc = {"measurements": [
        {"u": list(ui), "v": list(vi), "range": zi, "sigma": SIGMA}
        for ui, vi, zi in zip(u, v, z)]}
    write(outdir, "two_robots.json", doc)
    report("two_robots.json", u, v, z, d, cov)

    # Correlated noise: R_ij = sigma^2 rho^|i-j|, drawn through its Cholesky
    # factor.
    rcov = [[r(SIGMA ** 2 * RHO ** abs(i - j) * 1e6) / 1e6 for j in range(N)]
            for i in range(N)]
    lc = cholesky(rcov)
    g = [rng.gauss(0.0, 1.0) for _ in range(N)]
    noise = [sum(lc[i][k] * g[k] for k in range(i + 1)) for i in range(N)]
    zc = [r(di + ni) for di, ni in zip(d, noise)]
    doc = {"measurements": [
        {"u": list(ui), "v": list(vi), "range": zi}
        for ui, vi, zi in zip(u, v, zc)],
        "range_covariance": rcov}
    write(outdir, "two_robots_correlated.json", doc)
    report("two_robots_correlated.json", u, v, zc, d, rcov)

    # Same ranges as two_robots.json, with poses (heading = direction of the
    # last step) and illustrative odometry covariances that grow with the
    # step length L: diag((0.02 L)^2, (0.02 L)^2, (0.01 L)^2).
    ms = []
    for i in range(N):
        m = {"pose1": [u[i][0], u[i][1], r(h1[i])],
             "pose2": [v[i][0], v[i][1], r(h2[i])],
             "range": z[i], "sigma": SIGMA}
        if i > 0:
            for k, p in ((1, u), (2, v)):
                step = math.hypot(p[i][0] - p[i - 1][0], p[i][1] - p[i - 1][1])
                m["odom%d_cov" % k] = [
                    [r((0.02 * step) ** 2), 0.0, 0.0],
                    [0.0, r((0.02 * step) ** 2), 0.0],
                    [0.0, 0.0, r((0.01 * step) ** 2)]]
        ms.append(m)
    write(outdir, "two_robots_odometry.json", {"measurements": ms})


def write(outdir, name, doc):
    """One measurement (and one covariance row) per line."""
    lines = []
    for key, items in doc.items():
        body = ",\n".join("    " + json.dumps(x) for x in items)
        lines.append('  "%s": [\n%s\n  ]' % (key, body))
    with open(os.path.join(outdir, name), "w") as f:
        f.write("{\n" + ",\n".join(lines) + "\n}\n")


def report(name, u, v, z, d, cov):
    pose, f = sdwls_minimum(u, v, z, cov)
    print(name)
    print("  truth          x = %.17g, y = %.17g, theta = %.17g" % TRUTH)
    print("  SD-WLS minimum x = %.17g, y = %.17g, theta = %.17g, cost = %.17g"
          % (pose[0], pose[1], pose[2], f))
    print("  noise-free distances", ["%.6f" % x for x in d])


if __name__ == "__main__":
    main()
