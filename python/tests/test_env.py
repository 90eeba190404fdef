"""swarmfield.env against the PettingZoo Parallel API contract (written here: Debian ships neither
pettingzoo nor gymnasium), the array path, VectorEnv's views, seeds and threads, groups, and the
named errors for bad input."""
import hashlib
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import swarmfield as sf
from swarmfield.env import Box, ParallelEnv, ResetNeeded, VectorEnv, derived_seed, parallel_env

SMALL = dict(robots=48, plant="ideal", episode_periods=20)


def random_actions(env, rng):
    return {a: env.action_space(a).sample() for a in env.agents} if rng is None else \
        {a: rng.uniform(-0.2, 0.2, 2).astype(np.float32) for a in env.agents}


# --- the Parallel API contract -------------------------------------------------------------------

@pytest.mark.parametrize("params", [
    dict(SMALL),
    dict(SMALL, plant="box2d"),
    dict(SMALL, plant="diff-drive"),
    dict(SMALL, scenario="mixed", robots=40),
    dict(SMALL, obs_patch=0, obs_neighbours=0, reward_metric="l2"),
    dict(SMALL, estimator="consensus", obs_patch_source="own", obs_patch=3, reward_metric="sliced-w2"),
])
def test_spaces_contain_what_reset_and_step_return(params):
    env = ParallelEnv(**params)
    observations, infos = env.reset(seed=3)
    assert env.agents == env.possible_agents and len(env.agents) == env.max_num_agents == env.num_agents
    assert set(observations) == set(infos) == set(env.agents)
    for agent, obs in observations.items():
        assert env.observation_space(agent).contains(obs), agent
        assert obs.dtype == np.float32 and obs.shape == env.observation_space(agent).shape
    for agent in env.agents:
        env.action_space(agent).seed(7)
    for _ in range(3):
        actions = {a: env.action_space(a).sample() for a in env.agents}
        assert all(env.action_space(a).contains(x) for a, x in actions.items())
        observations, rewards, terminations, truncations, infos = env.step(actions)
        for d in (observations, rewards, terminations, truncations, infos):
            assert set(d) == set(actions)
        for agent in actions:
            assert env.observation_space(agent).contains(observations[agent]), agent
            assert isinstance(rewards[agent], float) and np.isfinite(rewards[agent])
            assert isinstance(terminations[agent], bool) and isinstance(truncations[agent], bool)
            assert isinstance(infos[agent], dict)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    env.close()


def test_agents_are_removed_when_the_episode_ends_and_a_step_then_needs_a_reset():
    env = ParallelEnv(**dict(SMALL, episode_periods=3))
    with pytest.raises(ResetNeeded, match="reset"):
        env.step({})
    env.reset(seed=1)
    zeros = {a: np.zeros(2, np.float32) for a in env.agents}
    for k in range(3):
        assert env.agents, k
        _, _, terminations, truncations, _ = env.step(zeros)
    assert all(truncations.values()) and not any(terminations.values())
    assert env.agents == []
    with pytest.raises(ResetNeeded, match="reset"):
        env.step(zeros)
    with pytest.raises(ResetNeeded, match=r"truncated at period 3\): call reset\(\)"):
        env.step_arrays(np.zeros((48, 2)))
    env.reset()
    assert env.agents == env.possible_agents
    # Termination: the metric below the threshold for done-periods periods (Hellinger < 1 always).
    ending = ParallelEnv(**dict(SMALL, done_threshold=1.0, done_periods=2))
    ending.reset(seed=2)
    ending.step(zeros)
    _, _, terminations, truncations, _ = ending.step(zeros)
    assert all(terminations.values()) and not any(truncations.values()) and ending.agents == []


def trajectory(env, seed=None, options=None, steps=4):
    observations, _ = env.reset(seed=seed, options=options)
    out = [np.stack([observations[a] for a in env.possible_agents])]
    rng = np.random.default_rng(0)
    for _ in range(steps):
        actions = rng.uniform(-0.1, 0.1, (env.max_num_agents, 2))
        obs, rewards, _, _ = env.step_arrays(actions)
        out.append(obs.copy())
        out.append(rewards.copy())
    return out, env.positions_hash()


def same(a, b):
    return a[1] == b[1] and all(np.array_equal(x, y) for x, y in zip(a[0], b[0]))


def test_seeding_is_reproducible_and_episodes_take_the_next_derived_seed():
    env = ParallelEnv(**SMALL)
    first = trajectory(env, seed=5)
    assert env.simulation_seed == derived_seed(5, 0, 0)
    assert same(first, trajectory(ParallelEnv(**SMALL), seed=5)), "a new environment, the same seed"
    assert same(first, trajectory(env, seed=5)), "the same environment reset to the seed"
    second = trajectory(env)  # the next episode
    assert env.simulation_seed == derived_seed(5, 0, 1) and not same(first, second)
    assert not same(first, trajectory(env, seed=6))
    # Without a seed, the first episode runs on the config's seed as the batch seed.
    fresh = ParallelEnv(**dict(SMALL, seed=5))
    assert same(first, trajectory(fresh))
    # The dict path and the array path are the same steps.
    a, b = ParallelEnv(**SMALL), ParallelEnv(**SMALL)
    a.reset(seed=9)
    b.reset(seed=9)
    rng = np.random.default_rng(1)
    for _ in range(3):
        actions = rng.uniform(-0.1, 0.1, (48, 2))
        obs_a, rew_a, _, _, _ = a.step({agent: actions[i] for i, agent in enumerate(a.agents)})
        obs_b, rew_b, _, _ = b.step_arrays(actions)
        assert np.array_equal(np.stack([obs_a[x] for x in a.possible_agents]), obs_b)
        assert [rew_a[x] for x in a.possible_agents] == rew_b.tolist()
    # derived_seed is the library's stream seed of a simulation seed of the batch seed.
    assert derived_seed(5, 0, 0) != derived_seed(5, 1, 0) != derived_seed(5, 0, 1)
    with pytest.raises(ValueError, match="batch_seed = -1"):
        derived_seed(-1, 0, 0)


def test_the_array_path_returns_read_only_views_that_stay_put():
    env = ParallelEnv(**SMALL)
    env.reset(seed=1)
    obs, rewards, terminated, truncated = env.step_arrays(np.zeros((48, 2), np.float32))
    address = obs.__array_interface__["data"][0]
    before = obs.copy()
    obs2, rewards2, _, _ = env.step_arrays(np.full((48, 2), 0.1))
    assert obs2.__array_interface__["data"][0] == address and np.shares_memory(obs, obs2)
    assert np.shares_memory(rewards, rewards2) and not np.array_equal(before, obs), "no copy: the next step shows"
    assert not obs.flags.writeable and not rewards.flags.writeable
    with pytest.raises(ValueError):
        obs[0, 0] = 1.0
    assert isinstance(terminated, bool) and isinstance(truncated, bool)
    assert env.reward_terms.shape == (48, 4)
    layout = env.observation_layout
    assert layout["size"] == obs.shape[1] == 6 + 2 * 25 + 6 * 5


# --- bad input ---------------------------------------------------------------------------------

def test_bad_actions_are_refused_by_name():
    env = ParallelEnv(**SMALL)
    env.reset(seed=1)
    good = {a: np.zeros(2, np.float32) for a in env.agents}
    with pytest.raises(ValueError, match=r"action of agent 'a_3' has shape \(3,\); expected \(2,\)"):
        env.step({**good, "a_3": np.zeros(3)})
    with pytest.raises(ValueError, match="action of agent 'a_3' has dtype int64; give float32 or float64"):
        env.step({**good, "a_3": np.zeros(2, np.int64)})
    with pytest.raises(ValueError, match=r"unknown agent\(s\) \['robot_3'\]: agents are 'a_0' to 'a_47'"):
        env.step({**{k: v for k, v in good.items() if k != "a_3"}, "robot_3": np.zeros(2)})
    with pytest.raises(ValueError, match=r"no action for 1 agent\(s\) \['a_3'\]"):
        env.step({k: v for k, v in good.items() if k != "a_3"})
    with pytest.raises(ValueError, match="agent 'a_5' .row 5, component 0. is NaN"):
        env.step({**good, "a_5": np.array([np.nan, 0.0])})
    with pytest.raises(ValueError, match="actions must be a dict"):
        env.step(np.zeros((48, 2)))
    with pytest.raises(ValueError, match=r"step_arrays: actions have shape \(48, 3\); expected \(48, 2\)"):
        env.step_arrays(np.zeros((48, 3)))
    with pytest.raises(ValueError, match="step_arrays: actions have dtype int32; give float32 or float64"):
        env.step_arrays(np.zeros((48, 2), np.int32))
    with pytest.raises(ValueError, match="actions have dtype complex128"):
        env.step_arrays(np.zeros((48, 2), complex))
    with pytest.raises(ValueError, match="step_arrays: actions have dtype <U4; give float32 or float64"):
        env.step_arrays("fast")
    bad = np.zeros((48, 2))
    bad[47, 1] = np.inf
    with pytest.raises(ValueError, match=r"agent 'a_47' \(row 47, component 1\) is inf"):
        env.step_arrays(bad)
    assert env.episode_steps == 0, "a refused step moves nothing"
    env.step_arrays(np.zeros((48, 2)))  # and the environment goes on
    assert env.episode_steps == 1
    with pytest.raises(ValueError, match="unknown agent 'b_0'"):
        env.observation_space("b_0")
    with pytest.raises(ValueError, match="unknown agent 7"):
        env.action_space(7)
    env.close()
    with pytest.raises(ResetNeeded, match="closed"):
        env.reset()


def test_bad_options_are_refused_by_name():
    with pytest.raises(ValueError, match=r"unknown parameter 'reward_metrc' \(did you mean 'reward-metric'\?\)"):
        ParallelEnv(reward_metrc="l2")
    with pytest.raises(ValueError, match=r"unknown parameter 'robts' \(did you mean 'robots'\?\)"):
        ParallelEnv(robts=10)
    with pytest.raises(ValueError, match="reward-metric = 'w1'.*allowed: hellinger, l2, sliced-w2 or none"):
        ParallelEnv(reward_metric="w1")
    with pytest.raises(ValueError, match="obs-patch = '4' cells: an even patch has no centre cell"):
        ParallelEnv(obs_patch=4)
    with pytest.raises(ValueError, match="obs-radius = '-1' m: out of range"):
        ParallelEnv(obs_radius=-1)
    with pytest.raises(ValueError, match="reward-bins = 5x5: the bins must divide the grid's 64x64 cells"):
        ParallelEnv(reward_bins=5)
    with pytest.raises(ValueError, match="needs each robot's own estimate, which estimator 'kde' does not make"):
        ParallelEnv(obs_patch_source="own")
    with pytest.raises(ValueError, match="the actions are the law; leave controller unset"):
        ParallelEnv(controller="feedback")
    with pytest.raises(ValueError, match="give a finite max-speed"):
        ParallelEnv(max_speed="inf")
    with pytest.raises(ValueError, match="robots = '0'"):
        ParallelEnv(robots=0)
    with pytest.raises(ValueError, match="render_mode = 'human'"):
        ParallelEnv(render_mode="human")
    env = ParallelEnv(**SMALL)
    with pytest.raises(ValueError, match="seed = -3: allowed an integer 0 to 2"):
        env.reset(seed=-3)
    with pytest.raises(ValueError, match=r"reset: unknown option\(s\) \['simulations'\]"):
        env.reset(seed=1, options={"simulations": 2})
    with pytest.raises(ValueError, match="num_envs = 0"):
        VectorEnv(0, **SMALL)
    batch = VectorEnv(2, **SMALL)
    with pytest.raises(ResetNeeded, match="before reset"):
        batch.step(np.zeros((2, 48, 2)))
    batch.reset(seed=1)
    with pytest.raises(ValueError, match=r"VectorEnv.step: actions have shape \(48, 2\); expected \(2, 48, 2\)"):
        batch.step(np.zeros((48, 2)))
    bad = np.zeros((2, 48, 2))
    bad[1, 4, 0] = np.nan
    with pytest.raises(ValueError, match="simulation 1: step: the action of agent 'a_4'"):
        batch.step(bad)
    with pytest.raises(ValueError, match="unknown group 'c'"):
        batch.group_observations("c")
    # The environment's option names and the simulation's never collide.
    simulation_names = {p["name"] for p in sf.parameters()}
    assert not simulation_names & {o["name"] for o in sf.env.options()}


# --- batches -----------------------------------------------------------------------------------

def test_a_batch_steps_zero_copy_views_and_simulation_j_is_its_derived_seed():
    batch = VectorEnv(3, **SMALL)
    obs, infos = batch.reset(seed=11)
    assert obs.shape == (3, 48, batch.observation_layout["size"]) and obs.dtype == np.float32
    assert not obs.flags.writeable
    assert batch.observation_space.contains(obs) and batch.observation_space.shape == obs.shape
    assert list(infos["seed"]) == [derived_seed(11, j, 0) for j in range(3)]
    address = obs.__array_interface__["data"][0]
    single = ParallelEnv(**SMALL)
    single.reset(seed=11, options={"simulation": 2})
    rng = np.random.default_rng(3)
    for _ in range(4):
        actions = rng.uniform(-0.1, 0.1, (3, 48, 2))
        obs2, rewards, terminated, truncated, infos = batch.step(actions)
        s_obs, s_rewards, _, _ = single.step_arrays(actions[2])
        assert np.array_equal(obs2[2], s_obs) and np.array_equal(rewards[2], s_rewards)
    assert obs2.__array_interface__["data"][0] == address, "the same memory for the batch's life"
    assert rewards.shape == (3, 48) and terminated.dtype == bool and truncated.shape == (3,)
    assert batch.positions_hash(2) == single.positions_hash()


def test_ended_episodes_restart_themselves_with_the_next_seed():
    batch = VectorEnv(2, **dict(SMALL, episode_periods=2))
    batch.reset(seed=4)
    zeros = np.zeros((2, 48, 2))
    batch.step(zeros)
    last = batch.observations.copy()
    obs, _, _, truncated, infos = batch.step(zeros)
    assert truncated.all() and list(infos["episode"]) == [1, 1] and list(infos["episode_steps"]) == [0, 0]
    assert list(infos["seed"]) == [derived_seed(4, j, 1) for j in range(2)]
    single = ParallelEnv(**dict(SMALL, episode_periods=2))
    single.reset(seed=4, options={"simulation": 1})
    single.step_arrays(zeros[1])
    final, _, _, _ = single.step_arrays(zeros[1])
    assert np.array_equal(infos["final_observations"][1], final) and not np.array_equal(final, last[1])
    fresh, _ = single.reset()  # episode 1 of simulation 1
    assert np.array_equal(obs[1], np.stack([fresh[a] for a in single.possible_agents]))
    _, _, _, truncated, _ = batch.step(zeros)
    assert not truncated.any()


def test_mixed_robots_are_two_groups_with_their_own_spaces():
    env = ParallelEnv(scenario="mixed", robots=40, plant="ideal")
    assert set(env.groups) == {"a", "b"}
    n_a = len(env.groups["a"])
    assert env.groups["a"][0] == "a_0" and env.groups["b"][0] == "b_0" and n_a + len(env.groups["b"]) == 40
    assert env.observation_space("a_0") is not env.observation_space("b_0")
    assert env.observation_space("b_0") is env.observation_space("b_1")
    assert env.observation_layout["neighbour_features"] == 6
    env.reset(seed=1)
    assert env.robot_of_agent.shape == (40,) and sorted(env.robot_of_agent) == list(range(40))
    batch = VectorEnv(2, scenario="mixed", robots=40, plant="ideal")
    batch.reset(seed=1)
    view = batch.group_observations("b")
    assert view.shape == (2, 40 - n_a, batch.observation_layout["size"]) and np.shares_memory(view, batch.observations)


DETERMINISM = textwrap.dedent("""
    import hashlib, sys, numpy as np, swarmfield as sf
    batch = sf.VectorEnv(4, robots=64, plant=sys.argv[1], episode_periods=3)
    batch.reset(seed=int(sys.argv[2]))
    rng = np.random.default_rng(0)
    digest = hashlib.sha256()
    for _ in range(5):
        obs, rewards, _, _, infos = batch.step(rng.uniform(-0.2, 0.2, (4, 64, 2)))
        for a in (obs, rewards, infos["final_observations"], infos["seed"]):
            digest.update(a.tobytes())
    print(digest.hexdigest(), *(batch.positions_hash(j) for j in range(4)))
""")


@pytest.mark.parametrize("plant", ["ideal", "box2d"])
def test_a_batch_seed_gives_bitwise_the_same_trajectories_for_any_thread_count(plant):
    def run(threads, seed):
        env = dict(os.environ, SWARM_THREADS=str(threads))
        return subprocess.run([sys.executable, "-c", DETERMINISM, plant, str(seed)], env=env, check=True,
                              capture_output=True, text=True).stdout
    one = run(1, 8)
    assert one == run(2, 8) == run(3, 8)
    assert one != run(2, 9)


def test_box_protocol():
    box = Box(-1.0, 2.0, (3,), np.float32, seed=1)
    samples = [box.sample() for _ in range(50)]
    assert all(box.contains(s) and s.dtype == np.float32 for s in samples)
    assert not box.contains(np.array([0, 0, 3], np.float32)) and not box.contains(np.zeros(2, np.float32))
    assert not box.contains(np.zeros(3))  # float64 does not cast safely to float32
    assert Box(-1.0, 2.0, (3,)) == box and np.array_equal(Box(-1, 2, (3,), seed=4).sample(), Box(-1, 2, (3,), seed=4).sample())
    half = Box([0.0, -np.inf], [np.inf, np.inf], (2,))
    assert all(half.contains(half.sample()) for _ in range(20))
    assert parallel_env(**SMALL).max_num_agents == 48


def test_docs_learning_lists_every_option_with_its_default():
    import pathlib
    import re
    import tomllib
    page = (pathlib.Path(__file__).resolve().parents[2] / "docs" / "learning.md").read_text()
    table = page[page.index("| option | unit | default |"):].split("\n\n")[0]
    rows = dict(re.findall(r"^\| `([a-z-]+)` \|[^|]*\| ([^|]+) \|", table, flags=re.M))
    options = {o["name"]: o for o in sf.env.options()}
    assert set(rows) == set(options)
    for name, o in options.items():
        value, written = tomllib.loads("v = " + o["default"])["v"], rows[name].strip().strip("`")
        assert (written == value) if isinstance(value, str) else (float(written) == value), name


def test_a_batch_steps_with_the_gil_released():
    """Python runs on while a batch steps: with the GIL held, this thread would stall for the whole
    call (the longest gap between its loop's iterations would be most of the call's length)."""
    import threading
    import time
    batch = VectorEnv(8, **dict(SMALL, robots=256, episode_periods=1000))
    batch.reset(seed=1)
    actions = np.zeros((8, 256, 2))
    worker = threading.Thread(target=lambda: batch._vec._step_repeat(actions, 60))  # one C++ call, 60 steps
    begin = last = time.perf_counter()
    worker.start()
    gaps = []
    while worker.is_alive():
        now = time.perf_counter()
        gaps.append(now - last)
        last = now
    worker.join()
    total = time.perf_counter() - begin
    assert len(gaps) > 100 and max(gaps) < 0.5 * total, (len(gaps), max(gaps), total)
