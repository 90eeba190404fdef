"""The paper's experiment (Fig. 2): 1,024 robots transported to the target; the L2 error from sim.metrics()."""
import sys

import swarmfield as sf

quick = "--quick" in sys.argv  # CI runs a short version
sim = sf.Simulation(robots=256 if quick else 1024, seed=1)
times, errors = [], []
while sim.time < (1.0 if quick else 30.0) - 1e-9:
    sim.advance(5)  # 5 control periods = 0.1 s
    times.append(sim.time)
    errors.append(sim.metrics()["l2_error"])
print(f"L2 error {errors[0]:.3f} at t = {times[0]:.1f} s -> {errors[-1]:.3f} at t = {times[-1]:.1f} s")

try:  # the error curve, when matplotlib is there (it is not a dependency of swarmfield)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.semilogy(times, errors)
    plt.xlabel("t [s]")
    plt.ylabel("||p_hat - p_star||_2")
    plt.savefig("paper_error.png")
    print("wrote paper_error.png")
except ImportError:
    pass
