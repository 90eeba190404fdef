"""Learning a swarm controller with NumPy only (docs/learning.md).

A linear policy over each robot's observation patch is trained by the cross-entropy method on ideal
robots, with swarmfield.VectorEnv running one simulation per candidate; then the learned policy is
compared with the paper's law and with no control, and tested unchanged on box2d and diff-drive robots.

The policy: with H and S the k x k patches of p_hat and p_star around the robot (density times arena
area) and D = (H - S) / (H_centre + 0.1), the velocity target is
    u_x = sum_ij theta_ij D_ij,   u_y = sum_ij theta_ji D_ij      (m/s, limited to max-speed),
one k x k filter theta shared by both axes (u_y reads the transposed filter), k^2 = 25 parameters.
The paper's law is of this form with theta a central difference: v ~ -alpha grad(p_hat - p_star) / p_hat.

    python3 examples/python/learn.py            # a few minutes on 2 cores: out/learn/
    python3 examples/python/learn.py --quick    # seconds (ctest)

Writes learning_curve.png, error.png, plants.png (with .svg), results.json and policy.npy.
"""
import argparse
import json
import pathlib
import time

import numpy as np

import swarmfield as sf
from swarmfield.env import ParallelEnv, derived_seed

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("--quick", action="store_true", help="a tiny run (the ctest smoke test)")
parser.add_argument("--out", default="out/learn", help="output directory")
parser.add_argument("--seed", type=int, default=1, help="batch seed of the training")
args = parser.parse_args()

if args.quick:
    ROBOTS, BATCH, ELITE, GENERATIONS, TRAIN_PERIODS, TEST_PERIODS, TEST_SEEDS = 64, 8, 2, 2, 10, 10, [101]
else:
    ROBOTS, BATCH, ELITE, GENERATIONS, TRAIN_PERIODS, TEST_PERIODS, TEST_SEEDS = 256, 32, 8, 25, 150, 250, [101, 102, 103]
K = 5          # patch side
BINS = 8       # the Hellinger metric's bins per axis (reward-bins)
PLANTS = ["ideal", "box2d", "diff-drive"]
BASE = dict(robots=ROBOTS, obs_patch=K, obs_neighbours=0, reward_metric="hellinger", reward_bins=BINS)
out = pathlib.Path(args.out)
out.mkdir(parents=True, exist_ok=True)


def policy(observations, theta, layout):
    """observations (..., N, D) float32, theta (..., K, K) -> velocity targets (..., N, 2)."""
    hat0, size = layout["patch_hat"]
    star0 = layout["patch_star"][0]
    hat = observations[..., hat0:hat0 + size].reshape(observations.shape[:-1] + (K, K))
    star = observations[..., star0:star0 + size].reshape(observations.shape[:-1] + (K, K))
    d = (hat - star) / (hat[..., K // 2, K // 2, None, None] + 0.1)
    ux = np.einsum("...nij,...ij->...n", d, theta)
    uy = np.einsum("...nij,...ji->...n", d, theta)
    return np.stack([ux, uy], axis=-1)


# --- 1. training: the cross-entropy method, one simulation per candidate --------------------------
batch = sf.VectorEnv(BATCH, plant="ideal", episode_periods=TRAIN_PERIODS, **BASE)
layout = batch.observation_layout
rng = np.random.default_rng(args.seed)
mean, std = np.zeros((K, K)), np.full((K, K), 0.5)
observations, infos = batch.reset(seed=args.seed)
curve = []  # per generation: the candidates' returns
started = time.perf_counter()
for generation in range(GENERATIONS):
    theta = mean + std * rng.standard_normal((BATCH, K, K))
    returns = np.zeros(BATCH)
    for _ in range(TRAIN_PERIODS):  # one episode each; the batch restarts them with the next seeds
        observations, rewards, terminated, truncated, infos = batch.step(policy(observations, theta, layout))
        returns += rewards.mean(axis=1)
    elite = theta[np.argsort(returns)[-ELITE:]]
    mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.02
    curve.append(returns.copy())
    print(f"generation {generation:2d}: return mean {returns.mean():.3f}, best {returns.max():.3f} "
          f"({time.perf_counter() - started:.0f} s)", flush=True)
training_s = time.perf_counter() - started
np.save(out / "policy.npy", mean)


# --- 2. evaluation: the learned policy, the paper's law and no control, on each plant --------------
def hellinger(positions, p_star):
    """The environment's metric in NumPy: the robots' BINS x BINS histogram against p_star's bin masses."""
    ny, nx = p_star.shape
    h, _, _ = np.histogram2d(positions[:, 1], positions[:, 0], bins=BINS, range=[[0, 1], [0, 1]])
    masses = p_star.reshape(BINS, ny // BINS, BINS, nx // BINS).sum(axis=(1, 3))
    return float(np.sqrt(0.5 * ((np.sqrt(h / h.sum()) - np.sqrt(masses / masses.sum())) ** 2).sum()))


warnings = {}


def run_policy(plant, seed):
    env = ParallelEnv(plant=plant, episode_periods=TEST_PERIODS, **BASE)
    observations, _ = env.reset(seed=seed)
    warnings[plant] = env.warnings  # e.g. a plant that caps max-speed
    obs = np.stack([observations[a] for a in env.possible_agents])
    errors = [env.metric]
    while env.agents:
        obs, _, _, _ = env.step_arrays(policy(obs, mean, layout))
        errors.append(env.metric)
    return errors, env.metrics()["l2_error"]


def run_law(plant, seed, law):
    """A built-in law on the same robots (the simulation seed of the environment's episode 0)."""
    sim = sf.Simulation(robots=ROBOTS, plant=plant, controller=law, seed=derived_seed(seed, 0, 0))
    errors = [hellinger(sim.positions, sim.p_star)]
    for _ in range(TEST_PERIODS):
        sim.advance(1)
        errors.append(hellinger(sim.positions, sim.p_star))
    return errors, sim.metrics()["l2_error"]


results = {}
for plant in PLANTS:
    for name, run in [("policy", run_policy), ("feedback", lambda p, s: run_law(p, s, "feedback")),
                      ("none", lambda p, s: run_law(p, s, "none"))]:
        if plant != "ideal" and name == "none":
            continue  # without control the plant hardly matters
        curves, l2 = zip(*(run(plant, seed) for seed in TEST_SEEDS))
        results[(plant, name)] = dict(curve=np.mean(curves, axis=0), final=float(np.mean([c[-1] for c in curves])),
                                      l2=float(np.mean(l2)))
    if plant == "ideal":  # the NumPy metric is the environment's: both start from the same robots
        assert abs(results[(plant, "policy")]["curve"][0] - results[(plant, "feedback")]["curve"][0]) < 1e-9

dt = sf.Config().get("dt")
t = np.arange(TEST_PERIODS + 1) * dt
generations = np.arange(GENERATIONS)
returns = np.array(curve)
sf.write_line_plot(out / "learning_curve.png", [
    dict(label="mean (band: worst to best)", x=generations, y=returns.mean(axis=1),
         y_low=returns.min(axis=1), y_high=returns.max(axis=1)),
    dict(label="best", x=generations, y=returns.max(axis=1))],
    title=f"cross-entropy method: {BATCH} candidates a generation, each one ideal simulation of {ROBOTS} robots",
    x_label="generation", y_label="return = 1 - H(end) / H(start)", log_y=False)
sf.write_line_plot(out / "error.png", [
    dict(label=label, x=t, y=results[("ideal", name)]["curve"])
    for name, label in [("policy", "learned policy"), ("feedback", "the paper's law"), ("none", "no control")]],
    title=f"ideal robots, mean of {len(TEST_SEEDS)} test episodes", x_label="time (s)",
    y_label=f"Hellinger distance, {BINS}x{BINS} bins", log_y=True)
sf.write_line_plot(out / "plants.png", [
    dict(label=f"{'policy' if name == 'policy' else 'paper'}, {plant}", x=t, y=results[(plant, name)]["curve"])
    for plant in PLANTS for name in ("policy", "feedback")],
    title="trained on ideal robots, tested unchanged", x_label="time (s)",
    y_label=f"Hellinger distance, {BINS}x{BINS} bins", log_y=True)

ideal = results[("ideal", "policy")]["final"]
print(f"\ntraining: {GENERATIONS} generations in {training_s:.0f} s; final Hellinger after {TEST_PERIODS * dt:g} s "
      f"(mean of {len(TEST_SEEDS)} seeds; start {results[('ideal', 'policy')]['curve'][0]:.3f}):")
print(f"{'plant':>11}  {'policy':>7}  {'paper':>7}  {'none':>7}  {'policy gap':>10}  {'policy l2':>9}  {'paper l2':>8}")
for plant in PLANTS:
    p, f = results[(plant, "policy")], results[(plant, "feedback")]
    none = results.get((plant, "none"))
    print(f"{plant:>11}  {p['final']:7.3f}  {f['final']:7.3f}  {none['final'] if none else float('nan'):7.3f}  "
          f"{p['final'] - ideal:+10.3f}  {p['l2']:9.3f}  {f['l2']:8.3f}")
for plant, texts in warnings.items():
    for text in texts:
        print(f"warning ({plant}): {text}")
summary = dict(warnings=warnings, robots=ROBOTS, batch=BATCH, generations=GENERATIONS, train_periods=TRAIN_PERIODS,
               test_periods=TEST_PERIODS, test_seeds=TEST_SEEDS, training_s=training_s,
               returns_mean=returns.mean(axis=1).tolist(), returns_best=returns.max(axis=1).tolist(),
               policy=mean.tolist(),
               final={f"{plant} {name}": dict(hellinger=r["final"], l2=r["l2"]) for (plant, name), r in results.items()})
(out / "results.json").write_text(json.dumps(summary, indent=1))
print(f"wrote {out}/learning_curve.png, error.png, plants.png, results.json, policy.npy")
