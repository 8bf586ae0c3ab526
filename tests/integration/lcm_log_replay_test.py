#!/usr/bin/python3
"""Reward traffic recorded with LCM's lcm-logger and replayed with lcm-logplayer (docs/protocol.md,
"Recording and replaying traffic"):

1. a reward_server (EVB on the bundled Hopper rows) answers a reward_client run of 6 requests while
   one lcm-logger records the request URL and another the reply URL;
2. the server is stopped, a fresh one started on the same URL, and lcm-logplayer replays the
   recorded requests at it while a third lcm-logger records its replies;
3. every recorded request was answered OK by the fresh server, with Omega and the reward equal bit
   for bit to the first server's replies (and to reward_client's output file);
4. where the Java message types were built (a JDK and liblcm-java: build/java/evb_lcmtypes_java.jar),
   LCM's Java log reader and those types decode every recorded request (what lcm-spy shows).

Exits 77 (ctest: skipped) when host-only multicast or the LCM tools are missing.
    lcm_log_replay_test.py BUILD_DIR SOURCE_DIR
"""
import os
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time

import numpy as np

BUILD, ROOT = sys.argv[1], sys.argv[2]
BIN = os.path.join(BUILD, "bin")
REQUEST_CHANNEL, REPLY_PREFIX = "EVB_REWARD_REQUEST", "EVB_REWARD_REPLY_"
SYNC = 0xEDA1DA01


def skip(why):
    print(f"lcm_log_replay_test: SKIPPED: {why}")
    sys.exit(77)


def fail(why):
    print(f"lcm_log_replay_test: FAILED: {why}")
    sys.exit(1)


def read_log(path):
    """The events of an LCM log file: (channel, data) in order (the format of LCM's log files:
    sync word, event number, timestamp, channel and data lengths, channel, data; big-endian)."""
    events = []
    with open(path, "rb") as f:
        blob = f.read()
    at = 0
    while at + 28 <= len(blob):
        sync, _, _, clen, dlen = struct.unpack_from(">IqqII", blob, at)
        if sync != SYNC:
            fail(f"{path}: no sync word at byte {at}")
        at += 28
        channel = blob[at:at + clen].decode()
        data = blob[at + clen:at + clen + dlen]
        if len(data) != dlen:
            break  # the logger stopped mid-event: that event is incomplete
        events.append((channel, data))
        at += clen + dlen
    return events


def lcm_string(data, at):
    (n,) = struct.unpack_from(">i", data, at)
    return data[at + 4:at + 4 + n - 1].decode(), at + 4 + n


def decode_reply(data):
    """The fields of an evblcm.reward_reply this test compares (lcmtypes/reward_reply.lcm's order,
    after the 8-byte fingerprint): request_id, client_id, status, error, omega and reward as bytes."""
    at = 8
    (request_id,) = struct.unpack_from(">q", data, at)
    client_id, at = lcm_string(data, at + 8)
    (status,) = struct.unpack_from(">b", data, at + 8)
    error, at = lcm_string(data, at + 9)
    (rows,) = struct.unpack_from(">i", data, at + 16)
    at += 20
    omega, reward = data[at:at + 8 * rows], data[at + 8 * rows:at + 16 * rows]
    if len(reward) != 8 * rows:
        fail(f"a reply of {rows} rows is {len(data)} bytes long")
    return request_id, client_id, status, error, omega, reward


def replies_of(path, client_id):
    out = {}
    for channel, data in read_log(path):
        if channel == REPLY_PREFIX + client_id:
            rid, cid, status, error, omega, reward = decode_reply(data)
            if cid != client_id:
                fail(f"a reply on {channel} names client {cid}")
            out.setdefault(rid, []).append((status, error, omega, reward))
    return out


class Procs:
    def __init__(self, work):
        self.work, self.procs = work, []

    def start(self, name, argv):
        log = open(os.path.join(self.work, name + ".log"), "w")
        p = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT)
        self.procs.append((name, p))
        return p

    def log(self, name):
        with open(os.path.join(self.work, name + ".log")) as f:
            return f.read()

    def stop(self, p, sig=signal.SIGINT):
        if p.poll() is None:
            p.send_signal(sig)
        try:
            return p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            return p.wait()

    def close(self):
        for _, p in self.procs:
            if p.poll() is None:
                p.kill()
                p.wait()


def wait_until(pred, seconds, what):
    give_up = time.monotonic() + seconds
    while time.monotonic() < give_up:
        if pred():
            return
        time.sleep(0.02)
    fail(f"timed out after {seconds} s waiting for {what}")


def main():
    for tool in ("lcm-logger", "lcm-logplayer"):
        if not shutil.which(tool):
            skip(f"{tool} is not installed (Debian package liblcm-bin)")
    port = 28000 + (os.getpid() % 500) * 4  # below imitate's 30000 and beside the UDP tests' 20000-28000
    url = f"udpm://239.255.76.67:{port}?ttl=0&recv_buf_size=4194304"
    reply_url = f"udpm://239.255.76.67:{port + 1}?ttl=0&recv_buf_size=4194304"
    work = tempfile.mkdtemp(prefix="evb_lcm_log_")
    procs = Procs(work)
    try:
        run(procs, work, url, reply_url)
    finally:
        procs.close()
    shutil.rmtree(work, ignore_errors=True)
    print("lcm_log_replay_test: passed")


def run(procs, work, url, reply_url):
    path = lambda name: os.path.join(work, name)
    obs = np.load(os.path.join(ROOT, "data", "Hopper-v2.observations.npy"))
    act = np.load(os.path.join(ROOT, "data", "Hopper-v2.actions.npy"))
    rng = np.random.default_rng(11)
    np.save(path("obs.npy"), obs[2000:2600])
    np.save(path("act.npy"), act[2000:2600] + rng.normal(0.0, 0.2, (600, act.shape[1])))
    np.save(path("fit_obs.npy"), obs[:2000])
    np.save(path("fit_act.npy"), act[:2000])
    fit = subprocess.run([os.path.join(BIN, "reward_fit"), "--estimator", "evb", "--obs", path("fit_obs.npy"),
                          "--act", path("fit_act.npy"), "--traj-len", "1000", "--features", "64", "--seed", "3",
                          "--out", path("hopper.model")], capture_output=True, text=True)
    if fit.returncode != 0:
        fail(f"reward_fit: {fit.stderr}")

    def serve(name):
        server = procs.start(name, [os.path.join(BIN, "reward_server"), "--model", "hopper=" + path("hopper.model"),
                                    "--lcm-url", url, "--status-period-ms", "50"])
        health = subprocess.run([os.path.join(BIN, "reward_status"), "--lcm-url", url, "--health", "--model",
                                 "hopper", "--timeout-ms", "10000"], capture_output=True, text=True)
        if health.returncode == 3 and server.poll() is None:
            skip(f"no status heard over host-only multicast on {url} (needs a multicast route)")
        if health.returncode != 0:
            fail(f"{name} not ready: {health.stdout}{health.stderr}{procs.log(name)}")
        return server

    def logger(name, on_url, channel):
        # LCM 1.3.1's lcm-logger lists -l in its help but refuses it: only --lcm-url= works
        return procs.start(name, ["lcm-logger", "--lcm-url=" + on_url, "--channel=" + channel, "--force",
                                  "--flush-interval=20", "--quiet", path(name + ".lcmlog")])

    # 1. the run, recorded; the reply logger records the status too, so its file growing says it listens
    first = serve("server1")
    requests_logger = logger("requests", url, REQUEST_CHANNEL)
    replies1_logger = logger("replies1", reply_url, ".*")
    wait_until(lambda: os.path.exists(path("replies1.lcmlog")) and os.path.getsize(path("replies1.lcmlog")) > 0,
               10, "lcm-logger to record the server's status")
    time.sleep(0.3)  # the request logger started beside it: give it the same time to subscribe
    # replies on the shared reply URL (--reply-port 0), where the loggers listen; a replayed request
    # is answered on the port it names, so a client's own port would take the replay's replies
    client = subprocess.run([os.path.join(BIN, "reward_client"), "--model", "hopper", "--obs", path("obs.npy"),
                             "--act", path("act.npy"), "--out", path("out.npy"), "--batch-rows", "100",
                             "--lcm-url", url, "--client-id", "replayed", "--deadline-ms", "20000",
                             "--reply-port", "0"],
                            capture_output=True, text=True)
    if client.returncode != 0:
        fail(f"reward_client: {client.stderr}")
    time.sleep(0.3)
    for p in (requests_logger, replies1_logger):
        procs.stop(p)
    if procs.stop(first, signal.SIGTERM) != 0:
        fail(f"server1 did not stop cleanly: {procs.log('server1')}")

    requests = [data for channel, data in read_log(path("requests.lcmlog")) if channel == REQUEST_CHANNEL]
    original = replies_of(path("replies1.lcmlog"), "replayed")
    if not requests:
        fail("lcm-logger recorded no request")
    if len(original) != 6:
        fail(f"the first server's replies answer {len(original)} requests, not 6: {sorted(original)}")
    request_ids = {struct.unpack_from(">q", data, 8)[0] for data in requests}  # request_id follows the fingerprint
    if request_ids != set(original):
        fail(f"recorded request ids {sorted(request_ids)} but replies to {sorted(original)}")
    out = np.load(path("out.npy"))
    got = np.concatenate([np.frombuffer(original[rid][0][2], ">f8") for rid in sorted(original)])
    if not np.array_equal(got, out[:, 0]):
        fail("the recorded replies' Omega differs from reward_client's output")

    # 2. a fresh server, the recorded requests replayed at it
    second = serve("server2")
    replies2_logger = logger("replies2", reply_url, ".*")
    wait_until(lambda: os.path.exists(path("replies2.lcmlog")) and os.path.getsize(path("replies2.lcmlog")) > 0,
               10, "lcm-logger to record the fresh server's status")
    player = subprocess.run(["lcm-logplayer", "--lcm-url=" + url, "--speed=4", path("requests.lcmlog")],
                            capture_output=True, text=True, timeout=60)
    if player.returncode != 0:
        fail(f"lcm-logplayer: {player.stdout}{player.stderr}")

    def all_replayed():
        replayed = replies_of(path("replies2.lcmlog"), "replayed")
        return set(replayed) >= request_ids

    wait_until(all_replayed, 10, "the fresh server's replies to every replayed request")
    procs.stop(replies2_logger)
    if procs.stop(second, signal.SIGTERM) != 0:
        fail(f"server2 did not stop cleanly: {procs.log('server2')}")

    # 3. answered, and bit for bit what the first server said
    replayed = replies_of(path("replies2.lcmlog"), "replayed")
    for rid in sorted(request_ids):
        status, error, omega, reward = original[rid][0]
        for status2, error2, omega2, reward2 in replayed[rid]:
            if status2 != 0 or status != 0:
                fail(f"request {rid}: status {status} then {status2} on replay ({error}{error2})")
            if omega2 != omega or reward2 != reward:
                fail(f"request {rid}: the replayed reply's scores differ from the original's")
    print(f"lcm_log_replay_test: {len(requests)} recorded requests, every one answered again bit for bit")

    # 4. LCM's Java reader and the generated Java types decode the recording
    jar = os.path.join(BUILD, "java", "evb_lcmtypes_java.jar")
    lcm_jar = "/usr/share/java/lcm.jar"
    if not (os.path.exists(jar) and os.path.exists(lcm_jar) and shutil.which("javac") and shutil.which("java")):
        print("lcm_log_replay_test: Java types not built (no JDK or liblcm-java): the Java decode step is skipped")
        return
    classes = path("java")
    os.makedirs(classes)
    cp = f"{lcm_jar}:{jar}"
    javac = subprocess.run(["javac", "-cp", cp, "-d", classes, os.path.join(ROOT, "tests", "integration", "DecodeLog.java")],
                           capture_output=True, text=True)
    if javac.returncode != 0:
        fail(f"javac DecodeLog.java: {javac.stderr}")
    java = subprocess.run(["java", "-cp", f"{cp}:{classes}", "DecodeLog", path("requests.lcmlog"), REQUEST_CHANNEL],
                          capture_output=True, text=True, timeout=60)
    if java.returncode != 0:
        fail(f"DecodeLog: {java.stdout}{java.stderr}")
    line = java.stdout.strip()
    ids = sorted(int(x) for x in line.rsplit(" ", 1)[-1].split(","))
    # every request is 100 rows (a resend is the same bytes again)
    if not line.startswith(f"decoded {len(requests)} requests, {100 * len(requests)} rows, ") or set(ids) != request_ids:
        fail(f"the Java types decoded '{line}', want {len(requests)} requests with ids {sorted(request_ids)}")
    print(f"lcm_log_replay_test: Java: {line}")


if __name__ == "__main__":
    main()
