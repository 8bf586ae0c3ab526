#!/usr/bin/python3
"""scripts/traffic_model.py's message sizes against lcm-gen's own encoder: the wire types are
generated as Python (lcm-gen -p) into a temporary directory, messages of the model's shapes are
encoded, and their lengths must equal the model's payload sizes; the framing arithmetic is
checked on a message that needs fragments. Skips (exit 77) without lcm-gen.

    tests/scripts/traffic_model_test.py SOURCE_DIR
"""
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import types


def fail(msg):
    print(f"traffic_model_test: FAILED: {msg}")
    sys.exit(1)


def main():
    root = sys.argv[1]
    if shutil.which("lcm-gen") is None:
        print("traffic_model_test: skipped: no lcm-gen")
        return 77
    spec = importlib.util.spec_from_file_location("traffic_model", os.path.join(root, "scripts", "traffic_model.py"))
    model = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(model)
    with tempfile.TemporaryDirectory() as work:
        subprocess.run(["lcm-gen", "-p", "--ppath", work, os.path.join(root, "lcmtypes", "reward_request.lcm"),
                        os.path.join(root, "lcmtypes", "reward_reply.lcm")], check=True, stdout=subprocess.DEVNULL)
        sys.modules.setdefault("lcm", types.ModuleType("lcm"))  # the generated code imports it, encoding needs none
        sys.path.insert(0, work)
        from evblcm.reward_reply import reward_reply
        from evblcm.reward_request import reward_request
        for env, (obs_dim, act_dim) in model.ENVS.items():
            for rows in (1, 1000, 4096):
                r = reward_request()
                r.client_id, r.model, r.group = "x" * model.CLIENT_ID, "y" * model.MODEL, ""
                r.reply_group = "2" * model.REPLY_GROUP
                r.rows, r.obs_dim, r.act_dim = rows, obs_dim, act_dim
                r.obs, r.act = [0.5] * (rows * obs_dim), [0.25] * (rows * act_dim)
                r.obs_len, r.act_len = len(r.obs), len(r.act)
                if len(r.encode()) != model.request_payload(rows, obs_dim, act_dim):
                    fail(f"{env} request of {rows} rows: lcm-gen encodes {len(r.encode())} bytes, the model says "
                         f"{model.request_payload(rows, obs_dim, act_dim)}")
                # the same rows in float32 (--float32-rows): the float64 arrays empty
                r.obs_f32, r.act_f32, r.obs, r.act = r.obs, r.act, [], []
                r.obs_f32_len, r.act_f32_len, r.obs_len, r.act_len = len(r.obs_f32), len(r.act_f32), 0, 0
                if len(r.encode()) != model.request_payload(rows, obs_dim, act_dim, value_bytes=4):
                    fail(f"{env} float32 request of {rows} rows: lcm-gen encodes {len(r.encode())} bytes, the "
                         f"model says {model.request_payload(rows, obs_dim, act_dim, value_bytes=4)}")
                p = reward_reply()
                p.client_id, p.error, p.rows = "x" * model.CLIENT_ID, "", rows
                p.omega, p.reward = [1.0] * rows, [0.5] * rows
                if len(p.encode()) != model.reply_payload(rows):
                    fail(f"reply of {rows} rows: lcm-gen encodes {len(p.encode())} bytes, the model says "
                         f"{model.reply_payload(rows)}")
    # framing: a small message is one datagram with the 8-byte header; a large one is cut into
    # fragments of 65487 payload bytes (channel + NUL + message), each behind 20 bytes
    if model.datagrams(100, 18) != [8 + 18 + 1 + 100]:
        fail(f"a small message's datagram: {model.datagrams(100, 18)}")
    big = model.datagrams(200000, 18)
    if len(big) != 4 or sum(d - 20 for d in big) != 200000 + 18 + 1 or max(big) != 20 + 65487:
        fail(f"a 200000-byte message's fragments: {big}")
    print("traffic_model_test: sizes equal lcm-gen's encoding for every environment and size; framing as LCM's")
    return 0


if __name__ == "__main__":
    sys.exit(main())
