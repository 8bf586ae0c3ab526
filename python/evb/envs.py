"""The project's MuJoCo environments (Hopper, Walker2d, HalfCheetah) with Gymnasium's API.

make(name, seed=0) is one environment: reset(seed=None) -> (obs, info), step(action) -> (obs,
reward, terminated, truncated, info), observation_space / action_space with shape, low, high.
make_vec(name, n, seed=0) steps n of them on C++ threads with arrays of n rows; an episode that
ends is reset within the same step, its last observation in info["final_observation"] (rows
marked by info["_final_observation"]), as Gymnasium's vector environments do.

Seeds: make(seed=s) fixes every episode's reset noise (each reset() draws the next episode's
seed from a generator seeded with s); reset(seed=s) restarts that generator. Environment i of
make_vec(name, n, seed=s) is make(name, seed=s + i), and its reset(seed=s) reseeds environment i
with s + i. Gymnasium itself is not needed.
"""
import numpy as np

from . import evb_native as _native


class Box:
    """A box of real vectors (Gymnasium's spaces.Box, the attributes rollout code reads)."""

    def __init__(self, low, high, shape=None, dtype=np.float64):
        shape = tuple(shape) if shape is not None else np.shape(low)
        self.shape = shape
        self.dtype = np.dtype(dtype)
        self.low = np.broadcast_to(np.asarray(low, dtype=self.dtype), shape).copy()
        self.high = np.broadcast_to(np.asarray(high, dtype=self.dtype), shape).copy()

    def sample(self, rng=None):
        """A uniform point of the box (finite bounds), from rng (a numpy Generator) or a fresh one."""
        rng = rng if rng is not None else np.random.default_rng()
        return rng.uniform(self.low, self.high).astype(self.dtype)

    def contains(self, x):
        x = np.asarray(x)
        return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))

    def __repr__(self):
        return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"


def names():
    """The environment names make() accepts."""
    return list(_native.environment_names())


class _Environment:
    """What Env and VecEnv share: the native environment in _env and Gymnasium's attributes."""

    render_mode = None

    @property
    def name(self):
        return self._env.name

    @property
    def unwrapped(self):
        return self

    def reset(self, *, seed=None, options=None):
        return self._env.reset(seed), {}

    def close(self):
        pass


class Env(_Environment):
    """One environment (see the module's doc)."""

    metadata = {"render_modes": []}

    def __init__(self, name, seed=0):
        self._env = _native.Env(name, seed)
        self.observation_space = Box(-np.inf, np.inf, (self._env.obs_dim,))
        self.action_space = Box(self._env.action_low, self._env.action_high)
        self.max_episode_steps = self._env.max_episode_steps

    def step(self, action):
        obs, reward, terminated, truncated = self._env.step(action)
        return obs, reward, terminated, truncated, {}

    def __repr__(self):
        return f"<evb.envs.Env {self.name}>"


class VecEnv(_Environment):
    """n environments stepped together on C++ threads (see the module's doc)."""

    metadata = {"render_modes": [], "autoreset_mode": "same-step"}

    def __init__(self, name, n, seed=0):
        self._env = _native.VecEnv(name, n, seed)
        self.num_envs = self._env.num_envs
        low, high = self._env.action_low, self._env.action_high
        self.single_observation_space = Box(-np.inf, np.inf, (self._env.obs_dim,))
        self.single_action_space = Box(low, high)
        self.observation_space = Box(-np.inf, np.inf, (n, self._env.obs_dim))
        self.action_space = Box(np.tile(low, (n, 1)), np.tile(high, (n, 1)))
        self.max_episode_steps = self._env.max_episode_steps

    def step(self, actions):
        obs, reward, terminated, truncated, final_obs = self._env.step(actions)
        info = {}
        ended = terminated | truncated
        if ended.any():
            info["final_observation"] = final_obs
            info["_final_observation"] = ended
        return obs, reward, terminated, truncated, info

    def __repr__(self):
        return f"<evb.envs.VecEnv {self.name} x{self.num_envs}>"


def make(name, seed=0):
    """One environment by name ("Hopper", "Walker2d", "HalfCheetah")."""
    return Env(name, seed)


def make_vec(name, n, seed=0):
    """n environments of one kind, stepped on C++ threads."""
    return VecEnv(name, n, seed)
