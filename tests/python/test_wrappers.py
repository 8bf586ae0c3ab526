"""evb.wrappers.SupportReward on a minimal hand-written environment and on the project's
environments (single and vector), with a local Model and a recording scorer."""
import numpy as np
import pytest

import evb


class PointEnv:
    """A Gymnasium-style environment written by hand: a point on a line pushed by the action
    (obs = [x, v]); reward -|x|; ends after 25 steps. Nothing of evb inside."""

    def __init__(self):
        self.t, self.state = 0, np.zeros(2)

    def reset(self, seed=None):
        rng = np.random.default_rng(seed)
        self.t, self.state = 0, rng.uniform(-1, 1, 2)
        return self.state.copy(), {"start": True}

    def step(self, action):
        x, v = self.state
        v = 0.9 * v + 0.1 * float(np.asarray(action).reshape(-1)[0])
        self.state = np.array([x + v, v])
        self.t += 1
        return self.state.copy(), -abs(self.state[0]), False, self.t >= 25, {"t": self.t}


class Recorder:
    """A scorer that records what it was asked and answers omega = sum of the row."""

    def __init__(self):
        self.calls = []

    def score(self, obs, act):
        self.calls.append((np.array(obs), np.array(act)))
        omega = np.asarray(obs).sum(axis=1) + np.asarray(act).sum(axis=1)
        return omega, np.exp(-np.abs(omega))


@pytest.fixture(scope="module")
def point_model():
    # "expert" rows of the point env: a seeded controller pulling x to 0
    rng = np.random.default_rng(3)
    env, obs_rows, act_rows = PointEnv(), [], []
    for episode in range(8):
        obs, _ = env.reset(seed=episode)
        for _ in range(25):
            a = np.array([-2.0 * obs[0] - obs[1] + rng.normal(0, 0.05)])
            obs_rows.append(obs)
            act_rows.append(a)
            obs, *_ = env.step(a)
    return evb.fit("evb", np.array(obs_rows), np.array(act_rows), traj_len=25, seed=0, basis="poly2")


def test_hand_written_env_with_local_model(point_model):
    env = evb.wrappers.SupportReward(PointEnv(), point_model)
    obs, info = env.reset(seed=1)
    assert info == {"start": True}
    rng = np.random.default_rng(4)
    before = obs
    for t in range(25):
        a = rng.uniform(-1, 1, 1)
        obs, reward, terminated, truncated, info = env.step(a)
        omega, expected = point_model.score(before[None], a[None])
        assert reward == expected[0] and info["support_omega"] == omega[0]
        assert info["true_reward"] == -abs(obs[0]) and info["t"] == t + 1
        before = obs
    assert truncated
    # the expert's own behaviour earns more support reward than random pushes
    expert, random_ = [], []
    for policy, out in ((lambda o: np.array([-2 * o[0] - o[1]]), expert), (lambda o: rng.uniform(-3, 3, 1), random_)):
        obs, _ = env.reset(seed=100)
        for _ in range(25):
            obs, r, *_ = env.step(policy(obs))
            out.append(r)
    assert np.mean(expert) > np.mean(random_)


def test_single_env_scores_the_row_the_step_started_from():
    recorder = Recorder()
    env = evb.wrappers.SupportReward(evb.envs.make("Hopper", seed=2), recorder)
    assert env.action_space.shape == (3,)  # the wrapped environment's attributes show through
    obs, _ = env.reset(seed=3)
    a = np.full(3, 0.1)
    nxt, reward, _, _, info = env.step(a)
    (o, act), = recorder.calls
    assert o.shape == (1, 11) and np.array_equal(o[0], obs) and np.array_equal(act[0], a)
    assert reward == np.exp(-abs(obs.sum() + a.sum()))
    raw = evb.envs.make("Hopper", seed=2)
    raw.reset(seed=3)
    assert info["true_reward"] == raw.step(a)[1]


def test_vector_env_scores_one_batch_per_step(hopper_model):
    n = 4
    vec = evb.envs.make_vec("Hopper", n, seed=10)
    recorder = Recorder()
    env = evb.wrappers.SupportReward(vec, recorder)
    obs, _ = env.reset()
    rng = np.random.default_rng(6)
    for t in range(30):
        actions = rng.uniform(-1, 1, (n, 3))
        nxt, reward, terminated, truncated, info = env.step(actions)
        o, a = recorder.calls[-1]
        assert len(recorder.calls) == t + 1 and o.shape == (n, 11) and np.array_equal(o, obs)
        assert np.array_equal(reward, np.exp(-np.abs(obs.sum(1) + actions.sum(1))))
        assert info["true_reward"].shape == (n,)
        obs = nxt
    # with the fitted model: the vector's rewards are the model's scores of the batch
    env = evb.wrappers.SupportReward(evb.envs.make_vec("Hopper", n, seed=10), hopper_model)
    obs, _ = env.reset()
    actions = rng.uniform(-1, 1, (n, 3))
    _, reward, _, _, info = env.step(actions)
    omega, expected = hopper_model.score(obs, actions)
    assert reward.tobytes() == expected.tobytes() and info["support_omega"].tobytes() == omega.tobytes()


def test_step_before_reset():
    env = evb.wrappers.SupportReward(PointEnv(), Recorder())
    with pytest.raises(RuntimeError, match="step before reset"):
        env.step(np.zeros(1))
