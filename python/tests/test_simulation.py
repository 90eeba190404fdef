"""swarmfield from Python: the same numbers as the executables, views without copies, a law in
NumPy, and clear errors for bad input."""
import json
import os
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import swarmfield as sf


def small(**params):
    base = dict(robots=256, duration=1.0, seed=7)
    base.update(params)
    return sf.Config(base)


@pytest.mark.parametrize("plant", ["box2d", "ideal"])
def test_the_same_seed_gives_the_executables_positions_bit_for_bit(plant, bin_dir, tmp_path):
    out = tmp_path / "exe"
    subprocess.run([str(bin_dir / "transport"), "--robots", "256", "--duration", "1", "--seed", "7", "--plant", plant,
                    "--quiet", "--out", str(out)], check=True)
    expected = json.load(open(out / "summary.json"))["final_positions_hash"]
    sim = sf.Simulation(small(plant=plant))
    sim.advance(50)
    assert sim.time == pytest.approx(1.0)
    assert sim.positions_hash() == expected
    assert sf.positions_hash(np.array(sim.positions)) == expected
    summary = sf.run(small(plant=plant), out=tmp_path / "py")
    assert summary["final_positions_hash"] == expected
    assert (tmp_path / "py" / "metrics.csv").read_text() == (out / "metrics.csv").read_text()


def test_views_share_memory_keep_their_address_and_are_read_only():
    sim = sf.Simulation(small(plant="box2d"))
    views = {name: getattr(sim, name) for name in ("positions", "velocities", "velocity_targets", "p_hat", "p_star", "vx", "vy")}
    addresses = {name: v.__array_interface__["data"][0] for name, v in views.items()}
    before = np.array(views["positions"])
    sim.advance(5)
    for name, v in views.items():
        assert getattr(sim, name).__array_interface__["data"][0] == addresses[name], name
        assert not v.flags.writeable, name
        assert np.shares_memory(v, getattr(sim, name)), name
    assert not np.array_equal(before, views["positions"]), "the old view shows the new state: no copy"
    with pytest.raises(ValueError):
        views["positions"][0, 0] = 1.0
    assert views["positions"].shape == (256, 2)
    assert views["p_hat"].shape == (64, 64)
    grid = sim.grid
    assert (grid["nx"], grid["ny"]) == (64, 64)
    assert grid["x_m"][0] == pytest.approx(0.5 / 64)
    assert sim.headings is None
    # A reset builds the run afresh: new views show it, and the old ones still show the state at the
    # reset (they keep its memory alive), never freed memory.
    at_reset = np.array(views["positions"])
    sim.reset()
    assert np.array_equal(views["positions"], at_reset)
    assert not np.array_equal(sim.positions, at_reset) and sim.steps == 0


def paper_law(config):
    """The paper's law in NumPy: np.gradient's central and second-order one-sided differences are the
    library's, sampled bilinearly as the library samples."""
    alpha, sigma = config.get("alpha"), config.get("sigma")

    def law(positions, p_hat, p_star, grid):
        dx, dy = grid["dx_m"], grid["dy_m"]
        gy_hat, gx_hat = np.gradient(p_hat, dy, dx, edge_order=2)
        gy_star, gx_star = np.gradient(p_star, dy, dx, edge_order=2)
        vx = -((alpha - sigma) * gx_hat - alpha * gx_star) / p_hat
        vy = -((alpha - sigma) * gy_hat - alpha * gy_star) / p_hat
        nx, ny = grid["nx"], grid["ny"]
        u = np.clip(positions[:, 0] / dx - 0.5, 0, nx - 1)
        w = np.clip(positions[:, 1] / dy - 0.5, 0, ny - 1)
        ix = np.minimum(u.astype(int), nx - 2)
        iy = np.minimum(w.astype(int), ny - 2)
        tx, ty = u - ix, w - iy

        def bilinear(f):
            lower = (1 - tx) * f[iy, ix] + tx * f[iy, ix + 1]
            upper = (1 - tx) * f[iy + 1, ix] + tx * f[iy + 1, ix + 1]
            return (1 - ty) * lower + ty * upper

        return np.stack([bilinear(vx), bilinear(vy)], axis=1)

    return law


def test_a_law_written_in_numpy_reproduces_the_builtin_trajectory():
    config = small(plant="ideal", robots=500)
    builtin = sf.Simulation(config)
    python = sf.Simulation(config)
    python.set_controller(paper_law(config))
    for _ in range(50):
        builtin.advance()
        python.advance()
    # The same arithmetic in another order (NumPy's gradient and broadcasting): differences of a few
    # ulps in the targets, carried by the positions; the noise is the same stream.
    assert np.abs(python.positions - builtin.positions).max() < 1e-9
    assert python.metrics()["l2_error"] == pytest.approx(builtin.metrics()["l2_error"], rel=1e-9)


def test_the_speed_limit_and_the_plant_apply_to_a_python_law():
    sim = sf.Simulation(small(plant="ideal", **{"max-speed": 0.1}))
    sim.set_controller(lambda pos, *rest: np.full((len(pos), 2), 5.0))
    assert np.allclose(np.hypot(*sim.velocity_targets.T), 0.1)
    assert sim.metrics()["limited_fraction"] == 1.0
    sim.set_controller("none")
    assert np.abs(sim.velocity_targets).max() == 0.0


@pytest.mark.parametrize("value, text", [
    ({"robots": 0}, "robots"), ({"alpha": -1.0}, "> 0"), ({"grid": "1x1"}, "[2, 4096]"),
    ({"plant": "bullet"}, "box2d"), ({"alpah": 0.1}, "did you mean 'alpha'"), ({"comm-loss": 1.0}, "comm-loss"),
    ({"bandwidth": float("nan")}, "bandwidth"), ({"seed": "x"}, "seed"), ({"max-speed": "fast"}, "max-speed"),
])
def test_every_bad_value_raises_value_error_with_the_command_lines_message(value, text):
    with pytest.raises(ValueError, match=None) as error:
        sf.Config(value)
    assert text in str(error.value)


def test_a_bad_controller_stops_the_run_naming_the_period():
    sim = sf.Simulation(small(plant="ideal"))
    sim.advance(3)
    with pytest.raises(sf.ControllerError, match="shape \\(3, 2\\).*period 3"):
        sim.set_controller(lambda pos, *rest: np.zeros((3, 2)))
    calls = []

    def nan_at_the_third(pos, *rest):
        calls.append(1)
        v = np.zeros((len(pos), 2))
        if len(calls) == 3:
            v[5, 1] = np.nan
        return v

    sim.set_controller(nan_at_the_third)
    with pytest.raises(sf.ControllerError, match="non-finite target for robot 5 at period 5"):
        sim.advance(10)

    def raising(pos, *rest):
        raise ZeroDivisionError("my law failed")

    with pytest.raises(sf.ControllerError, match="raised at period .*ZeroDivisionError: my law failed"):
        sim.set_controller(raising)
    sim.set_controller(None)  # the configured law again: the simulation is still usable
    sim.advance(2)
    assert sim.steps == 7


def test_an_unwritable_output_directory_is_a_value_error(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    with pytest.raises(ValueError, match="output directory"):
        sf.run(small(), out=blocker / "out")  # a path under a regular file: refused even for root


def test_set_target_is_checked_and_normalised():
    sim = sf.Simulation(small(plant="ideal"))
    shape = np.zeros((64, 64))
    shape[40:50, 10:20] = 2.0
    sim.set_target(shape)
    cell = sim.grid["dx_m"] * sim.grid["dy_m"]
    assert np.sum(sim.p_star) * cell == pytest.approx(1.0)
    assert sim.p_star[45, 15] > 10 * sim.p_star[5, 50]
    for bad, text in [(np.zeros((3, 3)), "64 x 64"), (np.full((64, 64), np.nan), "not finite"),
                      (-np.ones((64, 64)), "negative"), (np.zeros((64, 64)), "no mass"), (np.zeros(5), "2-D")]:
        with pytest.raises(ValueError, match=text):
            sim.set_target(bad)
    sim.advance(2)  # the array target stays
    assert sim.p_star[45, 15] > 10 * sim.p_star[5, 50]


def test_a_frozen_robot_stops_and_reset_starts_again():
    sim = sf.Simulation(small(plant="ideal"))
    sim.freeze_robot(3)
    at = np.array(sim.positions[3])
    sim.advance(10)
    assert np.array_equal(sim.positions[3], at)
    with pytest.raises(ValueError, match="allowed 0 to 255"):
        sim.freeze_robot(256)
    first = np.array(sim.positions)
    sim.reset()
    assert sim.steps == 0
    sim.reset(seed=8)
    sim.advance(10)
    assert not np.array_equal(first, sim.positions)


def test_reset_keeps_the_python_law():
    law = lambda pos, *rest: np.full((len(pos), 2), 0.01)
    sim = sf.Simulation(small(plant="ideal", sigma=1e-9))
    sim.set_controller(law)
    sim.reset(seed=3)
    assert np.allclose(sim.velocity_targets, 0.01)
    sim.advance(1)
    assert np.allclose(sim.velocity_targets, 0.01)


def test_render_returns_an_rgb_image_with_the_swarm_drawn():
    sim = sf.Simulation(small(plant="ideal"))
    image = sim.render(layout="swarm,density", size=(640, 320))
    assert image.shape == (320, 640, 3) and image.dtype == np.uint8
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 20, "something is drawn"
    assert (image[:, 320:] != image[0, 0]).any(), "the density panel is drawn"


def test_advance_releases_the_gil_and_ctrl_c_stops_within_a_period():
    sim = sf.Simulation(small(plant="box2d", robots=1000, duration=1000.0))
    ticks = []
    stop = threading.Event()
    worker = threading.Thread(target=lambda: [ticks.append(1) or time.sleep(0.001) for _ in iter(stop.is_set, True)])
    worker.start()
    threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        sim.advance(100000)
    elapsed = time.monotonic() - started
    stop.set()
    worker.join()
    assert elapsed < 1.5, elapsed  # 0.5 s, then at most one period
    assert len(ticks) > 50, "another thread ran while advance did: the GIL was released"
    steps = sim.steps
    sim.advance(1)  # still usable
    assert sim.steps == steps + 1


def test_parts_and_parameters_are_listed():
    parts = sf.parts()
    assert ("feedback" in [name for name, _ in parts["controller"]])
    assert "consensus" in [name for name, _ in parts["estimator"]]
    names = [p["name"] for p in sf.parameters()]
    assert "alpha" in names and "comm-radius" in names
    config = sf.Config(alpha=0.05, trajectory=True, **{"figure-times": [0, 2.5]})
    assert config["alpha"] == 0.05 and config["trajectory"] is True and config["figure-times"] == "0.0,2.5"
    assert "alpha = 0.05" in config.to_toml()


def test_two_simulations_in_two_threads_give_the_sequential_results():
    def final_hash(seed, into):
        sim = sf.Simulation(small(plant="box2d", seed=seed))
        sim.advance(30)
        into[seed] = sim.positions_hash()

    threaded, sequential = {}, {}
    workers = [threading.Thread(target=final_hash, args=(seed, threaded)) for seed in (1, 2)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    for seed in (1, 2):
        final_hash(seed, sequential)
    assert threaded == sequential and threaded[1] != threaded[2]


def test_profile_books_a_python_law_to_the_targets_stage():
    sim = sf.Simulation(small(plant="ideal"))
    sim.set_controller(lambda pos, *rest: (time.sleep(0.01), np.zeros((len(pos), 2)))[1])
    before = sim.profile()  # set_controller's first call is between periods: not profiled
    assert before["sampling"] == 0.0 and before["total"] == 0.0
    sim.advance(5)
    after = sim.profile()
    assert after["sampling"] >= 0.05  # five sleeps of 10 ms, in the law's stage
    assert after["total"] >= after["sampling"] + after["kde"]


@pytest.mark.parametrize("evaluation", [True, False])
def test_metrics_has_the_columns_and_last_values_of_metrics_csv(evaluation, tmp_path):
    # One function makes both: metrics() at the end equals metrics.csv's last row, column for column.
    config = dict(robots=256, duration=0.2, seed=7, plant="box2d", **{"evaluation-metrics": evaluation, "sample-interval": 0.2})
    sf.run(sf.Config(config), out=tmp_path / "run")
    lines = (tmp_path / "run" / "metrics.csv").read_text().splitlines()
    header, last = lines[0].split(","), [float(v) for v in lines[-1].split(",")]
    sim = sf.Simulation(sf.Config(config))
    sim.advance(10)
    metrics = sim.metrics()
    assert list(metrics) == header
    assert ("sw2_m" in header) == evaluation
    for name, value in zip(header, last):
        assert metrics[name] == pytest.approx(value, rel=1e-6, abs=1e-9), name


def test_switching_laws_clears_the_old_field_even_after_reset():
    sim = sf.Simulation(small(plant="ideal"))
    sim.advance(2)
    assert np.abs(sim.vx).max() > 0, "the paper's law has a field"
    sim.set_controller("none")
    assert np.abs(sim.vx).max() == 0 and np.abs(sim.vy).max() == 0, "a law without a field shows none"
    sim.set_controller(None)  # the configured law again: its field is back
    assert np.abs(sim.vx).max() > 0
    sim.set_controller(lambda pos, *rest: np.zeros((len(pos), 2)))
    assert np.abs(sim.vx).max() == 0
    sim.reset()  # the new run starts with the kept Python law, not the configured law's field
    assert np.abs(sim.vx).max() == 0 and np.abs(sim.vy).max() == 0
    image = sim.render(layout="field", size=(320, 240))
    assert image.shape == (240, 320, 3)


def test_a_python_law_may_return_its_own_field():
    sim = sf.Simulation(small(plant="ideal"))
    g = sim.grid
    field_x = np.tile(np.linspace(0.0, 0.02, g["nx"]), (g["ny"], 1))

    def law(pos, p_hat, p_star, grid):
        return np.zeros((len(pos), 2)) + [0.01, 0.0], field_x, np.zeros((grid["ny"], grid["nx"]))

    sim.set_controller(law)
    assert np.array_equal(sim.vx, field_x) and np.abs(sim.vy).max() == 0
    sim.advance(3)
    assert np.array_equal(sim.vx, field_x)
    bad = lambda pos, p_hat, p_star, grid: (np.zeros((len(pos), 2)), np.zeros((3, 3)), np.zeros((3, 3)))
    with pytest.raises(sf.ControllerError, match=r"vx.*must return the field vx: an array of shape \(64, 64\)"):
        sim.set_controller(bad)
    with pytest.raises(sf.ControllerError, match="a tuple must be \\(targets, vx, vy\\)"):
        sim.set_controller(lambda pos, *rest: (np.zeros((len(pos), 2)), field_x))
    with pytest.raises(sf.ControllerError, match="complex values"):
        sim.set_controller(lambda pos, *rest: np.zeros((len(pos), 2), dtype=complex))
    assert np.array_equal(sim.vx, field_x), "a refused law leaves the previous one, field included"


def test_run_takes_a_python_law_and_writes_the_executables_outputs(tmp_path):
    config = small(plant="ideal", duration=0.4, fields=True)
    field = np.full((64, 64), 0.005)

    def law(pos, p_hat, p_star, grid):
        return np.zeros((len(pos), 2)) + [0.005, 0.0], field, np.zeros((grid["ny"], grid["nx"]))

    summary = sf.run(config, out=tmp_path / "law", controller=law)
    assert summary["parts"]["controller"] == "python"
    rows = (tmp_path / "law" / "metrics.csv").read_text().splitlines()
    assert len(rows) == 1 + 5  # the header, t = 0 .. 0.4 every 0.1 s
    mean_target = rows[0].split(",").index("mean_target_speed")
    assert float(rows[-1].split(",")[mean_target]) == pytest.approx(0.005)
    vx = np.load(tmp_path / "law" / "fields" / "vx.npy")
    assert vx.shape == (5, 64, 64) and np.all(vx == 0.005), "the law's own field is written"
    assert (tmp_path / "law" / "error.png").exists()
    with pytest.raises(ValueError, match="a callable"):
        sf.run(config, out=tmp_path / "bad", controller=42)


def test_a_scenario_by_name_runs_with_its_own_defaults(tmp_path):
    summary = sf.run(scenario="obstacles", robots=200, duration=0.2, out=tmp_path / "obstacles")
    assert summary["scenario"] == "obstacles"
    assert summary["parameters"]["obstacle-layout"] == "gap-wall" and "stuck_final" in summary
    assert sf.Config(scenario="relay")["target-schedule"] == "relay"
    assert [name for name, _ in sf.scenarios()][:2] == ["transport", "obstacles"]
    with pytest.raises(ValueError, match="'bogus' is not a built-in scenario; built-in: transport, obstacles"):
        sf.run(scenario="bogus")
    with pytest.raises(ValueError, match="the config is a 'transport' configuration"):
        sf.run(small(), scenario="obstacles")


def test_one_parameter_given_twice_is_refused_as_in_toml():
    with pytest.raises(ValueError, match="'max-speed' and 'max_speed' are the same parameter"):
        sf.Config({"max_speed": 0.1, "max-speed": 0.2})
    with pytest.raises(ValueError, match="the same parameter 'plant'"):
        sf.Config(physics="ideal", plant="box2d")
    assert sf.Config({"max_speed": 0.1}, max_speed=0.2)["max-speed"] == 0.2, "keywords override the source"


def test_run_writes_a_replay_when_asked_and_the_same_run(tmp_path):
    # replay=True is the command line's --replay: replay/ beside the other outputs, a complete
    # manifest whose metrics rows are metrics.csv's, and the same positions as without it.
    with_replay = sf.run(small(plant="ideal"), out=tmp_path / "with", replay=True)
    without = sf.run(small(plant="ideal"), out=tmp_path / "without")
    assert with_replay["final_positions_hash"] == without["final_positions_hash"]
    assert not (tmp_path / "without" / "replay").exists()
    manifest = json.loads((tmp_path / "with" / "replay" / "manifest.json").read_text())
    assert manifest["complete"] and manifest["format_version"] == 1 and manifest["robots"] == 256
    rows = np.fromfile(tmp_path / "with" / "replay" / "metrics.f64").reshape(manifest["samples"], -1)
    csv = np.loadtxt(tmp_path / "with" / "metrics.csv", delimiter=",", skiprows=1)
    assert rows.shape == csv.shape
    assert np.allclose(rows, csv, rtol=1e-6, atol=1e-6)  # the CSV has 6 decimals for t and limited_fraction


# --- issue 25: no crash, no hang and no silent wrong result from Python -------------------------------

def test_a_radius_box2d_cannot_hold_is_a_value_error_not_an_abort():
    with pytest.raises(ValueError, match="Box2D computes in float"):
        sf.Simulation(robots=5, radius=1e-40)
    with pytest.raises(ValueError, match="robot mass"):
        sf.Simulation(robots=5, mass=1e-300)


def test_one_simulation_is_used_by_one_thread_at_a_time():
    # advance releases the GIL: another thread stepping, resetting or reading the same simulation
    # aborted the interpreter. It raises; the advancing thread itself (its law) may still read.
    sim = sf.Simulation(small(plant="ideal"))
    inside, release, block, seen = threading.Event(), threading.Event(), {"on": False}, []

    def law(positions, p_hat, p_star, grid):
        if block["on"]:
            seen.append(sim.time)  # the advancing thread reads its own simulation
            inside.set()
            release.wait(10)
        return np.zeros((len(positions), 2))

    sim.set_controller(law)
    block["on"] = True
    worker = threading.Thread(target=sim.advance, args=(1,))
    worker.start()
    assert inside.wait(10)
    calls = {"advance": lambda: sim.advance(1), "reset": sim.reset, "positions": lambda: sim.positions,
             "time": lambda: sim.time, "metrics": sim.metrics, "set_target": lambda: sim.set_target(np.ones((64, 64))),
             "freeze_robot": lambda: sim.freeze_robot(0), "set_controller": lambda: sim.set_controller(None)}
    try:
        for name, call in calls.items():
            with pytest.raises(RuntimeError, match="busy in advance on another thread"):
                call()
    finally:
        release.set()
        worker.join()
    block["on"] = False
    assert len(seen) == 1 and sim.steps == 1  # the law read its own simulation once, mid-advance
    sim.advance(1)  # free again
    assert sim.steps == 2

    def advances_itself(positions, *rest):
        sim.advance(1)
        return np.zeros((len(positions), 2))

    with pytest.raises(sf.ControllerError, match="a controller cannot advance, reset or change its own simulation"):
        sim.set_controller(advances_itself)  # it runs once at once, inside set_controller
    sim.advance(1)  # the previous law stays


def test_ctrl_c_stops_a_long_period_as_the_executables_do():
    # A period of seconds (a million robots, a kernel as wide as the arena) ran to its end
    # before KeyboardInterrupt: 11 s at 200,000 Box2D robots. The estimate (about 2 s
    # here, so that a stop is told from a finished period) stops within its grace
    # (0.25 s) instead, and the simulation says it stopped midway until reset.
    started = time.monotonic()
    sim = sf.Simulation(plant="ideal", robots=1000000, bandwidth=0.25, duration=10.0,
                        **{"kde-method": "truncated", "evaluation-metrics": False})
    estimate_s = time.monotonic() - started  # building made one estimate, a period's work
    if estimate_s < 1.5:
        pytest.skip(f"an estimate takes {estimate_s:.2f} s here: too fast to tell a stop from a finished period")
    threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        sim.advance(1)
    elapsed = time.monotonic() - t0
    assert elapsed < min(1.3, 0.3 + 0.5 * estimate_s), (elapsed, estimate_s)
    with pytest.raises(RuntimeError, match="interrupted at t = 0.02 s in the middle of a control period"):
        sim.advance(1)


def test_numpy_values_are_read_by_their_kind_and_complex_ones_are_refused():
    config = sf.Config(robots=np.int64(300), alpha=np.float32(0.05), trajectory=np.bool_(True), seed=np.uint8(3),
                       **{"figure-times": np.array([0.0, 2.5])})
    assert config["robots"] == 300 and config["alpha"] == 0.05 and config["trajectory"] is True
    assert config["seed"] == 3 and config["figure-times"] == "0.0,2.5"
    for value in (1 + 2j, np.complex128(1)):
        with pytest.raises(ValueError, match="complex value"):
            sf.Config(alpha=value)
    sim = sf.Simulation(small(plant="ideal"))
    with pytest.raises(sf.ControllerError, match="complex values"):  # a list of complex: no silent cast
        sim.set_controller(lambda pos, *rest: [[1j, 0.0]] * len(pos))
    with pytest.raises(ValueError, match="set_target: complex values"):
        sim.set_target(np.ones((64, 64), dtype=complex))
    sim.set_target(np.ones((64, 64), dtype=np.float32))  # real of any width is fine


def test_ctrl_c_inside_a_python_law_is_a_keyboard_interrupt_not_the_laws_error():
    # SIGINT while the law runs raised ControllerError("... raised ...: KeyboardInterrupt").
    sim = sf.Simulation(small(plant="ideal"))
    calls = {"n": 0}

    def law(positions, *rest):
        calls["n"] += 1
        if calls["n"] == 2:  # the first call is set_controller's own
            os.kill(os.getpid(), signal.SIGINT)
        return np.zeros((len(positions), 2))

    sim.set_controller(law)
    with pytest.raises(KeyboardInterrupt):
        sim.advance(3)
    with pytest.raises(RuntimeError, match="in the middle of a control period"):
        sim.advance(1)
    sim.reset()
    sim.advance(1)
    assert sim.steps == 1


def test_run_takes_its_directory_as_str_path_or_bytes(tmp_path):
    # out=b"dir" wrote into a directory named "b'dir'".
    target = tmp_path / "bytes"
    sf.run(small(plant="ideal", duration=0.04), out=os.fsencode(str(target)))
    assert (target / "summary.json").exists()
    assert not any("b'" in p.name for p in tmp_path.iterdir())
