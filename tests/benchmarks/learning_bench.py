"""The learning environment's speed goals (docs/performance.md goals 14 and 15, docs/learning.md).

1. Throughput: swarmfield.VectorEnv(64, 256 ideal robots), observations and rewards included, stepped
   from Python with fixed actions: agent-steps per second (goal >= 2,000,000 on the 2-core machine).
2. Python overhead: ParallelEnv.step_arrays against the same periods run in C++ (the environment's own
   loop, _step_repeat, with the same actions) (goal <= 20%).

A and B alternate in this process, round by round, and the median and best rounds are reported with the
load average, and, beside the wall clock, the process's CPU time (what an idle machine would need).
Usage: learning_bench.py [--quick] [--grid NXxNY]   (SWARM_THREADS sets the pool, as everywhere)"""
import argparse
import os
import statistics
import time

import numpy as np

import swarmfield as sf
from swarmfield.env import ParallelEnv

parser = argparse.ArgumentParser()
parser.add_argument("--quick", action="store_true")
parser.add_argument("--grid", default="64x64")
parser.add_argument("--simulations", type=int, default=64)
parser.add_argument("--robots", type=int, default=256)
args = parser.parse_args()
rounds, steps = (3, 10) if args.quick else (7, 40)
M, N = args.simulations, args.robots
config = dict(robots=N, plant="ideal", grid=args.grid)


def load():
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - wall, time.process_time() - cpu


def summary(values):
    return f"median {statistics.median(values):,.0f} (best {max(values):,.0f})"


print(f"  learning environment: {M} x {N} ideal robots, grid {args.grid}, obs-patch 5, obs-neighbours 6, "
      f"reward hellinger; {os.cpu_count()} cores, SWARM_THREADS={os.environ.get('SWARM_THREADS', 'all')}, "
      f"load {load()}")
batch = sf.VectorEnv(M, **config)
batch.reset(seed=1)
actions = np.random.default_rng(0).uniform(-0.1, 0.1, (M, N, 2))
batch.step(actions)


def python_batch():
    for _ in range(steps):
        batch.step(actions)


python_rate, cpp_rate, python_cpu_rate = [], [], []
for _ in range(rounds):
    wall, cpu = timed(python_batch)
    python_rate.append(M * N * steps / wall)
    python_cpu_rate.append(M * N * steps / cpu * (os.cpu_count() or 1))
    wall, _ = timed(lambda: batch._vec._step_repeat(actions, steps))
    cpp_rate.append(M * N * steps / wall)
print(f"  14. VectorEnv.step from Python: {summary(python_rate)} agent-steps/s (goal >= 2,000,000); "
      f"the same periods in C++ {summary(cpp_rate)}; from CPU time on {os.cpu_count()} idle cores "
      f"{summary(python_cpu_rate)}")

env = ParallelEnv(episode_periods=10 ** 8, **config)
env.reset(seed=1)
single = actions[0].copy()
env.step_arrays(single)


def python_single():
    for _ in range(steps * 5):
        env.step_arrays(single)


overhead, python_us, cpp_us = [], [], []
for _ in range(rounds):
    py, _ = timed(python_single)
    cpp, _ = timed(lambda: env._env._step_repeat(single, steps * 5))
    overhead.append(py / cpp - 1.0)
    python_us.append(py / (steps * 5) * 1e6)
    cpp_us.append(cpp / (steps * 5) * 1e6)
print(f"  15. step_arrays overhead over the same periods in C++ (N = {N}): median {100 * statistics.median(overhead):+.1f}% "
      f"(rounds {min(overhead) * 100:+.1f}% to {max(overhead) * 100:+.1f}%; goal <= 20%); "
      f"{statistics.median(python_us):.0f} vs {statistics.median(cpp_us):.0f} us per step; load {load()}")
