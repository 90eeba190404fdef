"""swarmfield.env: the swarm as a multi-agent learning environment (docs/learning.md).

    import numpy as np
    from swarmfield.env import ParallelEnv
    env = ParallelEnv(robots=256, plant="ideal", obs_patch=5, reward_metric="hellinger")
    observations, infos = env.reset(seed=1)
    while env.agents:                                    # PettingZoo Parallel API
        actions = {a: env.action_space(a).sample() for a in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)

    obs, rewards, terminated, truncated = env.step_arrays(np.zeros((256, 2)))   # no per-agent objects

    batch = swarmfield.VectorEnv(64, robots=256, plant="ideal")   # 64 simulations on the thread pool
    obs, infos = batch.reset(seed=7)                               # (64, 256, D) read-only view

Every robot is an agent; its action is its velocity target (m/s, bounded by max-speed, through the
configured plant), its observation a float32 vector (observation_layout names its parts). Options are
chosen by name, as the simulation's parameters are: options() lists them. Gymnasium and PettingZoo are
not needed: their protocols are implemented here (Box, ParallelEnv) and tested in python/tests.
"""
import numpy as _np

from . import Config, _config_of, _swarmfield
from ._swarmfield import ResetNeeded

__all__ = ["Box", "ParallelEnv", "parallel_env", "VectorEnv", "ResetNeeded", "derived_seed", "options"]

_SEED_LIMIT = 1 << 63  # the configuration's seed: 0 to 2^63 - 1


class Box:
    """A box in R^shape (Gymnasium's Box protocol): shape, dtype, low, high, sample(), contains(),
    seed(). Unbounded sides sample from a normal (both unbounded) or an exponential (one side)."""

    def __init__(self, low, high, shape, dtype=_np.float32, seed=None):
        self.shape = tuple(int(s) for s in shape)
        self.dtype = _np.dtype(dtype)
        self.low = _np.broadcast_to(_np.asarray(low, dtype=self.dtype), self.shape).copy()
        self.high = _np.broadcast_to(_np.asarray(high, dtype=self.dtype), self.shape).copy()
        if _np.any(self.low > self.high):
            raise ValueError("Box: low must not exceed high")
        self._rng = _np.random.default_rng(seed)

    def seed(self, seed=None):
        """Seeds sample() (a NumPy Generator); returns [seed]."""
        self._rng = _np.random.default_rng(seed)
        return [seed]

    def sample(self):
        low, high = self.low.astype(_np.float64), self.high.astype(_np.float64)
        lo_inf, hi_inf = _np.isinf(low), _np.isinf(high)
        out = _np.empty(self.shape)
        both = ~lo_inf & ~hi_inf
        out[both] = self._rng.uniform(low[both], high[both])
        none = lo_inf & hi_inf
        out[none] = self._rng.normal(size=int(none.sum()))
        lower = ~lo_inf & hi_inf
        out[lower] = low[lower] + self._rng.exponential(size=int(lower.sum()))
        upper = lo_inf & ~hi_inf
        out[upper] = high[upper] - self._rng.exponential(size=int(upper.sum()))
        return _np.clip(out, low, high).astype(self.dtype)

    def contains(self, x):
        """Whether x has this shape, a dtype that casts safely to this one, and lies within the bounds."""
        if not isinstance(x, _np.ndarray):
            try:
                x = _np.asarray(x, dtype=self.dtype)
            except (ValueError, TypeError):
                return False
        return bool(_np.can_cast(x.dtype, self.dtype) and x.shape == self.shape and
                    _np.all(x >= self.low) and _np.all(x <= self.high))

    def __contains__(self, x):
        return self.contains(x)

    def __eq__(self, other):
        return (isinstance(other, Box) and self.shape == other.shape and self.dtype == other.dtype and
                _np.array_equal(self.low, other.low) and _np.array_equal(self.high, other.high))

    def __repr__(self):
        return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"


def derived_seed(batch_seed, simulation, episode):
    """The simulation seed of episode `episode` of simulation `simulation` under batch seed
    `batch_seed`: Rng::streamSeed(Rng::streamSeed(batch_seed, simulation), episode) >> 1 (common/rng.hpp;
    the top bit dropped: a valid seed parameter).
    swarmfield.Simulation(config, seed=derived_seed(...)) starts from the same robots."""
    return _swarmfield._derived_seed(_check_seed(batch_seed, "batch_seed"), _check_index(simulation, "simulation"),
                                     _check_index(episode, "episode"))


def options():
    """The environment's options: name, unit, help, allowed values and default (docs/learning.md)."""
    return _swarmfield._env_parameters()


def _check_seed(seed, what="seed"):
    if isinstance(seed, bool) or not isinstance(seed, (int, _np.integer)):
        raise ValueError(f"{what} = {seed!r}: allowed an integer 0 to 2^63 - 1")
    if not 0 <= int(seed) < _SEED_LIMIT:
        raise ValueError(f"{what} = {seed}: allowed an integer 0 to 2^63 - 1")
    return int(seed)


def _check_index(value, what):
    if isinstance(value, bool) or not isinstance(value, (int, _np.integer)) or int(value) < 0:
        raise ValueError(f"{what} = {value!r}: allowed an integer >= 0")
    return int(value)


def _handle(config, scenario, params):
    """The configuration handle with the environment's options set: parameters the simulation knows go
    to the Config, the environment's own (options()) to the environment; an unknown name suggests the
    nearest of both."""
    if isinstance(config, dict):
        params = {**config, **params}
        config = None
    sim, env = {}, {}
    for key, value in params.items():
        if _swarmfield._is_env_parameter(key):
            env[key] = value
        else:
            try:
                _swarmfield._canonical(key)
            except ValueError:
                _swarmfield._env_set(_swarmfield._Config(), key, value)  # raises, suggesting from both tables
            sim[key] = value
    config = _config_of(config, scenario, sim)
    handle = config._config.copy()
    for key, value in env.items():
        _swarmfield._env_set(handle, key, value)
    return config, handle


def _observation_box(env, layout, mixed):
    """The observation space of one agent: bounds from the layout (docs/learning.md)."""
    inf = _np.inf
    low = _np.full(layout["size"], -inf, dtype=_np.float32)
    high = _np.full(layout["size"], inf, dtype=_np.float32)
    o, _ = layout["own"]
    low[o:o + 2], high[o:o + 2] = 0.0, 1.0          # position / arena
    low[o + 4:o + 6], high[o + 4:o + 6] = -1.0, 1.0  # heading
    for part in ("patch_hat", "patch_star"):
        start, size = layout[part]
        low[start:start + size] = 0.0               # density * area
    start = layout["neighbours"][0]
    features = layout["neighbour_features"]
    for q in range(layout["neighbour_slots"]):
        s = start + q * features
        low[s:s + 2], high[s:s + 2] = -1.0, 1.0     # offset / radius
        low[s + 4], high[s + 4] = 0.0, 1.0          # present
        if mixed:
            low[s + 5], high[s + 5] = 0.0, 1.0      # type b
    return Box(low, high, (layout["size"],), _np.float32)


class _Spaces:
    """What ParallelEnv and VectorEnv share: the agents, their groups and their spaces."""

    def _init_spaces(self, probe):
        self.possible_agents = list(probe.agent_names)
        n, n_b = probe.agents, probe.agents_b
        self.group_slices = {"a": slice(0, n - n_b)}
        if n_b:
            self.group_slices["b"] = slice(n - n_b, n)
        self.groups = {g: self.possible_agents[s] for g, s in self.group_slices.items()}
        self.observation_layout = {k: v for k, v in probe.layout.items()}
        self.action_bound = probe.action_bound
        # Each group has its own space objects (the same layout: a type-b flag per neighbour in mixed swarms).
        self.group_observation_spaces = {g: _observation_box(probe, probe.layout, bool(n_b)) for g in self.groups}
        self.group_action_spaces = {g: Box(-self.action_bound, self.action_bound, (2,), _np.float32)
                                    for g in self.groups}
        self._group_of = {}
        for g, names in self.groups.items():
            for name in names:
                self._group_of[name] = g
        self._index = {name: i for i, name in enumerate(self.possible_agents)}

    def _group(self, agent):
        try:
            return self._group_of[agent]
        except (KeyError, TypeError):
            raise ValueError(f"unknown agent {agent!r}: agents are {self._names_hint()}") from None

    def _names_hint(self):
        parts = [f"'{names[0]}' to '{names[-1]}'" for names in self.groups.values()]
        return " and ".join(parts)

    def observation_space(self, agent):
        return self.group_observation_spaces[self._group(agent)]

    def action_space(self, agent):
        return self.group_action_spaces[self._group(agent)]

    @property
    def max_num_agents(self):
        return len(self.possible_agents)


class ParallelEnv(_Spaces):
    """One simulation as a PettingZoo Parallel environment. config, scenario and the keyword parameters
    are those of swarmfield.Config, with the environment's options (options()) among them. The episode
    ends for every agent at once (truncated after episode-periods, terminated when the metric stays
    below done-threshold): agents is then empty until reset()."""

    metadata = {"render_modes": ["rgb_array"], "name": "swarmfield_v0", "is_parallelizable": True}

    def __init__(self, config=None, scenario=None, render_mode=None, **params):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode = {render_mode!r}: allowed None or 'rgb_array'")
        self.render_mode = render_mode
        self.config, self._config_handle = _handle(config, scenario, params)
        self._env = _swarmfield._Env(self._config_handle)
        self._init_spaces(self._env)
        self.agents = []
        self.observation_spaces = {a: self.observation_space(a) for a in self.possible_agents}
        self.action_spaces = {a: self.action_space(a) for a in self.possible_agents}
        self._batch_seed = int(self.config.get("seed"))
        self._simulation = 0
        self._episode = -1
        self._actions = _np.zeros((len(self.possible_agents), 2))

    @property
    def unwrapped(self):
        return self

    @property
    def num_agents(self):
        return len(self.agents)

    @property
    def options(self):
        """The environment's options as set (name -> value)."""
        import tomllib
        return {o["name"]: tomllib.loads("v = " + _swarmfield._env_get(self._config_handle, o["name"]))["v"]
                for o in options()}

    def _live(self):
        if self._env is None:
            raise ResetNeeded("the environment is closed")
        return self._env

    def reset(self, seed=None, options=None):
        """A new episode: (observations, infos). seed: the batch seed (the config's seed by default);
        episode e of a seed runs on derived_seed(seed, simulation, e), simulation 0 unless
        options={"simulation": j}, which replays simulation j of a VectorEnv with that batch seed."""
        env = self._live()
        options = dict(options or {})
        simulation = options.pop("simulation", None)
        if options:
            raise ValueError(f"reset: unknown option(s) {sorted(options)}; allowed: 'simulation'")
        if seed is not None:
            self._batch_seed = _check_seed(seed)
            self._episode = 0
            self._simulation = 0 if simulation is None else _check_index(simulation, "simulation")
        else:
            if simulation is not None:
                raise ValueError("reset: options={'simulation': ...} needs a seed (the batch seed)")
            self._episode += 1
        env.reset(derived_seed(self._batch_seed, self._simulation, self._episode))
        self.agents = list(self.possible_agents)
        observations = env.observations.copy()
        return ({a: observations[i] for i, a in enumerate(self.agents)}, {a: {} for a in self.agents})

    def step(self, actions):
        """actions: {agent: velocity target (2,), m/s} for every live agent. Returns observations,
        rewards, terminations, truncations, infos (dicts over the agents that acted)."""
        env = self._live()
        if not self.agents:
            raise ResetNeeded("step() after the episode ended or before reset(): call reset() first")
        if not isinstance(actions, dict):
            raise ValueError(f"step: actions must be a dict {{agent: action}}, got a {type(actions).__name__}; "
                             "step_arrays takes an N x 2 array")
        if len(actions) != len(self.agents) or any(a not in self._index for a in actions):
            unknown = [a for a in actions if a not in self._index]
            if unknown:
                raise ValueError(f"step: unknown agent(s) {unknown[:5]}: agents are {self._names_hint()}")
            missing = [a for a in self.agents if a not in actions]
            raise ValueError(f"step: no action for {len(missing)} agent(s) {missing[:5]}: every live agent acts")
        out = self._actions
        for agent, action in actions.items():
            a = action if isinstance(action, _np.ndarray) else _np.asarray(action)
            if a.dtype.kind != "f":
                raise ValueError(f"step: the action of agent '{agent}' has dtype {a.dtype}; give float32 or "
                                 "float64 velocity targets (m/s)")
            if a.shape != (2,):
                raise ValueError(f"step: the action of agent '{agent}' has shape {a.shape}; expected (2,)")
            out[self._index[agent]] = a
        observations, rewards, terminated, truncated = env.step_arrays(out)
        observations = observations.copy()
        names = self.agents
        obs = {a: observations[i] for i, a in enumerate(names)}
        rew = dict(zip(names, rewards.tolist()))
        term = dict.fromkeys(names, bool(terminated))
        trunc = dict.fromkeys(names, bool(truncated))
        infos = {a: {} for a in names}
        if terminated or truncated:
            self.agents = []
        return obs, rew, term, trunc, infos

    def step_arrays(self, actions):
        """The array path: actions N x 2 (float32 or float64, agent order, m/s) -> (observations N x D
        float32, rewards N float64, terminated, truncated). The arrays are read-only views that the next
        step overwrites (copy what you keep)."""
        out = self._live().step_arrays(actions)
        if out[2] or out[3]:
            self.agents = []
        return out

    # What the arrays and dicts leave out, as views or numbers of the current state.
    @property
    def reward_terms(self):
        """N x 4 view: the unweighted terms of the last step's rewards (shared, local, contacts, effort)."""
        return self._live().reward_terms

    @property
    def metric(self):
        """The reward metric now (reward-metric; 0 for none)."""
        return self._live().metric

    @property
    def episode_steps(self):
        return self._live().episode_steps

    @property
    def simulation_seed(self):
        return self._live().seed

    @property
    def warnings(self):
        """The simulation's warnings (a plant that caps max-speed, an estimate that lost mass, ...)."""
        return self._live().warnings

    @property
    def robot_of_agent(self):
        """The simulation's robot index of each agent (agents are ordered by group)."""
        return self._live().robot_of_agent

    def state(self):
        """The global state: N x 4, each agent's x, y (m) and vx, vy (m/s), a copy."""
        return self._live().state()

    def metrics(self):
        """The simulation's metrics.csv row now (time, l2_error, contacts, ...)."""
        return self._live().metrics()

    def positions_hash(self):
        return self._live().positions_hash()

    def render(self, layout="swarm,field/density,target", size=(640, 360)):
        """The current state as an H x W x 3 uint8 RGB array (the renderer of the executables)."""
        width, height = size
        return self._live().render(layout, int(width), int(height))

    def close(self):
        self._env = None
        self.agents = []


def parallel_env(**params):
    """ParallelEnv(**params), PettingZoo's constructor name."""
    return ParallelEnv(**params)


class VectorEnv(_Spaces):
    """M independent simulations of one configuration stepped together on the thread pool, the GIL
    released. Simulation j's episode e runs on derived_seed(batch seed, j, e), so the same batch seed
    gives bitwise the same trajectories for any thread count (SWARM_THREADS) and any M. Outputs are
    read-only views stacked (M, N, ...) that stay valid (same memory) for the batch's life; an episode
    that ends restarts at once with its next seed, its last observation in infos["final_observations"]."""

    def __init__(self, num_envs, config=None, scenario=None, **params):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, _np.integer)) or num_envs < 1:
            raise ValueError(f"VectorEnv: num_envs = {num_envs!r}: allowed an integer >= 1")
        self.config, self._config_handle = _handle(config, scenario, params)
        probe = _swarmfield._Env(self._config_handle)
        self._init_spaces(probe)
        self._vec = _swarmfield._VectorEnv(self._config_handle, int(num_envs))
        self.num_envs = int(num_envs)
        self.num_agents = len(self.possible_agents)
        d = self.observation_layout["size"]
        single = self.group_observation_spaces["a"]
        self.observation_space = Box(_np.broadcast_to(single.low, (self.num_envs, self.num_agents, d)),
                                     _np.broadcast_to(single.high, (self.num_envs, self.num_agents, d)),
                                     (self.num_envs, self.num_agents, d), _np.float32)
        self.action_space = Box(-self.action_bound, self.action_bound, (self.num_envs, self.num_agents, 2), _np.float32)
        v = self._vec
        self._infos = {"final_observations": v.final_observations, "metric": v.metrics, "episode": v.episodes,
                       "episode_steps": v.episode_steps, "seed": v.seeds, "reward_terms": v.reward_terms}
        self._episodes_started = False

    def _live(self):
        if self._vec is None:
            raise ResetNeeded("the VectorEnv is closed")
        return self._vec

    def reset(self, seed=None, options=None):
        """Every simulation starts episode 0 of batch seed `seed` (the config's seed by default).
        Returns (observations (M, N, D) view, infos)."""
        vec = self._live()
        if options:
            raise ValueError(f"VectorEnv.reset: unknown option(s) {sorted(options)}")
        vec.reset(int(self.config.get("seed")) if seed is None else _check_seed(seed))
        return vec.observations, self._infos

    def step(self, actions):
        """actions (M, N, 2) float32 or float64 (agent order, m/s) -> observations (M, N, D), rewards
        (M, N), terminated (M,), truncated (M,), infos: views, overwritten by the next step."""
        obs, rewards, terminated, truncated = self._live().step(actions)
        return obs, rewards, terminated, truncated, self._infos

    def group_observations(self, group):
        """The (M, N_group, D) view of one group's observations (groups are contiguous)."""
        try:
            s = self.group_slices[group]
        except KeyError:
            raise ValueError(f"unknown group {group!r}: allowed {sorted(self.group_slices)}") from None
        return self._live().observations[:, s]

    def positions_hash(self, simulation):
        return self._live().positions_hash(simulation)

    @property
    def observations(self):
        return self._live().observations

    @property
    def seeds(self):
        return self._live().seeds

    def close(self):
        self._vec = None
