"""SupportReward: an environment whose reward is a support reward instead of its own.

Each step's reward becomes the support reward of the (observation, action) row the step started
from, scored by a local evb.Model or through a running reward_server by an evb.RewardClient (one
request per step; one batch of n rows per step for a vector environment). The environment's own
reward is kept in info["true_reward"] and the row's support score in info["support_omega"].

Any object with Gymnasium's Env API (reset(seed=...) -> (obs, info), step(a) -> 5-tuple) works;
a vector environment is recognised by its num_envs attribute.
"""
import numpy as np


class SupportReward:
    """env with its reward replaced by scorer's support reward (see the module's doc).

    scorer: an evb.Model (model must be None), an evb.RewardClient (model: the served model's
    name), or any object whose score(obs, act) / score(model, obs, act) returns (omega, reward).
    """

    def __init__(self, env, scorer, model=None):
        self.env = env
        self.scorer = scorer
        self.model = model
        self._vector = getattr(env, "num_envs", None) is not None
        self._obs = None

    def __getattr__(self, name):
        # everything else (spaces, metadata, close, ...) is the wrapped environment's
        if name in ("env", "scorer", "model", "_vector", "_obs"):
            raise AttributeError(name)
        return getattr(self.env, name)

    @property
    def unwrapped(self):
        return getattr(self.env, "unwrapped", self.env)

    def _score(self, obs, act):
        if self.model is None:
            return self.scorer.score(obs, act)
        return self.scorer.score(self.model, obs, act)

    def reset(self, *, seed=None, options=None):
        if options is None:
            obs, info = self.env.reset(seed=seed)
        else:
            obs, info = self.env.reset(seed=seed, options=options)
        self._obs = np.array(obs, dtype=np.float64)
        return obs, info

    def step(self, action):
        if self._obs is None:
            raise RuntimeError("SupportReward: step before reset: call reset() first")
        before = self._obs
        act = np.asarray(action, dtype=np.float64)
        obs, true_reward, terminated, truncated, info = self.env.step(action)
        if self._vector:
            omega, reward = self._score(before.reshape(len(before), -1), act.reshape(len(act), -1))
        else:
            omega, reward = self._score(before.reshape(1, -1), act.reshape(1, -1))
            omega, reward = float(omega[0]), float(reward[0])
        info = dict(info)
        info["true_reward"] = true_reward
        info["support_omega"] = omega
        # after a vector environment's same-step reset, obs already starts the next episode
        self._obs = np.array(obs, dtype=np.float64)
        return obs, reward, terminated, truncated, info

    def close(self):
        close = getattr(self.env, "close", None)
        if close is not None:
            close()
