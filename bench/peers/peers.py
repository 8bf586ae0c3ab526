#!/usr/bin/python3
"""What a user would run instead of the project's scoring kernels (issue 6, "peers").

    /usr/bin/python3 bench/peers/peers.py {sieve,kde,forest,red,all} [--data data] [--batches 1,64,4096]
        [--rows 4000] [--repeats 5] [--json]

Each peer works on the project's benchmark workload: the bundled Hopper expert rows (4000 x 14,
standardised) to fit on, and queries that are expert rows resampled with Gaussian noise of 0.1
column standard deviations. Each checks its own answer against a direct formula on a few rows
before it is timed (a peer that computes something else is not a peer), then prints one JSON
line per batch size: peer, batch, best-of-repeats seconds and rows/s.

  sieve   EVB's rff sieve variance in NumPy: 256 random Fourier features, G = Xi^T Xi + lambda I,
          Omega = c * ||L^-1 xi(x)|| (the project's cached form, core/estimators/sieve.h), in
          float64 and in float32 (_f32); and the dense (batch x 257) @ (257 x 257) product alone,
          float64 and float32 (gemm_evb256_numpy_*: NumPy's BLAS at the kernel's GEMM shape)
  kde     scikit-learn KernelDensity (Gaussian, kd_tree, rtol 1e-8) on the rows projected to 5
          principal components, Scott's bandwidth; checked against a NumPy brute-force sum; and a
          vectorised NumPy brute force of the same density (kde_pca5_numpy_brute, the fastest
          simple peer), checked against scikit-learn, in float64 and in float32 (_f32)
  forest  100 scikit-learn regression trees grown as RandomForestRegressor grows them (bootstrap,
          min_samples_leaf 5, max_features 0.15), with their in-bag counts kept, on a smooth random
          target like the project's; the infinitesimal-jackknife variance of forestci written in
          NumPy (V_IJ = sum_i cov_b(N_bi, t_b(x))^2) is timed on the trees' predictions, and the
          predictions separately
  red     RED's networks in NumPy: the target (4 hidden layers of 128, leaky ReLU 0.2, 128 outputs)
          and the predictor (1 hidden layer of 128, 128 outputs); Omega = mean of squared differences

Threads: NumPy's BLAS uses what OPENBLAS_NUM_THREADS / OMP_NUM_THREADS allow (the benchmark
script sets them to match the project's thread count).
"""
import argparse
import json
import os
import sys
import time

import numpy as np

OBS_DIM = 11


def workload(data, rows, seed=7):
    obs = np.load(f"{data}/Hopper-v2.observations.npy")
    act = np.load(f"{data}/Hopper-v2.actions.npy")
    x = np.hstack([obs, act])[:rows]
    mu, sd = x.mean(0), x.std(0) + 1e-12
    z = (x - mu) / sd
    rng = np.random.default_rng(seed)
    return z, rng


def queries(z, n, rng):
    idx = rng.integers(0, len(z), n)
    return z[idx] + 0.1 * rng.standard_normal((n, z.shape[1]))


def blas_in_use():
    """The BLAS library NumPy calls: 'openblas', 'reference' (netlib), or the library's file name."""
    np.ones((64, 64)) @ np.ones((64, 64))  # make sure it is loaded
    with open("/proc/self/maps") as f:
        paths = {line.split()[-1] for line in f if "blas" in line.lower() and "/" in line}
    openblas = any("openblas" in p for p in paths)
    reference = any(os.path.basename(os.path.dirname(os.path.realpath(p))) in ("blas", "lapack") for p in paths)
    if openblas and reference:
        return "mixed"  # e.g. reference BLAS with OpenBLAS's LAPACK: which one computes is unclear
    if openblas:
        return "openblas"
    if reference:
        return "reference"
    return ",".join(sorted(os.path.basename(p) for p in paths)) or "unknown"


def best_of(fn, q, repeats):
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn(q)
        best = min(best, time.perf_counter() - t)
    return best


# ---- sieve ----------------------------------------------------------------------------------
def sieve_peer(z, rng, features=256, lam=1e-6, dtype=np.float64):
    """dtype float32: the same fit in float64, then the basis and the product in float32 (as the
    project's float32 kernels do), checked against the float64 direct formula to 1e-4."""
    d = z.shape[1]
    dist = np.sqrt(((z[rng.integers(0, len(z), 500)][:, None, :] - z[None, rng.integers(0, len(z), 500), :]) ** 2)
                   .sum(-1))
    ell = np.median(dist[dist > 0])
    w = rng.standard_normal((d, features)) / ell
    b = rng.uniform(0, 2 * np.pi, features)

    def basis(x):
        xi = np.sqrt(2.0 / features) * np.cos(x @ w + b)
        return np.hstack([np.ones((len(x), 1)), xi])

    xi = basis(z)
    g = xi.T @ xi + lam * len(z) * np.eye(xi.shape[1])
    lower = np.linalg.cholesky(g)
    a = np.linalg.inv(lower)  # the cached L^-1 (c = 1 here: a constant does not change the cost)

    w32, b32, at32 = w.astype(dtype), b.astype(dtype), np.ascontiguousarray(a.T.astype(dtype))
    scale = dtype(np.sqrt(2.0 / features))

    def score(x):
        x = x.astype(dtype, copy=False)
        xi = np.empty((len(x), features + 1), dtype=dtype)
        xi[:, 0] = 1
        np.cos(x @ w32 + b32, out=xi[:, 1:])
        xi[:, 1:] *= scale
        return np.sqrt(((xi @ at32) ** 2).sum(1))

    # check: ||L^-1 xi|| = sqrt(xi^T G^-1 xi)
    q = queries(z, 5, rng)
    direct = np.sqrt(np.einsum("ij,ij->i", basis(q), np.linalg.solve(g, basis(q).T).T))
    rtol = 1e-8 if dtype == np.float64 else 1e-4
    assert np.allclose(score(q), direct, rtol=rtol), "sieve peer disagrees with the direct formula"
    return score


def gemm_peer(z, rng, features=256, dtype=np.float64):
    """The sieve's main product alone, (batch x 257) @ (257 x 257) dense, in NumPy's BLAS: the
    same-shape GEMM of OpenBLAS (or the reference BLAS) against the project's Eigen one."""
    a = rng.standard_normal((features + 1, features + 1)).astype(dtype)

    def score(x):
        xi = np.empty((len(x), features + 1), dtype=dtype)
        xi[:] = x[:, :1]  # any values: the cost is the product's
        return xi @ a

    q = queries(z, 3, rng)
    xi = np.repeat(q[:, :1], features + 1, axis=1).astype(dtype)
    assert np.allclose(score(q), xi @ a), "gemm peer disagrees"
    return score


# ---- kde ------------------------------------------------------------------------------------
def kde_peer(z, rng, components=5):
    from sklearn.neighbors import KernelDensity
    _, _, vt = np.linalg.svd(z - z.mean(0), full_matrices=False)
    proj = vt[:components].T
    p = z @ proj
    sd = p.std(0)
    h = sd * len(p) ** (-1.0 / (components + 4))  # Scott, per component
    scaled = p / h  # a diagonal bandwidth as an isotropic one on rescaled data
    kde = KernelDensity(kernel="gaussian", bandwidth=1.0, algorithm="kd_tree", rtol=1e-8).fit(scaled)

    def score(x):
        return -kde.score_samples((x @ proj) / h)

    q = queries(z, 20, rng)
    u = (q @ proj) / h
    d2 = ((u[:, None, :] - scaled[None, :, :]) ** 2).sum(-1)
    exact = -(np.log(np.exp(-0.5 * d2).sum(1) / len(scaled)) - 0.5 * components * np.log(2 * np.pi))
    assert np.allclose(score(q), exact, rtol=1e-6, atol=1e-6), "kde peer disagrees with the brute-force sum"
    return score


def kde_brute_peer(z, rng, components=5, chunk=256, dtype=np.float64):
    """The same KDE (5 principal components, Scott's bandwidth) as a plain vectorised NumPy brute
    force: squared distances by ||u||^2 + ||s||^2 - 2 u s^T (one GEMM per chunk of queries), then
    a log-sum-exp over the fitted rows; checked against scikit-learn's KernelDensity. dtype
    float32: the fit in float64, the projection, distances and exponentials in float32 (as the
    project's float32 KDE kernel), checked to 1e-3."""
    from sklearn.neighbors import KernelDensity
    _, _, vt = np.linalg.svd(z - z.mean(0), full_matrices=False)
    proj64 = vt[:components].T
    p = z @ proj64
    h64 = p.std(0) * len(p) ** (-1.0 / (components + 4))
    scaled64 = p / h64
    proj, h, scaled = proj64.astype(dtype), h64.astype(dtype), scaled64.astype(dtype)
    sq = (scaled ** 2).sum(1)
    const = dtype(np.log(len(scaled)) + 0.5 * components * np.log(2 * np.pi))

    def score(x):
        u = (x.astype(dtype, copy=False) @ proj) / h
        out = np.empty(len(u), dtype=dtype)
        for i in range(0, len(u), chunk):
            c = u[i:i + chunk]
            e = -0.5 * np.maximum((c ** 2).sum(1)[:, None] + sq[None, :] - 2.0 * c @ scaled.T, 0.0)
            m = e.max(1)
            out[i:i + chunk] = -(m + np.log(np.exp(e - m[:, None]).sum(1))) + const
        return out

    q = queries(z, 20, rng)
    ref = -KernelDensity(kernel="gaussian", bandwidth=1.0, algorithm="kd_tree", rtol=1e-8).fit(scaled64) \
        .score_samples((q @ proj64) / h64)
    tol = 1e-6 if dtype == np.float64 else 1e-3
    assert np.allclose(score(q), ref, rtol=tol, atol=tol), "kde brute-force peer disagrees with scikit-learn"
    return score


# ---- forest ---------------------------------------------------------------------------------
def forest_peer(z, rng, trees=100):
    from sklearn.tree import DecisionTreeRegressor
    n, d = z.shape
    # a smooth random target, as the project's forest fits (core/estimators/ij_forest.h)
    k = 16
    wv = rng.standard_normal((d, k)) / np.sqrt(d)
    c = rng.uniform(0, 2 * np.pi, k)
    y = 3.0 * np.cos(z @ wv + c).sum(1) / np.sqrt(k / 2) + rng.standard_normal(n)
    inbag = np.zeros((n, trees))
    models = []
    for t in range(trees):  # RandomForestRegressor's bootstrap, with the in-bag counts kept
        idx = rng.integers(0, n, n)
        inbag[:, t] = np.bincount(idx, minlength=n)
        models.append(DecisionTreeRegressor(min_samples_leaf=5, max_features=0.15,
                                            random_state=int(rng.integers(1 << 31))).fit(z[idx], y[idx]))
    centred_inbag = inbag - inbag.mean(1, keepdims=True)

    def predictions(x):
        return np.stack([m.predict(x) for m in models], axis=1)  # (m, trees)

    def ij(pred):
        centred = pred - pred.mean(1, keepdims=True)
        cov = centred_inbag @ centred.T / trees  # (n, m)
        return (cov ** 2).sum(0)

    q = queries(z, 4, rng)
    pred = predictions(q)
    direct = np.array([sum(np.cov(inbag[i], pred[j], bias=True)[0, 1] ** 2 for i in range(n)) for j in range(4)])
    assert np.allclose(ij(pred), direct, rtol=1e-8), "IJ formula disagrees with the per-row covariance"
    return ij, predictions


# ---- red ------------------------------------------------------------------------------------
def red_peer(z, rng, width=128, outputs=128):
    def glorot(i, o):
        lim = np.sqrt(6.0 / (i + o))
        return rng.uniform(-lim, lim, (i, o)), np.zeros(o)

    d = z.shape[1]
    target = [glorot(d, width)] + [glorot(width, width) for _ in range(3)] + [glorot(width, outputs)]
    predictor = [glorot(d, width), glorot(width, outputs)]

    def forward(layers, x, leaky):
        for k, (w, b) in enumerate(layers):
            x = x @ w + b
            if k < len(layers) - 1:
                x = np.where(x > 0, x, 0.2 * x) if leaky else np.maximum(x, 0)
        return x

    def score(x):
        return ((forward(predictor, x, False) - forward(target, x, True)) ** 2).mean(1)

    q = queries(z, 3, rng)
    one = np.array([score(q[i:i + 1])[0] for i in range(3)])
    assert np.allclose(score(q), one, rtol=1e-12), "RED peer is not row-wise"
    return score


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("peer", choices=["sieve", "kde", "forest", "red", "all"])
    p.add_argument("--data", default="data")
    p.add_argument("--rows", type=int, default=4000)
    p.add_argument("--batches", default="1,64,256,1024,4096")
    p.add_argument("--repeats", type=int, default=5)
    a = p.parse_args()
    batches = [int(b) for b in a.batches.split(",")]
    blas = blas_in_use()
    for peer in (["sieve", "kde", "forest", "red"] if a.peer == "all" else [a.peer]):
        z, rng = workload(a.data, a.rows)
        if peer == "forest":
            ij, predictions = forest_peer(z, rng)
            # the IJ formula is timed on the trees' predictions, computed beforehand
            predicted = {b: predictions(queries(z, b, rng)) for b in batches}
            timed = {"forest_ij_numpy": lambda q: ij(predicted[len(q)]), "forest_predict_sklearn": predictions}
        else:
            timed = {
                "sieve": lambda: {"sieve_rff256_numpy": sieve_peer(z, rng),
                                  "sieve_rff256_numpy_f32": sieve_peer(z, rng, dtype=np.float32),
                                  "gemm_evb256_numpy_f64": gemm_peer(z, rng),
                                  "gemm_evb256_numpy_f32": gemm_peer(z, rng, dtype=np.float32)},
                "kde": lambda: {"kde_pca5_sklearn": kde_peer(z, rng), "kde_pca5_numpy_brute": kde_brute_peer(z, rng),
                        "kde_pca5_numpy_brute_f32": kde_brute_peer(z, rng, dtype=np.float32)},
                "red": lambda: {"red_numpy": red_peer(z, rng)},
            }[peer]()
        for name, fn in timed.items():
            for b in batches:
                q = queries(z, b, rng)
                s = best_of(fn, q, a.repeats)
                threads = int(os.environ.get("OPENBLAS_NUM_THREADS", os.environ.get("OMP_NUM_THREADS", "0")))
                print(json.dumps({"peer": name, "batch": b, "threads": threads, "fit_rows": len(z), "blas": blas,
                                  "seconds": s, "rows_per_s": b / s}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
