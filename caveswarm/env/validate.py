"""The env's boundary: its options, `reset` seeds and actions, checked once, in one line each.

Every mistake is a `ConfigError` naming the argument, the value and what is allowed; nothing
is silently truncated, clipped or dropped:
- options: `tick_s` (None or a finite number of seconds > 0), `hold_s` (finite, > 0),
  `max_cycles`, `reward` (a `RewardConfig` or a dict of its finite number weights),
  `world_options` (a `WorldOptions` with sane fields), `overrides` (a dict of dotted names);
- `reset(seed=...)`: None or a whole number in [0, 2^63); `options` None or a dict;
- `step(actions)`: a dict whose keys are agents of the env (agents that have left may still
  be given, and are ignored, as PettingZoo's AEC conversion does); a discrete action is a
  whole number in [0, N_ACTIONS) (a Python or numpy integer, or a one-element integer
  array: a float such as 9.99 is refused, not truncated); a box action is three finite
  numbers in [-1, 1]. `None` gives no order.
An action that is valid but infeasible now is not an error: it is refused (the robot holds,
`infos[agent]["refused"]` is True), as docs/env.md describes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from numbers import Integral, Real
from typing import Any

import numpy as np

from caveswarm.errors import ConfigError
from caveswarm.inputs import SEED_RANGE
from caveswarm.sim.world import WorldOptions

DESCENT_MODES = ("drop_and_brake", "hover")
# A tick or a hold longer than a year is a unit mistake (ms for s), not a choice.
MAX_SECONDS = 365 * 24 * 3600.0


def _number(value: Any) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool | np.bool_)


def seconds(field: str, value: Any, allow_none: bool = False) -> float | None:
    """`value` as seconds in (0, MAX_SECONDS], or None where that is allowed."""
    if value is None and allow_none:
        return None
    if not (_number(value) and 0.0 < float(value) <= MAX_SECONDS):
        none = " (or None)" if allow_none else ""
        raise ConfigError(
            field, value, f"must be a number of seconds in (0, {MAX_SECONDS:g}]{none}"
        )
    return float(value)


def check_options(
    *,
    tick_s: Any,
    hold_s: Any,
    max_cycles: Any,
    reward: Any,
    world_options: Any,
    overrides: Any,
) -> None:
    """The constructor's options (see the module doc)."""
    seconds("tick_s", tick_s, allow_none=True)
    seconds("hold_s", hold_s)
    if isinstance(max_cycles, bool) or not isinstance(max_cycles, Integral) or max_cycles < 1:
        raise ConfigError("max_cycles", max_cycles, "must be a whole number >= 1")
    _reward(reward)
    if world_options is not None:
        check_world_options(world_options)
    check_overrides(overrides)


def check_overrides(overrides: Any) -> dict[str, Any]:
    """None or a mapping of dotted scenario field names, as a dict."""
    if overrides is None:
        return {}
    if not isinstance(overrides, Mapping):
        raise ConfigError("overrides", overrides, "must be a dict of dotted scenario fields")
    for key in overrides:
        if not isinstance(key, str) or not key:
            raise ConfigError("overrides", key, "keys must be dotted field names (strings)")
    return dict(overrides)


def _reward(reward: Any) -> None:
    from caveswarm.env.rewards import RewardConfig

    if reward is None or isinstance(reward, RewardConfig):
        return
    if not isinstance(reward, Mapping):
        raise ConfigError("reward", reward, "must be a RewardConfig, a dict of weights or None")
    known = {f.name for f in dataclasses.fields(RewardConfig)}
    for key, value in reward.items():
        if key not in known:
            raise ConfigError(f"reward.{key}", value, f"unknown weight; known: {sorted(known)}")
        if key == "share":
            continue  # RewardConfig names the allowed values
        if not (_number(value) and math.isfinite(float(value))):
            raise ConfigError(f"reward.{key}", value, "must be a finite number")


def check_world_options(opts: Any) -> WorldOptions:
    if not isinstance(opts, WorldOptions):
        raise ConfigError("world_options", opts, "must be a caveswarm.sim.world.WorldOptions")
    seconds("world_options.tick_s", opts.tick_s, allow_none=True)
    seconds("world_options.transport_step_s", opts.transport_step_s)
    seconds("world_options.idle_tick_s", opts.idle_tick_s)
    if opts.descent_mode not in DESCENT_MODES:
        raise ConfigError(
            "world_options.descent_mode", opts.descent_mode, f"must be one of {DESCENT_MODES}"
        )
    if not isinstance(opts.mid_course, bool):
        raise ConfigError("world_options.mid_course", opts.mid_course, "must be True or False")
    hop = opts.travel_hop_m
    if not (_number(hop) and 0.5 <= float(hop) <= 1000.0):
        raise ConfigError("world_options.travel_hop_m", hop, "must be a number in [0.5, 1000] m")
    return opts


def check_reset(seed: Any, options: Any) -> int | None:
    """The seed as an int (None stays None)."""
    if options is not None and not isinstance(options, Mapping):
        raise ConfigError("reset.options", options, "must be a dict or None")
    if seed is None:
        return None
    if isinstance(seed, bool | np.bool_) or not isinstance(seed, Integral):
        raise ConfigError("reset.seed", seed, f"must be {SEED_RANGE} or None")
    if not 0 <= int(seed) < 2**63:
        raise ConfigError("reset.seed", seed, f"must be {SEED_RANGE} or None")
    return int(seed)


def check_actions(
    actions: Any, agent_index: Mapping[str, int], action_type: str, n_actions: int
) -> None:
    """`ConfigError` on the first action that is not an action of this env (module doc)."""
    if not isinstance(actions, Mapping):
        raise ConfigError("actions", type(actions).__name__, "must be a dict {agent: action}")
    for agent, act in actions.items():
        if agent not in agent_index:
            raise ConfigError(
                "actions",
                agent,
                f"unknown agent; agents are robot_0 .. robot_{len(agent_index) - 1}",
            )
        if act is None:
            continue
        if action_type == "discrete":
            if type(act) is int and 0 <= act < n_actions:  # the common case, kept cheap
                continue
            _discrete(agent, act, n_actions)
        else:
            _box(agent, act)


def _discrete(agent: str, act: Any, n: int) -> None:
    value = act
    if isinstance(act, np.ndarray) and act.size == 1:
        value = act.reshape(-1)[0]
    ok = isinstance(value, Integral) and not isinstance(value, bool | np.bool_)
    if not (ok and 0 <= int(value) < n):
        raise ConfigError(
            f"actions[{agent!r}]", _show(act), f"must be a whole number in [0, {n - 1}] or None"
        )


def _box(agent: str, act: Any) -> None:
    try:
        a = np.asarray(act, dtype=np.float64)
    except (TypeError, ValueError):
        a = None
    if a is None or a.size != 3 or a.dtype.kind not in "fiu":
        raise ConfigError(f"actions[{agent!r}]", _show(act), "must be 3 numbers in [-1, 1]")
    if not np.isfinite(a).all():
        raise ConfigError(f"actions[{agent!r}]", _show(act), "must be finite (no NaN or inf)")
    if (np.abs(a) > 1.0).any():
        raise ConfigError(f"actions[{agent!r}]", _show(act), "must be 3 numbers in [-1, 1]")


def _show(act: Any) -> Any:
    return act.tolist() if isinstance(act, np.ndarray) else act
