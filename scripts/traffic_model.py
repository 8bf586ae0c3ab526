#!/usr/bin/python3
"""The reward traffic model of docs/scaling.md: bytes per row each way, and what every host's NIC
and sockets receive for a given load, for the layouts the doc compares.

    /usr/bin/python3 scripts/traffic_model.py [--rows-per-request 1000] [--json]

Sizes come from the wire types (lcmtypes/*.lcm) as LCM encodes them: an 8-byte fingerprint,
integers and doubles at their width, a string as an int32 length (its bytes plus a NUL), its
bytes and the NUL; then LCM's UDP framing (a datagram of at most 65499 bytes of channel, NUL and
payload after an 8-byte header; a larger message in fragments of 65487 payload bytes behind a
20-byte header, the channel in the first); then UDP and IPv4 headers per datagram and, on the
wire, Ethernet per 1500-byte frame (a 64 KB datagram leaves as IP fragments). The client id is
a RewardClient's default ("evb-<pid>-<8 hex>", 18 characters), the model "hopper", no group.
Prints Markdown tables (or --json): the bytes per row, then the per-host receive rate in
Mbit/s at given total rows/s for each layout, and the rows/s at which a 1 GbE and a 10 GbE
link saturate.
"""
import argparse
import json
import math

ENVS = {"Hopper": (11, 3), "HalfCheetah": (17, 6), "Walker2d": (17, 6)}  # obs_dim, act_dim
CLIENT_ID = 18  # "evb-12345-0123abcd"
MODEL = len("hopper")
REPLY_GROUP = len("239.255.77.3")  # a worker host's reply group (the layout per host); "" on the shared one
REQUEST_CHANNEL = len("EVB_REWARD_REQUEST")
REPLY_CHANNEL = len("EVB_REWARD_REPLY_") + CLIENT_ID
LCM_SMALL_HEADER, LCM_SMALL_MAX = 8, 65499
LCM_FRAGMENT_HEADER, LCM_FRAGMENT_PAYLOAD = 20, 65487
UDP_IP = 8 + 20
MTU, ETHERNET = 1500, 14 + 4 + 8 + 12  # header, FCS, preamble, inter-frame gap
LINKS = {"1 GbE": 1e9, "10 GbE": 10e9}


def string(n):
    return 4 + n + 1


def request_payload(rows, obs_dim, act_dim, value_bytes=8):
    # reward_request version 5: request_id, client_id, send_utime, deadline_us, model, rows,
    # obs_dim, act_dim, obs_len, obs, act_len, act, priority, group, reply_port, reply_group,
    # obs_f32_len, obs_f32, act_f32_len, act_f32 (the rows in one of the two pairs of arrays)
    return (8 + 8 + string(CLIENT_ID) + 8 + 4 + string(MODEL) + 4 * 3 + 4 + value_bytes * rows * obs_dim
            + 4 + value_bytes * rows * act_dim + 1 + string(0) + 4 + string(REPLY_GROUP) + 4 + 4)


def reply_payload(rows):
    # reward_reply: request_id, client_id, request_send_utime, status, error, server_utime,
    # queue_us, compute_us, rows, omega, reward
    return 8 + 8 + string(CLIENT_ID) + 8 + 1 + string(0) + 8 + 4 + 4 + 4 + 16 * rows


def datagrams(payload, channel):
    """(datagram sizes as UDP payloads) of one LCM message."""
    if channel + 1 + payload <= LCM_SMALL_MAX:
        return [LCM_SMALL_HEADER + channel + 1 + payload]
    body = channel + 1 + payload
    n = math.ceil(body / LCM_FRAGMENT_PAYLOAD)
    return [LCM_FRAGMENT_HEADER + min(LCM_FRAGMENT_PAYLOAD, body - k * LCM_FRAGMENT_PAYLOAD) for k in range(n)]


def wire_bytes(udp_payloads):
    """Bytes on an Ethernet link for these datagrams (IP fragments of a 1500-byte MTU)."""
    total = 0
    for p in udp_payloads:
        ip_payload = p + 8  # UDP header
        frames = math.ceil(ip_payload / (MTU - 20))
        total += ip_payload + frames * (20 + ETHERNET)
    return total


def per_row(env, rows, value_bytes=8):
    obs, act = ENVS[env]
    req = datagrams(request_payload(rows, obs, act, value_bytes), REQUEST_CHANNEL)
    rep = datagrams(reply_payload(rows), REPLY_CHANNEL)
    return {"env": env, "row_values": obs + act, "value_bytes": value_bytes,
            "request_payload_per_row": request_payload(rows, obs, act, value_bytes) / rows,
            "request_wire_per_row": wire_bytes(req) / rows, "request_datagrams": len(req),
            "reply_payload_per_row": reply_payload(rows) / rows,
            "reply_wire_per_row": wire_bytes(rep) / rows, "reply_datagrams": len(rep)}


def host_rates(b, total_rows, worker_hosts, server_hosts):
    """Bits/s each host receives, at the NIC and at its sockets, for each layout.

    shared: one group address for requests and replies, one reply port (before reply ports);
    ports: one group address, a reply port per client (this build's default);
    groups: requests on a group per server shard, replies on a group per worker host (issue 20,
    item 2: not built)."""
    req, rep = b["request_wire_per_row"] * 8 * total_rows, b["reply_wire_per_row"] * 8 * total_rows
    own_rep, own_req = rep / worker_hosts, req / worker_hosts
    shard_req = req / server_hosts
    return {
        # a worker host joins the group for its replies, so its NIC takes everything sent to it
        "shared": {"worker_nic": req + rep, "worker_sockets": rep, "server_nic": req + rep, "server_sockets": req},
        "ports": {"worker_nic": req + rep, "worker_sockets": own_rep, "server_nic": req + rep, "server_sockets": req},
        "groups": {"worker_nic": own_rep, "worker_sockets": own_rep, "server_nic": shard_req,
                   "server_sockets": shard_req},
        "own": {"worker_sends": own_req, "worker_needs": own_rep},
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rows-per-request", type=int, default=1000)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    rows = a.rows_per_request
    sizes = [per_row(env, rows, vb) for env in ENVS for vb in (8, 4)]
    loads = [(3.6e5, 4, 1), (3.6e5, 4, 2), (1.44e6, 16, 4)]
    rates = []
    for total, workers, servers in loads:
        for env in ("Hopper", "Walker2d"):
            b = next(s for s in sizes if s["env"] == env and s["value_bytes"] == 8)
            rates.append(dict(env=env, total_rows=total, worker_hosts=workers, server_hosts=servers,
                              **{k: v for k, v in host_rates(b, total, workers, servers).items()}))
    if a.json:
        print(json.dumps({"rows_per_request": rows, "sizes": sizes, "rates": rates}))
        return 0
    print(f"Bytes per row at {rows} rows per request (wire: with UDP, IP and Ethernet framing):\n")
    print("| environment | values a row | values as | request payload B/row | request wire B/row | "
          "datagrams a request | reply payload B/row | reply wire B/row |")
    print("|---|---|---|---|---|---|---|---|")
    for s in sizes:
        print(f"| {s['env']} | {s['row_values']} | {'float64' if s['value_bytes'] == 8 else 'float32 (`--float32-rows`)'} | "
              f"{s['request_payload_per_row']:.1f} | {s['request_wire_per_row']:.1f} | {s['request_datagrams']} | "
              f"{s['reply_payload_per_row']:.1f} | {s['reply_wire_per_row']:.1f} |")
    print("\nReceived per host, Mbit/s (NIC: every datagram to a group the host joined; sockets: what its "
          "processes read):\n")
    print("| environment | rows/s in all | worker hosts | server hosts | a worker host's own replies | "
          "shared: worker NIC / sockets | ports: worker NIC / sockets | groups: worker NIC | "
          "server NIC: shared, ports / groups |")
    print("|---|---|---|---|---|---|---|---|---|")
    mb = 1e-6
    for r in rates:
        print(f"| {r['env']} | {r['total_rows']:.3g} | {r['worker_hosts']} | {r['server_hosts']} | "
              f"{r['own']['worker_needs'] * mb:.1f} | {r['shared']['worker_nic'] * mb:.0f} / "
              f"{r['shared']['worker_sockets'] * mb:.1f} | {r['ports']['worker_nic'] * mb:.0f} / "
              f"{r['ports']['worker_sockets'] * mb:.1f} | {r['groups']['worker_nic'] * mb:.1f} | "
              f"{r['shared']['server_nic'] * mb:.0f} / {r['groups']['server_nic'] * mb:.0f} |")
    print("\nRows/s in all at which a worker host's NIC saturates (the one-group layouts: it receives "
          "every request and reply; the per-host groups layout: only its own replies, so the bound grows "
          "with the worker hosts):\n")
    print("| environment | link | one group (shared, ports) | groups, per worker host's own rows/s |")
    print("|---|---|---|---|")
    for env in ENVS:
        b = next(s for s in sizes if s["env"] == env and s["value_bytes"] == 8)
        for link, bits in LINKS.items():
            one = bits / (8 * (b["request_wire_per_row"] + b["reply_wire_per_row"]))
            own = bits / (8 * b["reply_wire_per_row"])
            print(f"| {env} | {link} | {one:.3g} | {own:.3g} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
