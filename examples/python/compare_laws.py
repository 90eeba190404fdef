"""A custom NumPy control law against the paper's law, over several seeds: the final L2 error of each.

The custom law ignores diffusion compensation and drives every robot straight up the target's density
gradient, scaled by the local density deficit; it is an example of what a researcher would try."""
import sys

import numpy as np

import swarmfield as sf

quick = "--quick" in sys.argv
robots, periods, seeds = (200, 25, [1, 2]) if quick else (1024, 1000, [1, 2, 3, 4, 5])


def deficit_law(gain_m2_per_s=0.02):
    def law(positions, p_hat, p_star, grid):
        gy, gx = np.gradient(np.log(p_star + 0.05), grid["dy_m"], grid["dx_m"])
        deficit = np.clip(p_star - p_hat, 0.0, None) / np.maximum(p_hat, 1e-3)
        ix = np.clip((positions[:, 0] / grid["dx_m"]).astype(int), 0, grid["nx"] - 1)
        iy = np.clip((positions[:, 1] / grid["dy_m"]).astype(int), 0, grid["ny"] - 1)
        scale = gain_m2_per_s * (1.0 + deficit[iy, ix])
        return np.stack([scale * gx[iy, ix], scale * gy[iy, ix]], axis=1)
    return law


print(f"{'seed':>4}  {'paper':>8}  {'deficit':>8}")
for seed in seeds:
    final = {}
    for name, law in [("paper", "feedback"), ("deficit", deficit_law())]:
        sim = sf.Simulation(robots=robots, seed=seed, plant="ideal")
        sim.set_controller(law)
        sim.advance(periods)
        final[name] = sim.metrics()["l2_error"]
    print(f"{seed:>4}  {final['paper']:8.3f}  {final['deficit']:8.3f}")
