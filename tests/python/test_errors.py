"""Bad input raises a Python exception with the C++ tools' message and never takes the
interpreter down: wrong shapes, dtypes, NaN, row counts, options, files."""
import numpy as np
import pytest

import evb
from conftest import run_tool


def tool_error(name, *args):
    code, _, err = run_tool(name, *args)
    assert code != 0
    assert f"{name}: error: " in err, err
    return err.split(f"{name}: error: ", 1)[1].strip()


@pytest.fixture()
def score_files(hopper_demos, hopper_model_file, tmp_path):
    def run(obs, act):
        np.save(tmp_path / "o.npy", obs)
        np.save(tmp_path / "a.npy", act)
        msg = tool_error("reward_score", "--model", hopper_model_file, "--obs", tmp_path / "o.npy", "--act",
                         tmp_path / "a.npy", "--out", tmp_path / "r.npy")
        # the tool names its files where Python names its arguments
        return msg.replace(str(tmp_path / "o.npy"), "obs").replace(str(tmp_path / "a.npy"), "act")
    return run


def test_score_errors_carry_reward_score_messages(hopper_model, hopper_demos, score_files):
    obs, act = hopper_demos[0][:50].copy(), hopper_demos[1][:50].copy()
    bad_cases = {
        "obs columns": (obs[:, :5], act),
        "act columns": (obs, np.hstack([act, act])),
        "row counts": (obs, act[:49]),
    }
    nan_obs = obs.copy()
    nan_obs[7, 4] = np.nan
    inf_act = act.copy()
    inf_act[3, 1] = np.inf
    bad_cases["nan"] = (nan_obs, act)
    bad_cases["inf"] = (obs, inf_act)
    for label, (o, a) in bad_cases.items():
        with pytest.raises(ValueError) as e:
            hopper_model.score(o, a)
        assert str(e.value) == score_files(o, a), label
    with pytest.raises(ValueError, match="obs has a non-finite value nan at row 7, column 4"):
        hopper_model.score(nan_obs, act)


def test_shapes_and_dtypes_are_refused_by_name(hopper_model, hopper_demos):
    obs, act = hopper_demos[0][:20], hopper_demos[1][:20]
    with pytest.raises(ValueError, match=r"obs must be a 2-D array \(rows, columns\), got shape \(11,\)"):
        hopper_model.score(obs[0], act)
    with pytest.raises(ValueError, match=r"act must be a 2-D array .* got shape \(20, 3, 1\)"):
        hopper_model.score(obs, act[:, :, None])
    with pytest.raises(ValueError, match="obs: dtype complex128 is not a real number type"):
        hopper_model.score(obs.astype(np.complex128), act)
    with pytest.raises(ValueError, match="act: dtype bool is not a real number type"):
        hopper_model.score(obs, act > 0)
    with pytest.raises(ValueError, match="obs: dtype <U"):
        hopper_model.score(np.full((20, 11), "x"), act)
    with pytest.raises(ValueError, match="obs: "):
        hopper_model.score([[1.0, 2.0], [3.0]], act)
    with pytest.raises(ValueError, match="rows: 13 columns but the model expects 14"):
        hopper_model.score_rows(np.zeros((2, 13)))


def test_fit_errors_carry_reward_fit_messages(hopper_demos, tmp_path):
    obs, act = hopper_demos[0][:2000], hopper_demos[1][:2000]
    np.save(tmp_path / "o.npy", obs)
    np.save(tmp_path / "a.npy", act)
    common = ["--obs", tmp_path / "o.npy", "--act", tmp_path / "a.npy", "--out", tmp_path / "m.evbm"]
    cases = [
        (dict(estimator="evb", traj_len=1000, bogus=1, colour="red"),
         ["--estimator", "evb", "--traj-len", 1000, "--bogus", 1, "--colour", "red"]),
        (dict(estimator="nope", traj_len=1000), ["--estimator", "nope", "--traj-len", 1000]),
        (dict(estimator="evb", traj_len=1000, basis="cubic"), ["--estimator", "evb", "--traj-len", 1000,
                                                               "--basis", "cubic"]),
        (dict(estimator="evb", traj_len=0), ["--estimator", "evb", "--traj-len", 0]),
        (dict(estimator="evb", traj_len=300), ["--estimator", "evb", "--traj-len", 300]),
        (dict(estimator="evb", traj_len=1000, tau=-1.0), ["--estimator", "evb", "--traj-len", 1000, "--tau", "-1"]),
        (dict(estimator="ij", traj_len=1000, precision="float32"), ["--estimator", "ij", "--traj-len", 1000,
                                                                   "--precision", "float32"]),
        (dict(estimator="evb", traj_len=1000, precision="half"), ["--estimator", "evb", "--traj-len", 1000,
                                                                 "--precision", "half"]),
    ]
    for kwargs, flags in cases:
        expected = tool_error("reward_fit", *common, *flags)
        estimator = kwargs.pop("estimator")
        with pytest.raises(ValueError) as e:
            evb.fit(estimator, obs, act, **kwargs)
        assert str(e.value) in expected, (kwargs, expected)
    with pytest.raises(ValueError, match="tau must be a positive number, None or \"calibrate\""):
        evb.fit("evb", obs, act, traj_len=1000, tau="sometimes")
    with pytest.raises(ValueError, match="option features: expected a number, a string or a bool"):
        evb.fit("evb", obs, act, traj_len=1000, features=[1, 2])
    nan_obs = obs.copy()
    nan_obs[1234, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite value nan at row 1234, column 2"):
        evb.fit("evb", nan_obs, act, traj_len=1000)
    with pytest.raises(ValueError, match="obs has 2000 rows but act has 1000"):
        evb.fit("evb", obs, act[:1000], traj_len=1000)


def test_model_files_errors(tmp_path, hopper_model):
    with pytest.raises(ValueError, match=str(tmp_path / "missing.evbm")):
        evb.load(str(tmp_path / "missing.evbm"))
    junk = tmp_path / "junk.evbm"
    junk.write_bytes(b"not a model file at all, just some bytes")
    with pytest.raises(ValueError, match="bad magic"):
        evb.load(str(junk))
    good = hopper_model.to_bytes()
    broken = tmp_path / "broken.evbm"
    broken.write_bytes(good[:100] + bytes([good[100] ^ 1]) + good[101:])
    with pytest.raises(ValueError, match="checksum"):
        evb.load(str(broken))
    with pytest.raises(ValueError):
        hopper_model.save(str(tmp_path / "no" / "such" / "dir" / "m.evbm"))
