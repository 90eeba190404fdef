"""The cost of a Python controller beyond the NumPy work inside it (docs/performance.md).

At N robots (plant ideal), the time booked to the law's stage per period with a Python law that
returns a prepared array (its body does no work) minus the same stage with the built-in 'none' law
(which writes zeros): what the call itself costs -- taking the GIL, four views and the grid, the call,
the shape and finiteness checks and the copy into the targets. Both run in this process, alternating,
and the median over repeats is reported. Usage: python_controller_bench.py [N] [periods] [repeats]"""
import statistics
import sys
import time

import numpy as np

import swarmfield as sf

robots = int(sys.argv[1]) if len(sys.argv) > 1 else 1024
periods = int(sys.argv[2]) if len(sys.argv) > 2 else 200
repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 7


def stage_us_per_period(law):
    sim = sf.Simulation(robots=robots, plant="ideal", duration=1e6, seed=1)
    sim.set_controller(law)
    sim.advance(5)  # warm
    before = sim.profile()["sampling"]
    sim.advance(periods)
    return (sim.profile()["sampling"] - before) / periods * 1e6


prepared = np.zeros((robots, 2))
body_s = []


def python_law(positions, p_hat, p_star, grid):
    return prepared


python_us, builtin_us = [], []
for _ in range(repeats):
    builtin_us.append(stage_us_per_period("none"))
    python_us.append(stage_us_per_period(python_law))
# The call from Python's side, for comparison: the same law called directly.
views = sf.Simulation(robots=robots, plant="ideal")
args = (views.positions, views.p_hat, views.p_star, views.grid)
t0 = time.perf_counter()
for _ in range(10000):
    python_law(*args)
direct_us = (time.perf_counter() - t0) / 10000 * 1e6
py, bi = statistics.median(python_us), statistics.median(builtin_us)
print(f"python controller at N={robots}: law stage {py:.1f} us/period vs built-in 'none' {bi:.1f} us/period: "
      f"overhead {py - bi:.1f} us/period (goal <= 50; a bare Python call of the law costs {direct_us:.2f} us)")
