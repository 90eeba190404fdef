"""Analysis of a run's files: swarmfield.run writes what the transport executable writes. fields/*.npy
are (time, ny, nx) arrays, row 0 = smallest y, described by fields/grid.json; trajectory.csv has one row
per robot per sample."""
import csv
import json
import pathlib
import sys

import numpy as np

import swarmfield as sf

quick = "--quick" in sys.argv
out = pathlib.Path("out/python_analysis")
summary = sf.run(robots=256 if quick else 1024, duration=1.0 if quick else 30.0, trajectory=True,
                 fields=True, out=out)
print(f"L2 error {summary['l2_error_initial']:.3f} -> {summary['l2_error_final']:.3f}")

grid = json.loads((out / "fields" / "grid.json").read_text())
p_hat = np.load(out / "fields" / "p_hat.npy")  # (samples, ny, nx), 1/m^2
mass = p_hat.sum(axis=(1, 2)) * grid["dx_m"] * grid["dy_m"]
print(f"p_hat: {p_hat.shape}, mass per sample in [{mass.min():.4f}, {mass.max():.4f}]")

# The centre of mass of the estimate against the robots' centroid, per sample.
x = grid["x0_m"] + grid["dx_m"] * np.arange(grid["nx"])
y = grid["y0_m"] + grid["dy_m"] * np.arange(grid["ny"])
field_centre = np.stack([(p_hat.sum(axis=1) * x).sum(axis=1), (p_hat.sum(axis=2) * y).sum(axis=1)], axis=1)
field_centre /= p_hat.sum(axis=(1, 2))[:, None]

with open(out / "trajectory.csv") as f:
    rows = list(csv.DictReader(f))
t = np.array([float(r["t"]) for r in rows])
xy = np.array([[float(r["x"]), float(r["y"])] for r in rows])
centroids = np.array([xy[t == s].mean(axis=0) for s in np.unique(t)])
print(f"trajectory.csv: {len(rows)} rows, {len(np.unique(t))} samples")
print(f"largest gap between the estimate's centre and the robots' centroid: "
      f"{np.abs(field_centre - centroids[:len(field_centre)]).max() * 1000:.2f} mm")
