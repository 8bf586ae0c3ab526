#!/usr/bin/python3
"""Faults between reward clients and reward_server, counted (docs/reliability.md, issue 7).

    /usr/bin/python3 scripts/fault_table.py [--build build] [--doc docs/reliability.md] [--clients 3]

Fits a small EVB model on the bundled Hopper demonstrations, computes every client's expected
scores offline with reward_score, then for each scenario starts reward_server, puts
fault_relay between it and the clients when the scenario has network faults, runs the clients
(reward_client processes scoring 1000 rows each in batches of 50), applies the scenario's server
fault (SIGSTOP/SIGCONT, SIGKILL and restart), and counts: requests (batches) sent, answered,
retried, answered REJECTED_OVERLOADED, lost (batches a client gave up on) and answered wrongly
(rows whose Omega or reward differ from reward_score by any bit). Writes the table between
<!-- faults:begin --> and <!-- faults:end --> in --doc.
"""
import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

from doc_blocks import update_doc_block

# name, relay settings (None: clients talk to the server directly), server fault
SCENARIOS = [
    ("no faults", None, None),
    ("5% loss each way", ["--drop", "0.05"], None),
    ("20% loss each way", ["--drop", "0.2"], None),
    ("50% duplication, 0-30 ms delay (reordering)", ["--duplicate", "0.5", "--delay-ms", "0:30"], None),
    ("20% loss, 20% duplication, 0-20 ms delay", ["--drop", "0.2", "--duplicate", "0.2", "--delay-ms", "0:20"],
     None),
    ("server SIGSTOP 1 s mid-run, then SIGCONT", None, "pause"),
    ("server SIGKILL mid-run, restarted 0.3 s later", None, "kill"),
]
ROWS, BATCH = 1000, 50


def url(port):
    return f"udpm://239.255.76.67:{port}?ttl=0&recv_buf_size=4194304"


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--build", default="build")
    p.add_argument("--data", default="data")
    p.add_argument("--doc", default="docs/reliability.md")
    p.add_argument("--clients", type=int, default=3)
    p.add_argument("--port", type=int, default=47000, help="first of the 8 ports used")
    a = p.parse_args()
    tool = lambda *parts: os.path.join(a.build, "bin", parts[-1])  # noqa: E731  (every program is in bin/)
    for t in (("server", "reward_server"), ("tools", "reward_client"), ("tools", "fault_relay"),
              ("tools", "reward_fit"), ("tools", "reward_score")):
        if not os.access(tool(*t), os.X_OK):
            sys.exit(f"fault_table: error: {tool(*t)} is missing (build the project first)")
    server_url, client_url = url(a.port), url(a.port + 4)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        obs = np.load(os.path.join(a.data, "Hopper-v2.observations.npy"))
        act = np.load(os.path.join(a.data, "Hopper-v2.actions.npy"))
        model = os.path.join(tmp, "hopper.model")
        subprocess.run([tool("tools", "reward_fit"), "--estimator", "evb", "--obs",
                        os.path.join(a.data, "Hopper-v2.observations.npy"), "--act",
                        os.path.join(a.data, "Hopper-v2.actions.npy"), "--traj-len", "1000", "--out", model,
                        "--quiet"], check=True, capture_output=True)
        rng = np.random.default_rng(5)
        expected = []
        for c in range(a.clients):
            o = obs[(1000 * c) % 4000:(1000 * c) % 4000 + ROWS]
            ac = act[(1000 * c) % 4000:(1000 * c) % 4000 + ROWS] + rng.normal(0, 0.2, (ROWS, act.shape[1]))
            np.save(os.path.join(tmp, f"obs{c}.npy"), o)
            np.save(os.path.join(tmp, f"act{c}.npy"), ac)
            ref = os.path.join(tmp, f"ref{c}.npy")
            subprocess.run([tool("tools", "reward_score"), "--model", model, "--obs", os.path.join(tmp, f"obs{c}.npy"),
                            "--act", os.path.join(tmp, f"act{c}.npy"), "--out", ref, "--quiet"], check=True)
            expected.append(np.load(ref))

        def start_server(extra=()):
            log = open(os.path.join(tmp, "server.log"), "a")
            return subprocess.Popen([tool("server", "reward_server"), "--model", "h=" + model, "--lcm-url",
                                     server_url, *extra], stdout=log, stderr=log)

        for name, relay_args, server_fault in SCENARIOS:
            print(f"fault_table: {name}", flush=True)
            server = start_server(["--batch-delay-us", "20000"] if server_fault else [])
            time.sleep(0.5)
            relay = None
            if relay_args is not None:
                relay = subprocess.Popen([tool("tools", "fault_relay"), "--client-url", client_url, "--server-url",
                                          server_url, "--seed", "11", "--json", *relay_args],
                                         stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
                time.sleep(0.3)
            target = client_url if relay is not None else server_url
            clients = []
            for c in range(a.clients):
                out = os.path.join(tmp, f"out{c}.npy")
                if os.path.exists(out):
                    os.remove(out)
                clients.append(subprocess.Popen(
                    [tool("tools", "reward_client"), "--model", "h", "--obs", os.path.join(tmp, f"obs{c}.npy"),
                     "--act", os.path.join(tmp, f"act{c}.npy"), "--out", out, "--batch-rows", str(BATCH),
                     "--lcm-url", target, "--max-in-flight", "2", "--retry-ms", "100", "--deadline-ms", "30000"],
                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True))
            if server_fault:
                # the server holds each request 20 ms, so a client's 20 requests, 2 in flight, take
                # at least 0.2 s: the fault lands mid-run
                time.sleep(0.1)
                if server_fault == "pause":
                    server.send_signal(signal.SIGSTOP)
                    time.sleep(1.0)
                    server.send_signal(signal.SIGCONT)
                else:
                    server.kill()
                    server.wait()
                    time.sleep(0.3)
                    server = start_server()
            sent = retried = rejected = lost = wrong = 0
            for c, proc in enumerate(clients):
                _, err = proc.communicate(timeout=120)
                sent += ROWS // BATCH
                m = re.search(r"(\d+) retries, (\d+) overloaded answers", err)
                if proc.returncode == 0 and m:
                    retried += int(m.group(1))
                    rejected += int(m.group(2))
                    got = np.load(os.path.join(tmp, f"out{c}.npy"))
                    wrong += int(np.sum(np.any(got.view(np.uint64) != expected[c].view(np.uint64), axis=1)))
                else:
                    lost += ROWS // BATCH  # all or nothing: a failed client wrote no file
            relay_text = "-"
            if relay is not None:
                relay.send_signal(signal.SIGTERM)
                stats = relay.communicate(timeout=10)[0]
                d = dict(re.findall(r'"(\w+)": (\d+)', stats))
                relay_text = (f"requests {d.get('requests_dropped', '?')} dropped / {d.get('requests_duplicated', '?')} "
                              f"duplicated / {d.get('requests_reordered', '?')} reordered; replies "
                              f"{d.get('replies_dropped', '?')} / {d.get('replies_duplicated', '?')} / "
                              f"{d.get('replies_reordered', '?')}")
            server.send_signal(signal.SIGTERM)
            server.wait(timeout=10)
            answered = sent - lost
            rows.append(f"| {name} | {a.clients} x {ROWS // BATCH} | {answered} | {retried} | {rejected} | {lost} | "
                        f"{wrong} | {relay_text} |")
            print("    " + rows[-1], flush=True)
    table = "\n".join(["| scenario | requests sent (clients x batches) | answered | retries | rejected (overloaded) "
                       "| lost | rows answered wrongly | injected by the relay |",
                       "|---|---|---|---|---|---|---|---|"] + rows)
    update_doc_block(a.doc, "faults", table)
    print(f"fault_table: wrote the table to {a.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
