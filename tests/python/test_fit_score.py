"""evb.fit / Model.score / save / load against the C++ tools: the same model file as reward_fit
(but for the measured fit time) and bit-identical scores to reward_score."""
import struct

import numpy as np
import pytest

import evb
from conftest import run_tool

# (estimator, options as Python keywords, the same as reward_fit flags, tau)
CASES = [
    ("evb", {}, [], None),
    ("evb", {"precision": "float64"}, ["--precision", "float64"], None),  # evb's default is float32
    ("evb", {"basis": "rff", "features": 64, "lambda_": 0.01}, ["--basis", "rff", "--features", "64",
                                                              "--lambda", "0.01"], "calibrate"),
    ("ij", {"trees": 6, "min_leaf": 20}, ["--trees", "6", "--min-leaf", "20"], 2.5),
    ("kde", {"pca": 3, "whiten": True}, ["--pca", "3", "--whiten"], None),
]


def fnv1a64(data):
    h = 14695981039346656037
    for b in data:
        h = ((h ^ b) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def with_fit_seconds(file_bytes, old, new):
    """The model file with its recorded fit time replaced (the one field a rerun changes) and the
    checksum recomputed."""
    old_b, new_b = struct.pack("<d", old), struct.pack("<d", new)
    assert file_bytes.count(old_b) == 1, "the fit time is not found once in the model file"
    body = file_bytes[:-8].replace(old_b, new_b)
    return body + struct.pack("<Q", fnv1a64(body))


@pytest.mark.parametrize("estimator,options,flags,tau", CASES, ids=[c[0] + str(i) for i, c in enumerate(CASES)])
def test_fit_is_reward_fit_and_score_is_reward_score(estimator, options, flags, tau, hopper_demos, tmp_path):
    obs, act = hopper_demos
    obs, act = obs[:3000], act[:3000]  # three trajectories
    np.save(tmp_path / "o.npy", obs)
    np.save(tmp_path / "a.npy", act)
    tau_flags = [] if tau is None else ["--calibrate"] if tau == "calibrate" else ["--tau", str(tau)]
    code, out, err = run_tool("reward_fit", "--estimator", estimator, "--obs", tmp_path / "o.npy", "--act",
                              tmp_path / "a.npy", "--traj-len", 1000, "--seed", 11, "--out", tmp_path / "cpp.evbm",
                              "--quiet", *tau_flags, *flags)
    assert code == 0, err

    model = evb.fit(estimator, obs, act, traj_len=1000, seed=11, tau=tau, **options)
    model.save(str(tmp_path / "py.evbm"))
    cpp_bytes = (tmp_path / "cpp.evbm").read_bytes()
    py_bytes = (tmp_path / "py.evbm").read_bytes()
    cpp = evb.load(str(tmp_path / "cpp.evbm"))
    # the same file byte for byte once the measured fit time is the same
    assert with_fit_seconds(py_bytes, model.info["fit_seconds"], cpp.info["fit_seconds"]) == cpp_bytes
    assert model.to_bytes() == py_bytes
    assert evb.load(str(tmp_path / "py.evbm")).to_bytes() == py_bytes

    # scores on other rows (the demos' fourth trajectory, actions perturbed) are reward_score's, bitwise
    rng = np.random.default_rng(5)
    test_obs = hopper_demos[0][3000:3500]
    test_act = hopper_demos[1][3000:3500] + rng.normal(0.0, 0.3, (500, 3))
    np.save(tmp_path / "to.npy", test_obs)
    np.save(tmp_path / "ta.npy", test_act)
    code, _, err = run_tool("reward_score", "--model", tmp_path / "cpp.evbm", "--obs", tmp_path / "to.npy", "--act",
                            tmp_path / "ta.npy", "--out", tmp_path / "r.npy", "--quiet")
    assert code == 0, err
    expected = np.load(tmp_path / "r.npy")
    omega, reward = model.score(test_obs, test_act)
    assert omega.dtype == np.float64 and reward.dtype == np.float64
    assert omega.tobytes() == expected[:, 0].tobytes()
    assert reward.tobytes() == expected[:, 1].tobytes()
    assert np.all(omega >= 0) and np.all((reward > 0) & (reward <= 1))
    # the rows side by side score the same
    omega2, reward2 = model.score_rows(np.hstack([test_obs, test_act]))
    assert omega2.tobytes() == omega.tobytes() and reward2.tobytes() == reward.tobytes()


def test_info_is_what_reward_fit_prints(hopper_model, hopper_demos, tmp_path):
    import json
    obs, act = hopper_demos
    np.save(tmp_path / "o.npy", obs)
    np.save(tmp_path / "a.npy", act)
    code, out, err = run_tool("reward_fit", "--estimator", "evb", "--obs", tmp_path / "o.npy", "--act",
                              tmp_path / "a.npy", "--traj-len", 1000, "--seed", 3, "--out", tmp_path / "m.evbm",
                              "--quiet", "--json")
    assert code == 0, err
    printed = json.loads(out)
    info = hopper_model.info
    for key in ("estimator", "precision", "rows", "dims", "obs_dim", "act_dim", "trajectories", "seed", "tau", "reward_power",
                "tau_rule", "held_out_reward_quantiles_10_50_90", "in_sample_reward_quantiles_10_50_90",
                "parameters"):
        # the tool prints 10 significant digits (the exact values are checked by the file test above)
        assert info[key] == pytest.approx(printed[key], rel=1e-9), key
    assert info["rows"] == 4000 and info["obs_dim"] == 11 and info["act_dim"] == 3
    assert hopper_model.obs_dim == 11 and hopper_model.act_dim == 3 and hopper_model.estimator == "evb"
    assert info["precision"] == "float32"  # evb's default


def test_other_layouts_and_dtypes_read_the_same_numbers(hopper_model, hopper_demos):
    obs, act = hopper_demos[0][:300], hopper_demos[1][:300]
    omega, reward = hopper_model.score(obs, act)
    assert evb.evb_native._borrows(obs)
    # Fortran order, a strided slice and a list are converted, never misread
    fortran = np.asfortranarray(obs)
    assert not evb.evb_native._borrows(fortran)
    assert hopper_model.score(fortran, act)[0].tobytes() == omega.tobytes()
    wide = np.zeros((300, 22))
    wide[:, ::2] = obs
    assert not evb.evb_native._borrows(wide[:, ::2])
    assert hopper_model.score(wide[:, ::2], act)[0].tobytes() == omega.tobytes()
    assert hopper_model.score(obs.tolist(), act.tolist())[0].tobytes() == omega.tobytes()
    # float32 and integers are converted to float64 first: the scores of the converted rows
    o32, a32 = obs.astype(np.float32), act.astype(np.float32)
    assert not evb.evb_native._borrows(o32)
    assert hopper_model.score(o32, a32)[0].tobytes() == \
        hopper_model.score(o32.astype(np.float64), a32.astype(np.float64))[0].tobytes()
    oi = np.round(obs * 10).astype(np.int32)
    assert hopper_model.score(oi, act)[0].tobytes() == hopper_model.score(oi.astype(np.float64), act)[0].tobytes()
    # no rows: empty results
    e_omega, e_reward = hopper_model.score(np.zeros((0, 11)), np.zeros((0, 3)))
    assert e_omega.shape == (0,) and e_reward.shape == (0,)


def test_threads_do_not_change_the_model(hopper_demos):
    obs, act = hopper_demos[0][:2000], hopper_demos[1][:2000]
    all_cores = evb.fit("ij", obs, act, traj_len=1000, seed=2, trees=4)
    one = evb.fit("ij", obs, act, traj_len=1000, seed=2, trees=4, threads=1)
    assert with_fit_seconds(one.to_bytes(), one.info["fit_seconds"], all_cores.info["fit_seconds"]) == \
        all_cores.to_bytes()
    with pytest.raises(ValueError, match=r"threads must be >= 0 \(0: all cores\), got -1"):
        evb.fit("ij", obs, act, traj_len=1000, threads=-1)
