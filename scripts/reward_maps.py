#!/usr/bin/python3
"""The learned rewards drawn where the expert is and is not (paper Figs. 1-4 and 10).

    /usr/bin/python3 scripts/reward_maps.py [--build build] [--figures docs/results] [--envs Hopper,...]

For each environment, fits RED and EVB (paper-linear and the rff sieve) on the bundled
demonstrations with `reward_fit` (seed 0, each estimator's default tau rule), scores grids of
rows with `reward_score`, and writes to --figures:
  expert_actions_ENV.png   the expert's actions in the first two action dimensions (Fig. 1)
  reward_actions_ENV.png   the reward over the first two action dimensions, the other entries at
                           the expert mean, RED beside EVB (Fig. 2)
  reward_states_ENV.png    the same over the first two state dimensions (Fig. 3)
  reward_line_ENV.png      the reward along the expert data's first principal direction through
                           its mean, in standard deviations of that component (Fig. 4)
  pc1_density_ENV.png      the expert rows' first principal component (of the standardised rows):
                           histogram and a Gaussian KDE with Scott's bandwidth (Fig. 10)
Models and score files go to a temporary directory and are removed.
"""
import argparse
import os
import subprocess
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MODELS = [("RED", ["--estimator", "red"]),
          ("EVB paper-linear", ["--estimator", "evb", "--basis", "paper-linear"]),
          ("EVB rff", ["--estimator", "evb"])]
GRID = 121


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"reward_maps: error: {' '.join(cmd)} failed ({r.returncode}):\n{r.stderr}")


def score(build, model, obs, act, tmp):
    o, a, out = (os.path.join(tmp, n) for n in ("grid_obs.npy", "grid_act.npy", "grid_scores.npy"))
    np.save(o, np.ascontiguousarray(obs, dtype=np.float64))
    np.save(a, np.ascontiguousarray(act, dtype=np.float64))
    run([os.path.join(build, "bin", "reward_score"), "--model", model, "--obs", o, "--act", a, "--out", out,
         "--quiet"])
    return np.load(out)[:, 1]


def heat(ax, x, y, z, title, xs, ys, label):
    im = ax.imshow(z.reshape(GRID, GRID), origin="lower", extent=(x[0], x[-1], y[0], y[-1]), aspect="auto",
                   vmin=0, vmax=1, cmap="viridis")
    ax.scatter(xs, ys, s=1, c="w", alpha=0.25)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel(f"{label} 0")
    ax.set_ylabel(f"{label} 1")
    return im


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--build", default="build")
    p.add_argument("--data", default="data")
    p.add_argument("--figures", default="docs/results")
    p.add_argument("--envs", default="Hopper,HalfCheetah,Walker2d")
    a = p.parse_args()
    for tool in ("reward_fit", "reward_score"):
        if not os.access(os.path.join(a.build, "bin", tool), os.X_OK):
            sys.exit(f"reward_maps: error: {a.build}/bin/{tool} is missing (build the project first)")
    os.makedirs(a.figures, exist_ok=True)
    written = []
    with tempfile.TemporaryDirectory() as tmp:
        for env in a.envs.split(","):
            obs_path = os.path.join(a.data, f"{env}-v2.observations.npy")
            act_path = os.path.join(a.data, f"{env}-v2.actions.npy")
            obs, act = np.load(obs_path), np.load(act_path)
            models = []
            for name, args in MODELS:
                path = os.path.join(tmp, f"{env}.{name.replace(' ', '_')}.model")
                print(f"reward_maps: {env}: fitting {name}", flush=True)
                run([os.path.join(a.build, "bin", "reward_fit")] + args +
                    ["--obs", obs_path, "--act", act_path, "--traj-len", "1000", "--seed", "0", "--out", path,
                     "--quiet"])
                models.append((name, path))
            mo, ma = obs.mean(0), act.mean(0)

            # Fig. 1: the expert's actions
            fig, ax = plt.subplots(figsize=(5, 4.5))
            hb = ax.hexbin(act[:, 0], act[:, 1], gridsize=40, cmap="magma", mincnt=1)
            fig.colorbar(hb, ax=ax, label="expert rows")
            ax.set_xlabel("action 0")
            ax.set_ylabel("action 1")
            ax.set_title(f"{env}: expert actions (4 trajectories)")
            fig.tight_layout()
            written.append(os.path.join(a.figures, f"expert_actions_{env}.png"))
            fig.savefig(written[-1], dpi=100)
            plt.close(fig)

            # Figs. 2-3: reward over two action / two state dimensions, the rest at the expert mean
            for kind, data, label in (("actions", act, "action"), ("states", obs, "state")):
                lo, hi = data[:, :2].min(0), data[:, :2].max(0)
                pad = 0.5 * (hi - lo)
                x = np.linspace(lo[0] - pad[0], hi[0] + pad[0], GRID)
                y = np.linspace(lo[1] - pad[1], hi[1] + pad[1], GRID)
                gx, gy = np.meshgrid(x, y)
                o = np.tile(mo, (GRID * GRID, 1))
                ac = np.tile(ma, (GRID * GRID, 1))
                target = ac if kind == "actions" else o
                target[:, 0], target[:, 1] = gx.ravel(), gy.ravel()
                fig, axes = plt.subplots(1, len(models), figsize=(4.6 * len(models), 4))
                for ax, (name, path) in zip(axes, models):
                    im = heat(ax, x, y, score(a.build, path, o, ac, tmp), name, data[:, 0], data[:, 1], label)
                fig.colorbar(im, ax=axes, label="reward")
                fig.suptitle(f"{env}: learned reward over {label}s 0 and 1 (other entries at the expert mean; "
                             "white: expert rows)", fontsize=10)
                written.append(os.path.join(a.figures, f"reward_{kind}_{env}.png"))
                fig.savefig(written[-1], dpi=100)
                plt.close(fig)

            # Figs. 4 and 10: along the first principal direction of the standardised rows
            rows = np.hstack([obs, act])
            mu, sd = rows.mean(0), rows.std(0) + 1e-12
            z = (rows - mu) / sd
            _, svals, vt = np.linalg.svd(z, full_matrices=False)
            pc1 = z @ vt[0]
            s1 = pc1.std()
            t = np.linspace(-6, 6, 400)
            line = mu + (t[:, None] * s1 * vt[0][None, :]) * sd
            fig, ax = plt.subplots(figsize=(6, 4))
            for name, path in models:
                ax.plot(t, score(a.build, path, line[:, :obs.shape[1]], line[:, obs.shape[1]:], tmp), label=name)
            ax.axvspan(pc1.min() / s1, pc1.max() / s1, color="grey", alpha=0.15, label="expert range")
            ax.set_xlabel("position along the first principal direction (std of the component)")
            ax.set_ylabel("reward")
            ax.set_title(f"{env}: reward along a line through the expert data")
            ax.legend(fontsize=8)
            fig.tight_layout()
            written.append(os.path.join(a.figures, f"reward_line_{env}.png"))
            fig.savefig(written[-1], dpi=100)
            plt.close(fig)

            h = 1.06 * s1 * len(pc1) ** (-1 / 5)  # Scott's rule in one dimension
            grid = np.linspace(-6 * s1, 6 * s1, 400)
            dens = np.exp(-0.5 * ((grid[:, None] - pc1[None, :]) / h) ** 2).sum(1) / (len(pc1) * h * np.sqrt(2 * np.pi))
            fig, ax = plt.subplots(figsize=(6, 4))
            ax.hist(pc1, bins=80, density=True, alpha=0.4, label="expert rows")
            ax.plot(grid, dens, "k", label=f"Gaussian KDE (h = {h:.3f})")
            ax.set_xlabel(f"first principal component ({100 * svals[0] ** 2 / (svals ** 2).sum():.0f}% of variance)")
            ax.set_ylabel("density")
            ax.set_title(f"{env}: density of the first principal component")
            ax.legend(fontsize=8)
            fig.tight_layout()
            written.append(os.path.join(a.figures, f"pc1_density_{env}.png"))
            fig.savefig(written[-1], dpi=100)
            plt.close(fig)
    print("reward_maps: wrote " + ", ".join(written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
