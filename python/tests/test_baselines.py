"""The baseline laws from Python (issue 24): each runs by name, and the assignment's cost is the exact
discrete optimal transport, checked against POT's ot.emd2 (an independent network simplex)."""
import json

import numpy as np
import ot
import pytest

import swarmfield as sf


@pytest.mark.parametrize("layout", ["uniform", "corner", "clustered"])
def test_the_assignment_cost_is_pots_exact_optimal_transport(layout):
    rng = np.random.default_rng(7)
    n = 300
    goals = rng.uniform(0.0, 1.0, (n, 2))
    if layout == "uniform":
        robots = rng.uniform(0.0, 1.0, (n, 2))
    elif layout == "corner":
        robots = rng.uniform(0.0, 0.2, (n, 2))
    else:
        robots = np.concatenate([rng.normal(c, 0.03, (n // 3, 2)) for c in ((0.2, 0.7), (0.8, 0.8), (0.5, 0.2))])
        robots = np.clip(robots, 0.0, 1.0)
    assignment, cost, gap = sf.optimal_assignment(robots, goals)
    assert sorted(assignment.tolist()) == list(range(n)), "a permutation"
    assert cost == pytest.approx(((robots - goals[assignment]) ** 2).sum(), rel=1e-12)
    uniform = np.full(n, 1.0 / n)
    reference = n * ot.emd2(uniform, uniform, ot.dist(robots, goals), numItermax=10_000_000)
    assert gap < 1e-8
    assert abs(cost - reference) <= gap + 1e-9 * reference, (cost, reference)


def test_a_goal_count_that_does_not_match_is_refused():
    with pytest.raises(ValueError, match="5 robots and 4 goal points"):
        sf.optimal_assignment(np.zeros((5, 2)) + 0.5, np.zeros((4, 2)) + 0.5)
    with pytest.raises(ValueError, match="N x 2"):
        sf.optimal_assignment(np.zeros((5, 3)), np.zeros((5, 3)))


@pytest.mark.parametrize("law,estimator", [("markov", "kde"), ("psg-imc", "kde"), ("assignment", "kde"),
                                           ("field-diffusion", "kde"), ("feedback", "density-filter")])
def test_every_baseline_runs_by_name(tmp_path, law, estimator):
    out = tmp_path / law
    config = sf.Config(robots=200, duration=1.0, plant="ideal", controller=law, estimator=estimator, quiet=True)
    sf.run(config, out=str(out))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["evaluation"]["hellinger_final"] < summary["evaluation"]["hellinger_initial"] + 0.05
    assert summary["effort"]["path_length_mean_m"] > 0.0
