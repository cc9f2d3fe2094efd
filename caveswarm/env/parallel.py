"""`CaveswarmParallelEnv`: the World as a PettingZoo `ParallelEnv`.

Agents are the mobile robots, "robot_0" .. "robot_{N-1}" (the World's rows; the two bases are
fixed nodes, not agents). One `step` is one decision epoch of the World's event clock: the orders
of the free robots start, the clock jumps to the next moment a robot is free again (or by
`tick_s` with a fixed tick), and the team is observed. Busy robots may only `hold` (the World
ignores orders to them). `infos[agent]` holds numbers only (TorchRL turns every info into a
tensor): `t_s` (mission clock, s), `dt_s` (s this step took), `refused` (the action was
not carried out: infeasible for a free robot, which holds instead, or anything but hold for a
busy one, which carries on), `needs_decision` (the agent's next action matters: it is free
and has more than one feasible action; every other agent's action is a hold, whatever is
sent), `status` (0 stowed, 1 active, 2 failed), `mission_complete`,
`delivered_fraction`, `reward_<term>` (the weighted terms of the team reward) and, with
discrete actions, `action_mask` (int8).

Terminations: a robot that fails terminates that step (it is in all five dicts, then leaves
`agents`); every agent terminates when the mission completes. Truncation: the mission's time
limit, or `max_cycles` env steps.

Seeding: `reset(seed=s)` rebuilds the World with scenario seed `s` (its own named random
streams; no global random state). The cave stays the variant's (generated from the scenario's
own seed) unless `vary_cave=True`, in which case the cave is generated from `s` too. Caves and a
pristine World per (scenario, cave seed, options) are cached per process, so a reset costs a
`World.fresh` (new mission state over the template's cave and map geometry), not a cave
generation.
"""

from __future__ import annotations

import copy
import os
import warnings
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from caveswarm.config import Scenario
from caveswarm.env import spaces as sp
from caveswarm.env import validate
from caveswarm.env.observer import CaveBins, Observer
from caveswarm.env.rewards import REWARD_TERMS, RewardConfig, RewardTracker, disconnected_count
from caveswarm.errors import ConfigError
from caveswarm.sim.actions import Actions
from caveswarm.sim.world import FAILED, STATUS_NAMES, World, WorldOptions, build_cave

_TEMPLATE_CACHE: dict[tuple, tuple[World, CaveBins]] = {}
_TEMPLATE_CACHE_MAX = 8


def _template(scenario: Scenario, options: WorldOptions) -> tuple[World, CaveBins]:
    """A pristine World (and its bins) for this scenario, built once per process."""
    key = (scenario.model_dump_json(), repr(options))
    if key not in _TEMPLATE_CACHE:
        if len(_TEMPLATE_CACHE) >= _TEMPLATE_CACHE_MAX:
            _TEMPLATE_CACHE.pop(next(iter(_TEMPLATE_CACHE)))
        world = World(scenario, cave=build_cave(scenario), options=options)
        _TEMPLATE_CACHE[key] = (world, CaveBins.build(world))
    return _TEMPLATE_CACHE[key]


def resolve_scenario(scenario: Scenario | str, overrides: dict[str, Any] | None) -> Scenario:
    if isinstance(scenario, str):
        scenario = Scenario.load(scenario)
    if not isinstance(scenario, Scenario):
        raise ConfigError("scenario", type(scenario).__name__, "must be a Scenario or a name")
    return scenario.with_overrides(overrides) if overrides else scenario


class CaveswarmParallelEnv(ParallelEnv):
    """The caveswarm team as a PettingZoo ParallelEnv (see the module doc and docs/env.md).

    Args:
        scenario: a `Scenario`, or a scenario name/path (`Scenario.load`).
        overrides: dotted scenario overrides, e.g. {"team.n_robots": 5}.
        max_cycles: env steps before truncation.
        render_mode: None, "rgb_array", "ansi" or "human".
        action_type: "discrete" (macro-actions with a mask) or "box" (continuous hop).
        dict_obs: observations as {"observation", "action_mask"} (discrete only).
        tick_s: fixed tick (s) instead of one step per decision epoch.
        world_options: other `WorldOptions` (its `tick_s` is overridden by `tick_s`).
        reward: `RewardConfig` or a dict of its weights.
        hold_s: duration of the hold action (s).
        vary_cave: generate the cave from the reset seed too (slower resets).
        exact_masks: plan every hop action for the mask (honest; slower) or only the chosen
            one (fast; infeasible choices are still refused and reported).
    """

    metadata = {
        "name": "caveswarm_v0",
        "render_modes": ["rgb_array", "human", "ansi"],
        "render_fps": 4,
        "is_parallelizable": True,
    }

    def __init__(self, scenario: Scenario | str = "paper_250m", *,
                 overrides: dict[str, Any] | None = None, max_cycles: int = 2000,
                 render_mode: str | None = None, action_type: str = "discrete",
                 dict_obs: bool = False, tick_s: float | None = None,
                 world_options: WorldOptions | None = None,
                 reward: RewardConfig | dict | None = None, hold_s: float = 10.0,
                 vary_cave: bool = False, exact_masks: bool = True,
                 name: str | None = None):  # fmt: skip
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            modes = self.metadata["render_modes"]
            raise ConfigError("render_mode", render_mode, f"must be one of {modes} or None")
        if action_type not in ("discrete", "box"):
            raise ConfigError("action_type", action_type, "must be 'discrete' or 'box'")
        if dict_obs and action_type != "discrete":
            raise ConfigError("dict_obs", dict_obs, "the action mask needs discrete actions")
        validate.check_options(tick_s=tick_s, hold_s=hold_s, max_cycles=max_cycles, reward=reward,
                               world_options=world_options, overrides=overrides)  # fmt: skip
        self.scenario = resolve_scenario(scenario, overrides)
        opts = world_options or WorldOptions()
        if tick_s is not None:
            opts = WorldOptions(**{**opts.__dict__, "tick_s": float(tick_s)})
        self.world_options = opts
        self.max_cycles = max_cycles
        self.render_mode = render_mode
        self.action_type = action_type
        self.dict_obs = dict_obs
        self.reward_config = RewardConfig.of(reward)
        self.hold_s = float(hold_s)
        self.vary_cave = vary_cave
        self.exact_masks = exact_masks
        if name:
            self.metadata = {**self.metadata, "name": name}

        template, _ = _template(self.scenario, opts)
        n = template.n
        self.possible_agents = [f"robot_{i}" for i in range(n)]
        self.agent_index = {a: i for i, a in enumerate(self.possible_agents)}
        box = sp.observation_box()
        if dict_obs:
            obs_space = spaces.Dict({
                "observation": box,
                "action_mask": spaces.Box(0, 1, (sp.N_ACTIONS,), np.int8),
            })  # fmt: skip
        else:
            obs_space = box
        act_space = sp.discrete_action_space() if action_type == "discrete" else \
            sp.box_action_space()  # fmt: skip
        # One object per agent, returned by every call (PettingZoo's API wants them stable).
        self.observation_spaces = {a: copy.deepcopy(obs_space) for a in self.possible_agents}
        self.action_spaces = {a: copy.deepcopy(act_space) for a in self.possible_agents}
        self.state_space = spaces.Box(np.tile(sp.OBS_LOW, n), np.tile(sp.OBS_HIGH, n),
                                      dtype=np.float32)  # fmt: skip
        self.agents: list[str] = []
        self.world: World | None = None
        self._seed_rng: np.random.Generator | None = None
        self._fig = None

    # -- spaces ----------------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]

    # -- episode ---------------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None):
        seed = validate.check_reset(seed, options)
        if seed is not None:
            self._seed_rng = np.random.default_rng(int(seed))
            world_seed = int(seed)
        elif self._seed_rng is None:
            self._seed_rng = np.random.default_rng(self.scenario.seed)
            world_seed = self.scenario.seed
        else:
            world_seed = int(self._seed_rng.integers(0, 2**62))
        scenario = self.scenario
        if self.vary_cave and world_seed != scenario.seed:
            scenario = scenario.model_copy(update={"seed": world_seed})
        template, bins = _template(scenario, self.world_options)
        self.world = template.fresh(world_seed)
        self.observer = Observer(
            self.world, self.hold_s, float(sp.HOP_DELTA_M.max()), self.exact_masks, bins
        )
        self.rewards_tracker = RewardTracker(self.reward_config)
        self.rewards_tracker.reset(self.world, self.observer.imaged_area_m2)
        self.agents = list(self.possible_agents)
        self.cycles = 0
        self._mask, self._targets = self.observer.masks(self.world)
        self._obs = self.observer.observe(self.world)
        alive = [self.agent_index[a] for a in self.agents]
        infos = self._infos(alive, np.zeros(self.world.n, bool), 0.0, {})
        obs = self._agents_obs(alive)
        if self.render_mode == "human":
            self.render()
        return obs, infos

    def step(self, actions: dict[str, Any]):
        """Apply one action per agent (agents left out, or not free, give no new order)."""
        if self.world is None:
            raise ConfigError("env", "step", "call reset() before step()")
        validate.check_actions(actions, self.agent_index, self.action_type, sp.N_ACTIONS)
        if not self.agents:
            return {}, {}, {}, {}, {}
        n = self.world.n
        alive = [self.agent_index[a] for a in self.agents]
        live = set(self.agents)  # not `a in self.agents`: a list scan per agent
        if self.action_type == "discrete":
            choice = np.full(n, -1, np.int64)
            for a, act in actions.items():
                if act is not None and a in live:
                    # Plain ints (what samplers mostly give) need no array round trip.
                    choice[self.agent_index[a]] = act if type(act) is int else \
                        int(np.asarray(act).reshape(-1)[0])  # fmt: skip
            bad = (choice >= sp.N_ACTIONS) | (choice < -1)
            choice[bad] = sp.HOLD
            orders, refused = self.observer.decode_discrete(self.world, choice, self._mask,
                                                            self._targets)  # fmt: skip
            refused |= bad
        else:
            a_arr = np.zeros((n, 3))
            given = np.zeros(n, bool)
            for a, act in actions.items():
                if act is not None and a in live:
                    i = self.agent_index[a]
                    a_arr[i] = np.asarray(act, np.float64).reshape(3)
                    given[i] = True
            orders, refused = self.observer.decode_box(self.world, a_arr, given)
        return self._advance(orders, refused, alive)

    def step_world(self, orders: Actions):
        """Step with raw World orders (`Actions`, e.g. from a scripted `Policy`): the same
        bookkeeping, rewards and observations as `step`, nothing masked or refused here."""
        if self.world is None:
            raise ConfigError("env", "step_world", "call reset() before step_world()")
        if not self.agents:
            return {}, {}, {}, {}, {}
        alive = [self.agent_index[a] for a in self.agents]
        return self._advance(orders, np.zeros(self.world.n, bool), alive)

    def _world_step(self, orders: Actions) -> tuple[float, dict, np.ndarray, bool, bool]:
        """Step the World once and bring up to date what follows from it (observer, reward
        tracker, the next masks; not the observations). Returns the team reward and its terms,
        the robots that failed in the step, and whether the mission completed or ran out of
        time (the time limit or `max_cycles`). The decision-level envs step through this too."""
        world = self.world
        failed_before = world.status == FAILED
        self.events = world.step(orders)
        self.cycles += 1
        self.observer.refresh(world)
        team, terms = self.rewards_tracker.step(world, self.observer.imaged_area_m2,
                                                disconnected_count(world))  # fmt: skip
        newly_failed = (world.status == FAILED) & ~failed_before
        complete = bool(world.done and world.outcome == "complete")
        out_of_time = bool((world.done and not complete) or self.cycles >= self.max_cycles)
        if not (world.done or out_of_time):  # the next decision's mask (none after the end)
            self._mask, self._targets = self.observer.masks(world)
        else:
            self._mask = np.zeros_like(self._mask)
            self._mask[:, sp.HOLD] = 1
        return team, terms, newly_failed, complete, out_of_time

    def _advance(self, orders: Actions, refused: np.ndarray, alive: list[int]):
        world = self.world
        t0 = world.t
        team, terms, newly_failed, complete, out_of_time = self._world_step(orders)
        per_agent = self.rewards_tracker.shares(team, len(alive))
        self._obs = self.observer.observe(world)
        dt = world.t - t0
        info = self._infos(alive, refused, dt, terms)
        obs = self._agents_obs(alive)
        names = [self.possible_agents[i] for i in alive]
        reward = float(per_agent)
        rew = dict.fromkeys(names, reward)
        failed = newly_failed.tolist()
        term = {a: failed[i] or complete for a, i in zip(names, alive, strict=True)}
        trunc = {a: out_of_time and not term[a] for a in names}
        self.agents = [a for a in self.agents if not (term[a] or trunc[a])]
        if self.render_mode == "human":
            self.render()
        return obs, rew, term, trunc, info

    def _agents_obs(self, agents: list[int]) -> dict[str, Any]:
        """The observations of `agents` (indices) by name: each agent its own row of one
        fresh copy (callers may change theirs; the env's arrays stay as they are)."""
        rows = list(self._obs.copy())
        if self.dict_obs:
            masks = list(self._mask.copy())
            return {self.possible_agents[i]: {"observation": rows[i], "action_mask": masks[i]}
                    for i in agents}  # fmt: skip
        return {self.possible_agents[i]: rows[i] for i in agents}

    def _infos(self, agents: list[int], refused: np.ndarray, dt_s: float, terms: dict
               ) -> dict[str, dict]:
        """Per-agent infos: the team's figures (the same for all) plus each agent's own."""
        # Numbers and arrays only, the same keys every step: TorchRL builds its info spec from
        # the first infos and converts every value to a tensor.
        # "refused" and "status" first (placeholders here): each agent's dict is a copy of this
        # one with its own two values, half the cost of building 36 dicts key by key.
        team = {
            "refused": False,
            "status": 0,
            "needs_decision": False,
            "t_s": float(self.world.t),
            "dt_s": float(dt_s),
            "mission_complete": bool(self.world.outcome == "complete"),
            "delivered_fraction": float(self.world.delivered_fraction),
        }
        for k in REWARD_TERMS:
            team[f"reward_{k}"] = float(terms.get(k, 0.0))
        status = self.world.status.tolist()
        refused = refused.tolist()
        names = self.possible_agents
        # With discrete actions, the masks: rows of one fresh copy, each agent's its own
        # (callers may change theirs), at one copy instead of one per agent.
        masks = list(self._mask.copy()) if self.action_type == "discrete" else None
        choice = self.needs_decision().tolist()
        out = {}
        for i in agents:
            info = out[names[i]] = team.copy()
            info["refused"] = bool(refused[i])
            info["status"] = status[i]
            info["needs_decision"] = choice[i]
            if masks is not None:
                info["action_mask"] = masks[i]
        return out

    def needs_decision(self) -> np.ndarray:
        """(N,) bool: robots whose next action matters (free, with a choice: more than one
        feasible discrete action; with box actions, free). None after the episode's end."""
        if self.world.done or self.cycles >= self.max_cycles:
            return np.zeros(self.world.n, bool)
        if self.action_type == "discrete":
            return self._mask.sum(axis=1) > 1
        return self.world.free & (self.world.status != FAILED)

    def state(self) -> np.ndarray:
        """All robots' observation vectors, concatenated in `possible_agents` order (float32)."""
        if self.world is None:
            return np.zeros(self.state_space.shape, np.float32)
        return self._obs.reshape(-1).copy()

    # -- rendering -------------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            warnings.warn("render() called with render_mode=None", stacklevel=2)
            return None
        if self.world is None:
            return None if self.render_mode == "human" else self._blank()
        if self.render_mode == "ansi":
            return self._render_ansi()
        img = self._render_rgb()
        if self.render_mode == "rgb_array":
            return img
        self._show(img)
        return None

    def _blank(self):
        return "" if self.render_mode == "ansi" else np.zeros((180, 360, 3), np.uint8)

    def _render_ansi(self) -> str:
        w, ob = self.world, self.observer
        conn = w.connected()
        lines = [f"t={w.t:9.1f} s  delivered={w.delivered_fraction:6.1%}  "
                 f"outcome={w.outcome or 'running'}"]  # fmt: skip
        for i in range(w.n):
            lines.append(
                f"robot_{i:<3d} {STATUS_NAMES[int(w.status[i])]:7s} "
                f"passage={int(ob.passage[i])} station={ob.station[i]:8.2f} m "
                f"fuel={w.fuel_kg[i]:6.3f} kg busy={max(w.busy_until[i] - w.t, 0):7.1f} s "
                f"{'linked' if conn[i] else 'cut-off'}"
            )
        return "\n".join(lines)

    def _render_rgb(self) -> np.ndarray:
        """Plan view (x, y) over a long section (x, z): passages, robots, radio links."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.collections import LineCollection
        from matplotlib.figure import Figure

        w = self.world
        if self._fig is None:
            self._fig = Figure(figsize=(6, 3), dpi=60)
            FigureCanvasAgg(self._fig)
        fig = self._fig
        fig.clear()
        top, side = fig.subplots(2, 1, sharex=True)
        nodes = w.node_positions
        links, _ = w.links()
        colour = np.array(["tab:gray", "tab:blue", "tab:red"])[w.status]
        for ax, (a, b) in ((top, (0, 1)), (side, (0, 2))):
            ax.add_collection(LineCollection([p.points[:, [a, b]] for p in w.cave.passages],
                                             colors="0.7", linewidths=1))  # fmt: skip
            if links.n_links:
                ax.add_collection(LineCollection(nodes[links.pairs][:, :, [a, b]],
                                                 colors="tab:green", linewidths=0.5))  # fmt: skip
            ax.scatter(nodes[:2, a], nodes[:2, b], c="k", s=12, marker="s")
            ax.scatter(w.pos[:, a], w.pos[:, b], c=colour, s=10)
            ax.autoscale_view()
            ax.tick_params(labelsize=6)
        top.set_title(f"t = {w.t:.0f} s, delivered {w.delivered_fraction:.1%}", fontsize=7)
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy()

    def _show(self, img: np.ndarray) -> None:
        """Show a frame in a matplotlib window if there is a display; else warn once."""
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            if not getattr(self, "_warned_display", False):
                warnings.warn("render_mode='human' needs a display; frames are not shown",
                              stacklevel=3)  # fmt: skip
                self._warned_display = True
            return
        import matplotlib.pyplot as plt

        if getattr(self, "_human_ax", None) is None:
            self._human_ax = plt.figure().gca()
        self._human_ax.clear()
        self._human_ax.imshow(img)
        plt.pause(1.0 / self.metadata["render_fps"])

    def close(self) -> None:
        self._fig = None
        if getattr(self, "_human_ax", None) is not None:
            import matplotlib.pyplot as plt

            plt.close(self._human_ax.figure)
            self._human_ax = None
