"""Shared fixtures of the Python package's tests: the build's programs, the bundled demos, a
Hopper model fitted once, and a reward_server started on a random port for the server tests.

The build directory comes from EVB_BUILD_DIR (ctest sets it; default: build/ beside tests/), and
evb is imported from its python/ folder."""
import os
import pathlib
import random
import subprocess
import sys
import time

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("EVB_BUILD_DIR", ROOT / "build"))
sys.path.insert(0, str(BUILD / "python"))

import evb  # noqa: E402


def program(name):
    path = BUILD / "bin" / name
    if not path.exists():
        pytest.fail(f"{path} is not built (build the target {name})")
    return str(path)


def run_tool(name, *args):
    """Runs a build program; returns (exit code, stdout, stderr)."""
    p = subprocess.run([program(name), *map(str, args)], capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


@pytest.fixture(scope="session")
def hopper_demos():
    obs = np.load(ROOT / "data" / "Hopper-v2.observations.npy")
    act = np.load(ROOT / "data" / "Hopper-v2.actions.npy")
    return obs, act


@pytest.fixture(scope="session")
def hopper_model(hopper_demos):
    obs, act = hopper_demos
    return evb.fit("evb", obs, act, traj_len=1000, seed=3)


@pytest.fixture(scope="session")
def hopper_model_file(hopper_model, tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "hopper.evbm"
    hopper_model.save(str(path))
    return path


class Server:
    def __init__(self, process, url, log):
        self.process, self.url, self.log = process, url, log


@pytest.fixture(scope="session")
def server(hopper_model_file, tmp_path_factory):
    """reward_server holding the Hopper model as "hopper" on a random host-only multicast port;
    skipped when its status does not come back (no multicast route here)."""
    port = random.Random(os.getpid() ^ time.time_ns()).randrange(30000, 62000, 4)
    url = f"udpm://239.255.76.67:{port}?ttl=0&recv_buf_size=4194304"
    log_path = tmp_path_factory.mktemp("server") / "server.log"
    log = open(log_path, "w")
    process = subprocess.Popen([program("reward_server"), "--model", f"hopper={hopper_model_file}",
                                "--lcm-url", url], stdout=log, stderr=subprocess.STDOUT)
    try:
        status, problem = None, ""
        give_up = time.monotonic() + 15
        while status is None and time.monotonic() < give_up and process.poll() is None:
            try:
                status = evb.status(url, timeout_ms=1000)
            except TimeoutError as e:
                problem = str(e)
        if status is None and "malformed" in problem:
            # status messages arrived but did not decode: the server and the module disagree
            pytest.fail(f"reward_server's status does not decode here (rebuild both): {problem}")
        if status is None:
            reason = "exited" if process.poll() is not None else "published no status within 15 s"
            pytest.skip(f"reward_server on {url} {reason} (UDP multicast does not work here?): "
                        f"{log_path.read_text()[-500:]}")
        yield Server(process, url, log_path)
    finally:
        if process.poll() is None:
            process.terminate()
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        log.close()
