"""EVB from Python: fit and score support rewards, score through a running reward_server, and the
project's MuJoCo environments with Gymnasium's API.

    import evb
    model = evb.fit("evb", obs, act, traj_len=1000, seed=0, basis="rff", features=256)
    omega, reward = model.score(obs, act)
    model.save("hopper.evbm"); same = evb.load("hopper.evbm")

    with evb.RewardClient() as client:            # a running reward_server --model hopper=...
        omega, reward = client.score("hopper", obs, act)

    env = evb.wrappers.SupportReward(evb.envs.make("Hopper", seed=0), model)

Every call runs the same C++ code as the command-line tools (reward_fit, reward_score,
reward_client, reward_status); bad input raises ValueError with the tools' message.
"""
import atexit as _atexit
import weakref as _weakref

from .evb_native import Model, fit, load, status
from .evb_native import RewardClient as _NativeRewardClient
from . import envs, wrappers

__all__ = ["Model", "RewardClient", "fit", "load", "status", "envs", "wrappers"]

# clients still open at interpreter exit are closed first: their reply thread must not try to
# complete a future while the interpreter is being torn down
_open_clients = _weakref.WeakSet()


class RewardClient(_NativeRewardClient):
    __doc__ = _NativeRewardClient.__doc__

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        _open_clients.add(self)


@_atexit.register
def _close_clients():
    for client in list(_open_clients):
        client.close()
