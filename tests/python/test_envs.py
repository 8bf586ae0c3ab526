"""evb.envs: the project's environments with Gymnasium's API, seeded, and make_vec stepping n
of them on C++ threads exactly as n single environments."""
import numpy as np
import pytest

import evb

DIMS = {"Hopper": (11, 3), "Walker2d": (17, 6), "HalfCheetah": (17, 6)}


def rollout(env, actions, seed):
    obs, info = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append((obs, reward, terminated, truncated))
        if terminated or truncated:
            break
    return out


@pytest.mark.parametrize("name", sorted(DIMS))
def test_gymnasium_api(name):
    env = evb.envs.make(name, seed=1)
    obs_dim, act_dim = DIMS[name]
    assert env.observation_space.shape == (obs_dim,) and env.action_space.shape == (act_dim,)
    assert np.all(env.action_space.low < env.action_space.high)
    assert np.all(np.isinf(env.observation_space.high))
    assert env.max_episode_steps == 1000
    obs, info = env.reset(seed=4)
    assert isinstance(info, dict) and obs.shape == (obs_dim,) and obs.dtype == np.float64
    assert env.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = env.step(np.zeros(act_dim))
    assert obs.shape == (obs_dim,) and isinstance(reward, float)
    assert isinstance(terminated, bool) and isinstance(truncated, bool) and info == {}
    assert name in evb.envs.names()


def test_seeds_fix_episodes():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (60, 3))
    a = rollout(evb.envs.make("Hopper", seed=9), actions, seed=21)
    b = rollout(evb.envs.make("Hopper", seed=5), actions, seed=21)
    assert np.array_equal(a[0], b[0])
    for x, y in zip(a[1:], b[1:]):
        assert np.array_equal(x[0], y[0]) and x[1:] == y[1:]
    c = rollout(evb.envs.make("Hopper"), actions, seed=22)
    assert not np.array_equal(a[0], c[0])
    # reset() without a seed continues the generator of make(seed=...)
    e1, e2 = evb.envs.make("Hopper", seed=9), evb.envs.make("Hopper", seed=9)
    first = [e1.reset()[0] for _ in range(3)]
    second = [e2.reset()[0] for _ in range(3)]
    assert all(np.array_equal(x, y) for x, y in zip(first, second))
    assert not np.array_equal(first[0], first[1])


def test_hopper_falls_and_terminates():
    env = evb.envs.make("Hopper", seed=0)
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    for t in range(1000):
        obs, reward, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 3))
        if terminated or truncated:
            break
    assert terminated and t < 999
    with pytest.raises(RuntimeError):
        env.step(np.zeros(3))  # the episode has ended: reset first


def test_make_vec_is_n_single_environments():
    n, steps = 3, 120
    rng = np.random.default_rng(2)
    actions = rng.uniform(-1, 1, (steps, n, 3))
    vec = evb.envs.make_vec("Hopper", n, seed=40)
    assert vec.num_envs == n and vec.observation_space.shape == (n, 11) and vec.single_action_space.shape == (3,)
    singles = [evb.envs.make("Hopper", seed=40 + i) for i in range(n)]
    obs, _ = vec.reset()
    single_obs = np.stack([e.reset()[0] for e in singles])
    assert np.array_equal(obs, single_obs)
    ended_episodes = 0
    for t in range(steps):
        obs, reward, terminated, truncated, info = vec.step(actions[t])
        for i, e in enumerate(singles):
            o, r, term, trunc, _ = e.step(actions[t, i])
            assert r == reward[i] and term == terminated[i] and trunc == truncated[i]
            if term or trunc:
                ended_episodes += 1
                assert info["_final_observation"][i]
                assert np.array_equal(info["final_observation"][i], o)
                o, _ = e.reset()  # the vector reset it in the same step
            assert np.array_equal(obs[i], o)
    assert ended_episodes > 0  # random actions topple the hopper: autoreset was exercised
    # reset(seed=s) reseeds environment i with s + i
    obs, _ = vec.reset(seed=7)
    assert all(np.array_equal(obs[i], evb.envs.make("Hopper").reset(seed=7 + i)[0]) for i in range(n))


def test_bad_input_raises():
    with pytest.raises(ValueError, match="Hopper"):
        evb.envs.make("Ant")
    env = evb.envs.make("Hopper")
    with pytest.raises(ValueError, match="step before reset"):
        env.step(np.zeros(3))
    env.reset()
    with pytest.raises(ValueError, match=r"action must be a 1-D array of 3 values, got shape \(4,\)"):
        env.step(np.zeros(4))
    with pytest.raises(ValueError):
        env.step(np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="action: dtype"):
        env.step(np.array(["a", "b", "c"]))
    vec = evb.envs.make_vec("Walker2d", 2)
    vec.reset()
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 6\), got \(3, 6\)"):
        vec.step(np.zeros((3, 6)))
    with pytest.raises(ValueError, match="n must be positive"):
        evb.envs.make_vec("Hopper", 0)
