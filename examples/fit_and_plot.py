#!/usr/bin/env python3
"""Fits a support model on .npy demonstrations and plots its reward along a line through the
expert data: the line through the rows' mean along their first principal direction (in the
standardised coordinates), from -4 to +4 standard deviations, with the expert rows' positions
along it as a histogram beneath.

    PYTHONPATH=build/python /usr/bin/python3 examples/fit_and_plot.py \\
        --obs data/Hopper-v2.observations.npy --act data/Hopper-v2.actions.npy --out reward_line.png
"""
import argparse

import numpy as np


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--obs", required=True)
    p.add_argument("--act", required=True)
    p.add_argument("--traj-len", type=int, default=1000)
    p.add_argument("--estimator", default="evb")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--points", type=int, default=400)
    p.add_argument("--out", default="reward_line.png")
    args = p.parse_args()

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import evb

    obs, act = np.load(args.obs), np.load(args.act)
    model = evb.fit(args.estimator, obs, act, traj_len=args.traj_len, seed=args.seed)
    info = model.info
    print(f"fitted {info['estimator']} on {info['rows']} rows x {info['dims']} in {info['fit_seconds']:.2f} s; "
          f"tau {info['tau']:.4g} ({info['tau_rule']})")

    rows = np.hstack([obs, act])
    mean, scale = rows.mean(axis=0), rows.std(axis=0) + 1e-12
    z = (rows - mean) / scale
    direction = np.linalg.svd(z - z.mean(axis=0), full_matrices=False)[2][0]
    spread = float((z @ direction).std())
    t = np.linspace(-4 * spread, 4 * spread, args.points)
    line = mean + (t[:, None] * direction[None, :]) * scale
    omega, reward = model.score(line[:, :obs.shape[1]], line[:, obs.shape[1]:])

    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 5), gridspec_kw={"height_ratios": [3, 1]})
    top.plot(t / spread, reward)
    top.set_ylabel("support reward exp(-tau Omega)")
    top.set_title(f"{info['estimator']} reward along the first principal direction of the expert rows")
    bottom.hist((z @ direction) / spread, bins=60, color="gray")
    bottom.set_xlabel("position along the line (expert standard deviations)")
    bottom.set_ylabel("expert rows")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"reward on the line: max {reward.max():.4f} at {t[np.argmax(reward)] / spread:+.2f} sd, "
          f"{reward[0]:.4f} / {reward[-1]:.4f} at -4 / +4 sd; wrote {args.out}")


if __name__ == "__main__":
    main()
