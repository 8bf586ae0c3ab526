#!/usr/bin/env python3
"""N Python processes stepping the project's environments and scoring every step through a
running reward_server: each worker steps a vector of environments under a fixed random linear
policy (seeded per worker), replaces the reward with the served support reward
(evb.wrappers.SupportReward over evb.RewardClient: one request of --envs rows per step) and
reports its steps/s and reward statistics; the parent prints each worker's line and the total.

    build/bin/reward_server --model hopper=hopper.evbm &
    PYTHONPATH=build/python /usr/bin/python3 examples/python_rollout_worker.py --model hopper --workers 2
"""
import argparse
import multiprocessing as mp
import time

import numpy as np


def work(args, index, results):
    import evb

    env_seed = args.seed + 1000 * index
    with evb.RewardClient(args.lcm_url, deadline_ms=args.deadline_ms) as client:
        env = evb.wrappers.SupportReward(evb.envs.make_vec(args.env, args.envs, seed=env_seed), client,
                                         model=args.model)
        rng = np.random.default_rng(env_seed)
        obs_dim = env.single_observation_space.shape[0]
        act_dim = env.single_action_space.shape[0]
        low, high = env.single_action_space.low, env.single_action_space.high
        weights = rng.normal(0, 0.3, (obs_dim, act_dim))
        obs, _ = env.reset()
        rewards, true_rewards, episodes = [], [], 0
        start = time.perf_counter()
        for _ in range(args.steps):
            actions = np.clip(np.tanh(obs @ weights) + rng.normal(0, 0.1, (args.envs, act_dim)), low, high)
            obs, reward, terminated, truncated, info = env.step(actions)
            rewards.append(reward)
            true_rewards.append(info["true_reward"])
            episodes += int(np.sum(terminated | truncated))
        seconds = time.perf_counter() - start
    rewards, true_rewards = np.concatenate(rewards), np.concatenate(true_rewards)
    results.put((index, rewards.size, seconds, float(rewards.mean()), float(np.percentile(rewards, 10)),
                 float(np.percentile(rewards, 90)), float(true_rewards.mean()), episodes))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", required=True, help="the served model's name")
    p.add_argument("--env", default="Hopper", help="Hopper, Walker2d or HalfCheetah")
    p.add_argument("--workers", type=int, default=2, help="worker processes")
    p.add_argument("--envs", type=int, default=8, help="environments per worker (rows per request)")
    p.add_argument("--steps", type=int, default=500, help="vector steps per worker")
    p.add_argument("--lcm-url", default=None, help="the server's --lcm-url (default: the project's)")
    p.add_argument("--deadline-ms", type=int, default=10000)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()

    results = mp.Queue()
    workers = [mp.Process(target=work, args=(args, k, results)) for k in range(args.workers)]
    start = time.perf_counter()
    for w in workers:
        w.start()
    total = 0
    lines = []
    for _ in workers:
        index, steps, seconds, mean, q10, q90, true_mean, episodes = results.get()
        total += steps
        lines.append((index, f"worker {index}: {steps} env steps in {seconds:.2f} s ({steps / seconds:.0f} steps/s); "
                             f"support reward mean {mean:.4f} (q10 {q10:.4f}, q90 {q90:.4f}); "
                             f"true reward mean {true_mean:.3f}; {episodes} episodes ended"))
    for w in workers:
        w.join()
    wall = time.perf_counter() - start
    for _, line in sorted(lines):
        print(line)
    print(f"total: {total} env steps scored through the server in {wall:.2f} s ({total / wall:.0f} steps/s, "
          f"{args.workers} workers x {args.envs} environments)")
    return 0 if all(w.exitcode == 0 for w in workers) else 1


if __name__ == "__main__":
    raise SystemExit(main())
