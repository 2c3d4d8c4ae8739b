#!/usr/bin/env python3
"""Monte Carlo study of rangepose through the Python bindings.

Two robots move at random in +-spread metres around their own origins and
measure N ranges (sigma 0.05 m). For each N the script runs `trials`
seeded instances through rangepose.estimate, and plots the position and
heading errors and the NEES (truth against the reported 3 x 3 covariance;
chi-square with 3 degrees of freedom when the covariance is honest).

    PYTHONPATH=build/python python3 examples/python/monte_carlo.py \
        --trials=200 --output=monte_carlo.png
"""
import argparse
import sys

import numpy as np

import rangepose


def instance(rng, n, sigma, spread):
    truth = np.array([rng.uniform(-10, 10), rng.uniform(-10, 10),
                      rng.uniform(-np.pi, np.pi)])
    u = rng.uniform(-spread, spread, size=(n, 2))
    v = rng.uniform(-spread, spread, size=(n, 2))
    c, s = np.cos(truth[2]), np.sin(truth[2])
    g = truth[:2] + v @ np.array([[c, -s], [s, c]]).T
    z = np.abs(np.linalg.norm(g - u, axis=1) + sigma * rng.standard_normal(n))
    return truth, u, v, z


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def study(sizes, trials, sigma, spread, seed):
    rng = np.random.default_rng(seed)
    rows = {}
    for n in sizes:
        pos, head, nees, statuses = [], [], [], {}
        for _ in range(trials):
            truth, u, v, z = instance(rng, n, sigma, spread)
            r = rangepose.estimate(z, sigma, u=u, v=v)
            statuses[r.status] = statuses.get(r.status, 0) + 1
            if r.status != "ok":
                continue
            d = r.pose - truth
            d[2] = wrap(d[2])
            pos.append(np.hypot(d[0], d[1]))
            head.append(abs(d[2]))
            nees.append(d @ np.linalg.solve(r.covariance, d))
        rows[n] = dict(pos=np.array(pos), head=np.array(head),
                       nees=np.array(nees), statuses=statuses)
    return rows


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sizes", default="5,8,15,30",
                   help="comma-separated numbers of ranges N")
    p.add_argument("--trials", type=int, default=200)
    p.add_argument("--sigma", type=float, default=0.05)
    p.add_argument("--spread", type=float, default=5.0)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--output", default="monte_carlo.png",
                   help="the plot (PNG); empty for none")
    args = p.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    rows = study(sizes, args.trials, args.sigma, args.spread, args.seed)

    print("| N | ok | other statuses | median position error (m) | "
          "median heading error (deg) | median NEES | NEES < 7.81 |")
    print("|---|---|---|---|---|---|---|")
    for n, row in rows.items():
        other = {k: v for k, v in row["statuses"].items() if k != "ok"}
        print(f"| {n} | {row['statuses'].get('ok', 0)} | {other or '-'} | "
              f"{np.median(row['pos']):.4f} | "
              f"{np.degrees(np.median(row['head'])):.3f} | "
              f"{np.median(row['nees']):.2f} | "
              f"{100 * np.mean(row['nees'] < 7.81):.1f}% |")

    if args.output:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(1, 3, figsize=(13, 4))
        labels = [str(n) for n in rows]
        axes[0].boxplot([rows[n]["pos"] for n in rows], labels=labels)
        axes[0].set_yscale("log")
        axes[0].set_title("position error (m)")
        axes[1].boxplot([np.degrees(rows[n]["head"]) for n in rows],
                        labels=labels)
        axes[1].set_yscale("log")
        axes[1].set_title("heading error (deg)")
        for n in rows:
            x = np.sort(rows[n]["nees"])
            axes[2].plot(x, np.arange(1, len(x) + 1) / len(x), label=f"N={n}")
        grid = np.linspace(0, 15, 200)
        # chi-square CDF with 3 dof, in closed form.
        from math import erf, exp, pi, sqrt
        cdf = [erf(sqrt(g / 2)) - sqrt(2 * g / pi) * exp(-g / 2)
               for g in grid]
        axes[2].plot(grid, cdf, "k--", label="chi2(3)")
        axes[2].set_xlim(0, 15)
        axes[2].set_title("NEES: empirical CDF")
        axes[2].legend()
        for ax in axes[:2]:
            ax.set_xlabel("N ranges")
        fig.suptitle(f"rangepose.estimate, {args.trials} trials per N, "
                     f"sigma {args.sigma} m")
        fig.tight_layout()
        fig.savefig(args.output, dpi=100)
        print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
