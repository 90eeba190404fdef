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
import tomllib as _tomllib

from . import _swarmfield
from ._swarmfield import ControllerError, NumericalFault

__all__ = ["Config", "Simulation", "run", "parts", "parameters", "positions_hash", "ControllerError",
           "NumericalFault"]


class Config:
    """A scenario configuration: the transport scenario's defaults, then a TOML file or a dict, then
    keyword parameters. Parameter names are the command line's ('-' or '_'); a bad value raises
    ValueError with the command line's message, an unknown name suggests the nearest one."""

    def __init__(self, source=None, **params):
        self._config = _swarmfield._Config()
        if isinstance(source, dict):
            params = {**source, **params}
        elif isinstance(source, str):
            self._config.read_file(source)
        elif isinstance(source, Config):
            self._config = source._config.copy()
        elif source is not None:
            raise TypeError("Config(source): a dict, a TOML file path or a Config")
        for key, value in params.items():
            self.set(key, value)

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

    def __init__(self, config=None, **params):
        if config is None or isinstance(config, (dict, str)):
            config = Config(config, **params)
        elif params:
            config = Config(config, **params)
        super().__init__(config._config)
        self.config = config

    def set_controller(self, law):
        """A control law from now on: fn(positions, p_hat, p_star, grid) -> N x 2 velocity targets (m/s),
        a registered law by name ("feedback", "feedback-repulsion", ...), or None for the configured one.
        The plant, the speed limit, the guards and the outputs apply to it as to a built-in law; a wrong
        shape, a NaN or an exception inside fn raises ControllerError naming the period."""
        super().set_controller(law)

    def render(self, layout="swarm,field/density,target", size=(1280, 720)):
        """One frame of the renderer as an H x W x 3 uint8 array."""
        width, height = size
        return super().render(layout, int(width), int(height))


def run(config=None, out=None, scenario="transport", **params):
    """Runs a scenario to the end, writing exactly what the executables write into `out` (metrics.csv,
    summary.json, error.png, and trajectory, fields, frames, video when asked), and returns the summary
    as a dict. Ctrl-C stops it as SIGINT stops an executable (outputs flushed), then raises
    KeyboardInterrupt."""
    if config is None or isinstance(config, (dict, str)):
        config = Config(config, **params)
    elif params:
        config = Config(config, **params)
    if out is None:
        out = "out/" + scenario
    with open(_swarmfield._run(config._config, str(out), scenario)) as summary:
        return _json.load(summary)


def parts():
    """The registered parts: {"plant": [(name, description), ...], "estimator": ..., ...}."""
    return _swarmfield._parts()


def parameters():
    """Every parameter: name, unit, help, allowed values, section and default."""
    return _swarmfield._parameters()


def positions_hash(positions):
    """The FNV-1a hash of an N x 2 float64 array, as summary.json's final_positions_hash."""
    return _swarmfield._positions_hash(positions)
