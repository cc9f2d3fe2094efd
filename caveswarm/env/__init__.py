"""PettingZoo environments over the caveswarm World (see docs/env.md).

    from caveswarm.env import parallel_env, env, make
    penv = parallel_env("paper_250m_11")            # a named variant
    penv = parallel_env("paper_250m", team__n_robots=5, max_cycles=500)  # scenario + overrides
    aec = env("mars")                                # the AEC version (parallel_to_aec)
    penv = make("caveswarm/moon-v0")                 # by registered id
    import pettingzoo; pettingzoo.make("parallel", "caveswarm/paper_1km_36-v0")

Keyword arguments that are not options of `CaveswarmParallelEnv` are dotted scenario overrides
with "__" for the dots (`team__n_robots=5` is {"team.n_robots": 5}).

PettingZoo 1.27 has a registry (`pettingzoo.register` / `pettingzoo.make(env_type, id)`);
importing this package registers every variant as "caveswarm/<variant>-v0" for both the "aec"
and "parallel" types. Gymnasium's registry is single-agent only, so it is not used.
"""

from __future__ import annotations

import functools
import inspect
from typing import Any

from pettingzoo.utils.conversions import parallel_to_aec

from caveswarm.config import Scenario
from caveswarm.env.parallel import CaveswarmParallelEnv
from caveswarm.env.rewards import RewardConfig
from caveswarm.env.validate import check_overrides
from caveswarm.errors import ConfigError

# Variants: base scenario, dotted overrides, env options. Team sizes count the two bases, as
# the paper (and `team.n_robots`) does: "paper_250m_11" has 9 mobile robots (agents).
VARIANTS: dict[str, tuple[str, dict[str, Any], dict[str, Any]]] = {
    "paper_250m_11": ("paper_250m", {"team.n_robots": 11}, {}),
    "paper_1km_36": ("paper_1km", {"team.n_robots": 36}, {}),
    "mars": ("mars_pavonis", {"team.n_robots": 11}, {}),
    "moon": ("moon_marius", {"team.n_robots": 11}, {}),
    # Small and learnable (docs/env.md): a 60 m straight tube, 3 mobile robots, a 30 min
    # mission, and an imaging reward that pays before the data is home.
    "straight_60m_5": (
        "paper_250m",
        {"cave.length_m": 60.0, "team.n_robots": 5, "mission.time_limit_s": 1800.0},
        {
            "max_cycles": 200,
            "reward": {"imaged": 0.5, "delivered": 1.0, "fuel_per_kg": 0.0, "lost_robot": 0.0},
        },
    ),
}
_ENV_OPTIONS = set(inspect.signature(CaveswarmParallelEnv.__init__).parameters) - {"self"}


def _split(kwargs: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    opts, overrides = {}, check_overrides(kwargs.pop("overrides", None))
    for k, v in kwargs.items():
        if k in _ENV_OPTIONS:
            opts[k] = v
        else:
            overrides[k.replace("__", ".")] = v
    return opts, overrides


def parallel_env(scenario: str | Scenario = "paper_250m_11", **kwargs: Any) -> CaveswarmParallelEnv:
    """A `ParallelEnv` for a variant name, a scenario name/path, or a `Scenario`."""
    opts, overrides = _split(kwargs)
    name = None
    if isinstance(scenario, str) and scenario in VARIANTS:
        name = scenario
        base, v_over, v_opts = VARIANTS[scenario]
        overrides = {**v_over, **overrides}
        opts = {**v_opts, **opts}
        scenario = base
    opts.setdefault("name", f"caveswarm_{name}_v0" if name else "caveswarm_v0")
    return CaveswarmParallelEnv(scenario, overrides=overrides or None, **opts)


def env(scenario: str | Scenario = "paper_250m_11", **kwargs: Any):
    """The AEC version, through PettingZoo's `parallel_to_aec`."""
    return parallel_to_aec(parallel_env(scenario, **kwargs))


def make(name: str, parallel: bool = True, **kwargs: Any):
    """An env by id "caveswarm/<variant>-v0" (or just "<variant>")."""
    variant = name.removeprefix("caveswarm/").removesuffix("-v0")
    if variant not in VARIANTS:
        raise ConfigError("env", name, f"must be one of {', '.join(registered_ids())}")
    return (parallel_env if parallel else env)(variant, **kwargs)


def registered_ids() -> list[str]:
    return [f"caveswarm/{v}-v0" for v in VARIANTS]


def _register() -> None:
    import pettingzoo

    if not hasattr(pettingzoo, "register"):  # PettingZoo < 1.27 has no registry: use make()
        return
    for v in VARIANTS:
        env_id = f"caveswarm/{v}-v0"
        if env_id not in pettingzoo.parallel_registry:
            pettingzoo.register("parallel", env_id, functools.partial(parallel_env, v))
            pettingzoo.register("aec", env_id, functools.partial(env, v))


_register()

__all__ = [
    "VARIANTS",
    "CaveswarmParallelEnv",
    "RewardConfig",
    "env",
    "make",
    "parallel_env",
    "registered_ids",
]
