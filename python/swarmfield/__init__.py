"""swarmfield: robot swarms under mean-field feedback control, from Python.

    import swarmfield as sf
    sim = sf.Simulation(sf.Config(robots=1024, plant="ideal"))
    sim.advance(250)                      # 5 s of the paper's transport
    print(sim.time, sim.metrics()["l2_error"])
    sim.positions                         # N x 2 read-only view of the state, metres

The configuration has the command line's parameters, names, ranges and messages (docs/config.md);
docs/python.md is the reference.
"""
import json as _json
import os as _os
import tomllib as _tomllib

from . import _swarmfield
from ._swarmfield import ControllerError, NumericalFault

__all__ = ["Config", "Simulation", "run", "parts", "parameters", "scenarios", "positions_hash", "write_line_plot",
           "ControllerError", "NumericalFault"]


class Config:
    """A scenario configuration: a built-in scenario's defaults (scenario="transport" unless given:
    obstacles, crowding, mixed, failures, relay, spell, large, large10k), then a TOML file or a dict,
    then keyword parameters. Parameter names are the command line's ('-' or '_'); a bad value raises
    ValueError with the command line's message, an unknown name suggests the nearest one."""

    def __init__(self, source=None, scenario=None, **params):
        if isinstance(source, Config):
            if scenario is not None and scenario != source.scenario:
                raise ValueError(f"Config(source, scenario={scenario!r}): the source is a {source.scenario!r} "
                                 "configuration; start from Config(scenario=...) instead")
            self._config = source._config.copy()
        else:
            self._config = _swarmfield._Config.of("transport" if scenario is None else scenario)
            if isinstance(source, dict):
                self._set_all(source)
            elif isinstance(source, str):
                self._config.read_file(source)
            elif source is not None:
                raise TypeError("Config(source): a dict, a TOML file path or a Config")
        self._set_all(params)  # keyword parameters override the source

    def _set_all(self, params):
        seen = {}
        for key in params:  # one parameter once, as in TOML: max_speed and max-speed, physics and plant
            canonical = _swarmfield._canonical(key)
            if canonical in seen:
                raise ValueError(f"Config: '{key}' and '{seen[canonical]}' are the same parameter '{canonical}'; "
                                 "give it once")
            seen[canonical] = key
        for key, value in params.items():
            self.set(key, value)

    @property
    def scenario(self):
        """The built-in scenario whose defaults this configuration started from."""
        return self._config.scenario

    def set(self, key, value):
        """Sets one parameter (numbers, strings, bools; a list for figure-times)."""
        self._config.set(key, value)
        return self

    def get(self, key):
        """The parameter's value (as --print-config writes it, read back as Python)."""
        return _tomllib.loads("v = " + self._config.get(key))["v"]

    def __setitem__(self, key, value):
        self.set(key, value)

    def __getitem__(self, key):
        return self.get(key)

    def to_toml(self):
        """Every parameter, resolved, as TOML that Config(path) and --config read back."""
        return self._config.to_toml()

    def validate(self):
        """Checks the relations between parameters; returns the warnings (ValueError if invalid)."""
        return self._config.validate()

    def copy(self):
        return Config(self)


class Simulation(_swarmfield._Simulation):
    """The closed loop of a Config. Between periods the state is consistent: p_hat, the field and the
    velocity targets belong to the current positions.

    Views (read-only NumPy arrays sharing the simulation's memory; their data pointers stay the same
    for the whole run): positions, velocities, velocity_targets (N x 2, m and m/s), headings (N, rad,
    or None), p_hat, p_star, vx, vy (ny x nx, row 0 = smallest y, as fields/*.npy)."""

    def __init__(self, config=None, scenario=None, **params):
        config = _config_of(config, scenario, params)
        super().__init__(config._config)
        self.config = config

    def set_controller(self, law):
        """A control law from now on: fn(positions, p_hat, p_star, grid) -> N x 2 velocity targets (m/s),
        or a tuple (targets, vx, vy) with the law's own field on the grid (ny x nx, m/s); a registered law
        by name ("feedback", "feedback-repulsion", ...); or None for the configured one. The field starts
        from zero (a law without one shows none). The plant, the speed limit, the guards and the outputs
        apply to it as to a built-in law; a wrong shape, a NaN, a complex value or an exception inside fn
        raises ControllerError naming the period."""
        super().set_controller(law)

    def render(self, layout="swarm,field/density,target", size=(1280, 720)):
        """One frame of the renderer as an H x W x 3 uint8 array."""
        width, height = size
        return super().render(layout, int(width), int(height))


def _config_of(config, scenario, params):
    if config is None or isinstance(config, (dict, str)):
        return Config(config, scenario=scenario, **params)
    if not isinstance(config, Config):
        raise TypeError("config: a Config, a dict, a TOML file path or None")
    if scenario is not None and scenario != config.scenario:
        raise ValueError(f"scenario={scenario!r}, but the config is a {config.scenario!r} configuration "
                         f"(Config(scenario={scenario!r}) starts from that scenario's defaults)")
    return Config(config, **params) if params else config


def run(config=None, out=None, scenario=None, controller=None, **params):
    """Runs a scenario to the end, writing exactly what the executables write into `out` (metrics.csv,
    summary.json, error.png, and trajectory, fields, frames, video when asked), and returns the summary
    as a dict. scenario: a built-in scenario's defaults (as the executable of that name; default the
    config's, else transport). controller: a law in Python, as Simulation.set_controller takes it, run
    in place of the configured one (the outputs name it "python"). Ctrl-C stops the run as SIGINT stops
    an executable (outputs flushed), then raises KeyboardInterrupt."""
    config = _config_of(config, scenario, params)
    if out is None:
        out = "out/" + config.scenario
    out = _os.fsdecode(_os.fspath(out))  # a str, a pathlib.Path or bytes: the same directory (str(b"d") is "b'd'")
    with open(_swarmfield._run(config._config, out, controller)) as summary:
        return _json.load(summary)


def scenarios():
    """The built-in scenarios: [(name, description), ...]."""
    return _swarmfield._scenarios()


def parts():
    """The registered parts: {"plant": [(name, description), ...], "estimator": ..., ...}."""
    return _swarmfield._parts()


def parameters():
    """Every parameter: name, unit, help, allowed values, section and default."""
    return _swarmfield._parameters()


def optimal_assignment(robots, goals, arena=(1.0, 1.0)):
    """The exact optimal-transport assignment of N robots to N goals (squared distance), as the
    `assignment` controller solves it (LEMON's network simplex with an optimality certificate).

    robots, goals: N x 2 arrays of positions in m inside the arena (width, height) in m. Returns
    (assignment, cost, gap): goal assignment[i] for robot i, the cost sum |x_i - g_assignment[i]|^2
    in m^2, and a bound on how far the optimum can lie below it (the solver's integer costs)."""
    return _swarmfield._optimal_assignment(robots, goals, float(arena[0]), float(arena[1]))


def write_line_plot(path, series, title="", x_label="x", y_label="y", log_y=False, size=(1280, 720)):
    """A line chart (PNG, and the same as SVG beside it) with the renderer of the executables' plots:
    series is a list of dicts with x, y, and optionally label, y_low and y_high (a shaded band)."""
    width, height = size
    _swarmfield._write_line_plot(str(path), list(series), title, x_label, y_label, bool(log_y), int(width), int(height))


def positions_hash(positions):
    """The FNV-1a hash of an N x 2 float64 array, as summary.json's final_positions_hash."""
    return _swarmfield._positions_hash(positions)


# The learning environment (docs/learning.md): swarmfield.env.ParallelEnv, swarmfield.VectorEnv.
from . import env  # noqa: E402  (after Config and _config_of, which it uses)
from .env import VectorEnv  # noqa: E402

__all__ += ["env", "VectorEnv"]
