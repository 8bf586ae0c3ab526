"""Through a running reward_server (started by the server fixture on a random port): scores equal
the offline ones bit for bit, sync and async; the status as a dict; refusals and a missing
server raise; Ctrl-C interrupts a wait."""
import os
import pathlib
import random
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import evb
from conftest import BUILD


def unused_url():
    port = random.Random(os.getpid() + 1).randrange(30001, 62000, 4)
    return f"udpm://239.255.76.67:{port}?ttl=0&recv_buf_size=4194304"


def test_scores_through_the_server_equal_offline(server, hopper_model, hopper_demos):
    rng = np.random.default_rng(8)
    obs = np.vstack([hopper_demos[0], hopper_demos[0][:96]])  # 4096 rows
    act = np.vstack([hopper_demos[1], hopper_demos[1][:96]]) + rng.normal(0, 0.2, (4096, 3))
    expected_omega, expected_reward = hopper_model.score(obs, act)
    with evb.RewardClient(server.url, deadline_ms=20000) as client:
        for rows in (1, 64, 4096):
            omega, reward = client.score("hopper", obs[:rows], act[:rows])
            assert omega.tobytes() == expected_omega[:rows].tobytes()
            assert reward.tobytes() == expected_reward[:rows].tobytes()
        futures = [client.score_async("hopper", obs[k * 512:(k + 1) * 512], act[k * 512:(k + 1) * 512])
                   for k in range(8)]
        omega = np.concatenate([f.result(timeout=30)[0] for f in futures])
        assert omega.tobytes() == expected_omega.tobytes()
        stats = client.stats()
        assert stats["sent"] == 11 and stats["replies"] >= 11 and stats["deadline_exceeded"] == 0
        assert client.client_id
        assert client.reply_port > 0  # a port of its own by default (a udpm URL)
    # on the reply URL shared with every client: the same bits
    with evb.RewardClient(server.url, deadline_ms=20000, reply_port=0) as client:
        assert client.reply_port == 0
        omega, reward = client.score("hopper", obs, act)
        assert omega.tobytes() == expected_omega.tobytes() and reward.tobytes() == expected_reward.tobytes()
    # on a reply group of its host (protocol version 4): the same bits
    with evb.RewardClient(server.url, deadline_ms=20000, reply_group="239.255.77.43") as client:
        omega, reward = client.score("hopper", obs, act)
        assert omega.tobytes() == expected_omega.tobytes() and reward.tobytes() == expected_reward.tobytes()
    with pytest.raises(ValueError, match="not a multicast address"):
        evb.RewardClient(server.url, reply_group="10.0.0.1")
    # rows in float32 on the wire (protocol version 5): the offline scores of the rounded rows
    rounded_omega, rounded_reward = hopper_model.score(obs.astype(np.float32).astype(np.float64),
                                                       act.astype(np.float32).astype(np.float64))
    with evb.RewardClient(server.url, deadline_ms=20000, float32_rows=True) as client:
        omega, reward = client.score("hopper", obs, act)
        assert omega.tobytes() == rounded_omega.tobytes() and reward.tobytes() == rounded_reward.tobytes()
        np.testing.assert_allclose(reward, expected_reward, rtol=1e-4)


def test_status_is_a_dict(server, hopper_model):
    s = evb.status(server.url)
    assert s["server_id"] and not s["stopping"]
    (m,) = s["models"]
    assert m["name"] == "hopper" and m["estimator"] == "evb" and m["obs_dim"] == 11 and m["act_dim"] == 3
    assert m["precision"] == hopper_model.info["precision"] == "float32"
    assert s["protocol_version"] == 5
    assert m["tau"] == hopper_model.tau
    assert s["requests"] >= 0 and "latency_p50_us" in s and "bad_request" in s


def test_status_has_reward_status_json_fields(server):
    """evb.status and reward_status --json are one definition (client/status_json.h): same keys,
    same order, the same per-client table."""
    import json
    out = subprocess.run([str(BUILD / "bin" / "reward_status"), "--lcm-url", server.url, "--json", "--count", "1"],
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 0, out.stderr
    tool = json.loads(out.stdout.strip().splitlines()[-1])
    s = evb.status(server.url)
    assert list(s) == list(tool)
    assert [list(m) for m in s["models"]] == [list(m) for m in tool["models"]]
    assert s["protocol_version"] == tool["protocol_version"] == 5
    assert isinstance(s["clients"], list) and s["recv_buf_bytes"] > 0


def test_refusals_raise_with_the_servers_reason(server, hopper_demos):
    obs, act = hopper_demos[0][:10], hopper_demos[1][:10]
    with evb.RewardClient(server.url, deadline_ms=10000) as client:
        with pytest.raises(LookupError, match="unknown_model"):
            client.score("walker", obs, act)
        with pytest.raises(ValueError, match="bad_request"):
            client.score("hopper", obs[:, :5], act)
        with pytest.raises(ValueError, match="invalid_argument"):
            client.score("hopper", obs, act[:9])
        bad = obs.copy()
        bad[2, 2] = np.nan
        with pytest.raises(ValueError, match="invalid_argument"):
            client.score("hopper", bad, act)
        future = client.score_async("walker", obs, act)
        with pytest.raises(LookupError):
            future.result(timeout=30)
        # the client still works after refusals
        assert client.score("hopper", obs, act)[0].shape == (10,)


def test_wrapper_through_the_server(server, hopper_model):
    n = 3
    with evb.RewardClient(server.url, deadline_ms=20000) as client:
        env = evb.wrappers.SupportReward(evb.envs.make_vec("Hopper", n, seed=1), client, model="hopper")
        obs, _ = env.reset()
        rng = np.random.default_rng(9)
        for _ in range(20):
            actions = rng.uniform(-1, 1, (n, 3))
            nxt, reward, _, _, _ = env.step(actions)
            assert reward.tobytes() == hopper_model.score(obs, actions)[1].tobytes()
            obs = nxt


def test_missing_server_times_out_with_the_clients_message(hopper_demos):
    obs, act = hopper_demos[0][:4], hopper_demos[1][:4]
    with evb.RewardClient(unused_url(), deadline_ms=400, retry_ms=100) as client:
        with pytest.raises(TimeoutError, match="deadline_exceeded"):
            client.score("hopper", obs, act)
        with pytest.raises(TimeoutError):
            client.score_async("hopper", obs, act).result(timeout=30)
    with pytest.raises(TimeoutError, match="no server_status on EVB_REWARD_STATUS at .* within 300 ms"):
        evb.status(unused_url(), timeout_ms=300)
    with pytest.raises(ValueError, match="deadline_ms must be positive"):
        evb.RewardClient(unused_url(), deadline_ms=0)
    # a future's callbacks run on the client's reply thread: a blocking call there is refused
    refused = []
    with evb.RewardClient(unused_url(), deadline_ms=200, retry_ms=100) as client:
        def callback(future):
            for call in (client.close, lambda: client.score("hopper", obs, act)):
                try:
                    call()
                except ValueError as e:
                    refused.append(str(e))
        future = client.score_async("hopper", obs, act)
        future.add_done_callback(callback)
        with pytest.raises(TimeoutError):
            future.result(timeout=30)
        for _ in range(100):
            if len(refused) == 2:
                break
            time.sleep(0.05)
        assert client.score_async("hopper", obs, act).exception(timeout=30) is not None  # still open
    assert refused == ["close() from a score_async future's callback would wait for the thread running it; "
                       "do it outside the callback",
                       "score() from a score_async future's callback would wait for the thread running it; "
                       "do it outside the callback"]
    client = evb.RewardClient(unused_url())
    client.close()
    with pytest.raises(ValueError, match="closed"):
        client.score("hopper", obs, act)


def test_ctrl_c_interrupts_a_wait(tmp_path):
    # a child waits on a server that is not there with a long deadline; SIGINT must end the wait
    script = tmp_path / "wait.py"
    script.write_text(textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(BUILD / 'python')!r})
        import numpy as np, evb
        client = evb.RewardClient({unused_url()!r}, deadline_ms=120000)
        try:
            print("waiting", flush=True)
            client.score("hopper", np.zeros((2, 11)), np.zeros((2, 3)))
        except KeyboardInterrupt:
            print("interrupted", flush=True)
            sys.exit(0)
        sys.exit(1)
    """))
    child = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "waiting"
    time.sleep(1.0)  # into the wait
    child.send_signal(signal.SIGINT)
    try:
        out, _ = child.communicate(timeout=60)  # well before the 120 s deadline
    except subprocess.TimeoutExpired:
        child.kill()
        child.communicate()
        pytest.fail("SIGINT did not interrupt RewardClient.score's wait")
    assert child.returncode == 0 and out.strip() == "interrupted"
