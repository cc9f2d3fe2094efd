"""Sweep files: a base scenario, parameters to vary, seeds and metrics, expanded into runs.

A sweep file is TOML::

    name = "table4"                          # optional (default: the file's stem)
    description = "the paper's Table 4"      # optional
    run = "caveswarm.missions:run_mission"    # optional: any importable module:function
    base = "paper_1km"                       # a scenario file (relative to this file) or name,
    seeds = 3                                # replicates: a count (0, 1, 2) or a list of seeds
    metrics = ["time_s", "delivered_fraction"]   # optional: what to record (default: all)

    [base]                                   # ...or an inline scenario table instead of a file,
    cave.preset = "paper"                    # or both: `base.file` plus fields over it

    [vary]                                   # the grid: every combination of these
    cave.length_m = [250, 500, 1000, 2000]
    mission.resolution_mm2_per_px = [5, 10, 20, 30, 50, 80]

    [zip]                                    # zipped lists (equal lengths), crossed with the grid
    "faults.losses" = [[], [{robot = 0, t_s = 600.0}]]
    mission.time_limit_s = [7200.0, 7200.0]

Keys are dotted scenario fields, quoted or not (TOML turns ``cave.length_m`` into a nested table;
we flatten it back). Several zip groups can be given as ``[[zip]]`` tables. Every run is a resolved
`Scenario`; its key is a hash of the resolved scenario, so the same run has the same key in any
sweep, order or process, which is what makes resume work.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from caveswarm.config import SCENARIO_DIR, Scenario
from caveswarm.errors import ConfigError
from caveswarm.inputs import read_text

DEFAULT_RUN = "caveswarm.missions:run_mission"
TOP_KEYS = ("name", "description", "run", "base", "seeds", "metrics", "vary", "zip")
MAX_RUNS = 1_000_000


@dataclass(frozen=True)
class Run:
    """One run of a sweep: its stable key, the parameters set by the sweep, and the scenario.

    `scenario` is the resolved scenario as a plain dict (`Scenario.model_dump()`), which is what
    workers receive and what the key hashes.
    """

    key: str
    index: int
    params: dict[str, Any]
    seed: int
    scenario: dict[str, Any]


@dataclass(frozen=True)
class Sweep:
    """A validated sweep definition. `runs()` expands it; `definition()` is what the store keeps."""

    name: str
    description: str
    run: str
    base: dict[str, Any]
    vary: dict[str, list[Any]]
    zips: list[dict[str, list[Any]]]
    seeds: list[int]
    metrics: list[str] | None
    source: str = ""
    path: str | None = None
    _runs: list[Run] = field(default_factory=list, repr=False, compare=False)

    @property
    def params(self) -> list[str]:
        """Names of the parameters the sweep sets, in file order (seed not included)."""
        names = list(self.vary)
        for group in self.zips:
            names.extend(group)
        return names

    def runs(self) -> list[Run]:
        """Every run, in a stable order: grid (file order, last key fastest), zip, seeds."""
        if not self._runs:
            self._runs.extend(_expand(self))
        return self._runs

    def definition(self) -> dict[str, Any]:
        """A JSON-able description of the whole sweep, base scenario resolved."""
        return {
            "name": self.name,
            "description": self.description,
            "run": self.run,
            "base": self.base,
            "vary": self.vary,
            "zip": self.zips,
            "seeds": self.seeds,
            "metrics": self.metrics,
            "path": self.path,
            "source": self.source,
        }


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file; any mistake is a `ConfigError` naming the field."""
    path = Path(path)
    text = read_text(path, "sweep", "sweep file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("sweep", str(path), f"is not valid TOML ({exc})") from None
    return sweep_from_dict(
        data, name=path.stem, root=path.resolve().parent, source=text, path=str(path)
    )


def sweep_from_dict(
    data: Mapping[str, Any],
    name: str = "sweep",
    root: Path | None = None,
    source: str = "",
    path: str | None = None,
) -> Sweep:
    """Validate a sweep given as a mapping (a parsed TOML file). `root`: where `base` files are
    looked up first (the sweep file's folder); then `scenarios/` by name."""
    for key in data:
        if key not in TOP_KEYS:
            raise ConfigError(key, data[key], f"unknown field; known: {', '.join(TOP_KEYS)}")
    name = _string(data, "name", name)
    description = _string(data, "description", "")
    run = check_target(_string(data, "run", DEFAULT_RUN))
    base = _base(data.get("base", {}), root)
    seeds = _seeds(data.get("seeds", 1))
    metrics = _metrics(data.get("metrics"))
    vary = _param_table("vary", data.get("vary", {}))
    zips = _zip_groups(data.get("zip", []))
    seen: dict[str, str] = {}
    for where, table in [("vary", vary), *(("zip", z) for z in zips)]:
        for key in table:
            if key == "seed":
                raise ConfigError(f"{where}.seed", table[key], "set replicates with `seeds`")
            if key in seen:
                raise ConfigError(f"{where}.{key}", table[key], f"already set in {seen[key]}")
            seen[key] = where
    n_runs = (
        math.prod(len(v) for v in vary.values())
        * math.prod(len(next(iter(z.values()))) for z in zips)
        * len(seeds)
    )
    if n_runs > MAX_RUNS:
        raise ConfigError("vary", f"{n_runs} runs", f"a sweep may have at most {MAX_RUNS} runs")
    sweep = Sweep(
        name=name,
        description=description,
        run=run,
        base=base,
        vary=vary,
        zips=zips,
        seeds=seeds,
        metrics=metrics,
        source=source,
        path=path,
    )
    sweep.runs()  # expand now: every run's scenario is validated before anything is started
    return sweep


def check_target(run: str, field_name: str = "run") -> str:
    """`run` if it has the shape "package.module:function" (importing it is the runner's job)."""
    module, _, func = run.partition(":")
    dotted = all(p.isidentifier() for p in module.split("."))
    if not (module and func and dotted and func.isidentifier()):
        raise ConfigError(field_name, run, 'must be "package.module:function"')
    return run


def with_run(sweep: Sweep, run: str) -> Sweep:
    """The same runs (and keys) through another run function. Another function returns other
    metrics, so the sweep's `metrics` list is dropped: every metric it returns is recorded."""
    return dataclasses.replace(sweep, run=check_target(run, "--run"), metrics=None)


def run_key(scenario: Mapping[str, Any]) -> str:
    """Stable key of a resolved scenario dict: sha256 of its canonical JSON, 16 hex digits.

    Whole floats hash as integers, so ``length_m = 500`` and ``500.0`` are the same run.
    """
    blob = json.dumps(_canonical(scenario), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def apply_overrides(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of a raw scenario mapping with dotted overrides set (sections created)."""
    data = json.loads(json.dumps(base))
    for dotted, value in overrides.items():
        keys = dotted.split(".")
        node = data
        for i, key in enumerate(keys[:-1]):
            nxt = node.setdefault(key, {})
            if not isinstance(nxt, dict):
                raise ConfigError(dotted, value, f"{'.'.join(keys[: i + 1])} is not a section")
            node = nxt
        node[keys[-1]] = value
    return data


# --- validation helpers ----------------------------------------------------------------------
def _string(data: Mapping[str, Any], key: str, default: str) -> str:
    value = data.get(key, default)
    if not isinstance(value, str) or (key in ("name", "run") and not value.strip()):
        raise ConfigError(key, value, "must be a non-empty string")
    return value


def _base(value: Any, root: Path | None) -> dict[str, Any]:
    """The base scenario as a raw mapping: a file/name, an inline table, or `file` plus fields."""
    if isinstance(value, str):
        value = {"file": value}
    if not isinstance(value, dict):
        raise ConfigError("base", value, "must be a scenario file name or a scenario table")
    inline = dict(value)
    file = inline.pop("file", None)
    raw: dict[str, Any] = {}
    if file is not None:
        if not isinstance(file, str):
            raise ConfigError("base.file", file, "must be a path or a scenario name")
        path = _find_scenario(file, root)
        try:
            raw = tomllib.loads(read_text(path, "base.file", "scenario file"))
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError("base.file", str(path), f"is not valid TOML ({exc})") from None
    raw = _deep_merge(raw, inline)
    try:
        Scenario.from_dict(raw)
    except ConfigError as exc:
        raise ConfigError(f"base.{exc.field}", exc.value, exc.allowed) from None
    return raw


def _find_scenario(file: str, root: Path | None) -> Path:
    candidates = []
    p = Path(file)
    if root is not None and not p.is_absolute():
        candidates.append(root / p)
    candidates.append(p)
    if not p.suffix:
        candidates.append(SCENARIO_DIR / f"{file}.toml")
    for c in candidates:
        if c.is_file():
            return c
    names = ", ".join(sorted(s.stem for s in SCENARIO_DIR.glob("*.toml")))
    raise ConfigError("base.file", file, f"no such file; scenario names: {names}")


def _deep_merge(a: dict[str, Any], b: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(a)
    for k, v in b.items():
        out[k] = (
            _deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
        )
    return out


def _seeds(value: Any) -> list[int]:
    if isinstance(value, bool):
        raise ConfigError("seeds", value, "must be a count >= 1 or a list of seeds")
    if isinstance(value, int):
        if not 1 <= value <= 100_000:
            raise ConfigError("seeds", value, "a count of replicates must be in [1, 100000]")
        return list(range(value))
    if isinstance(value, list) and value:
        for s in value:
            if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < 2**63:
                raise ConfigError("seeds", value, "each seed must be a whole number in [0, 2^63)")
        if len(set(value)) != len(value):
            raise ConfigError("seeds", value, "seeds must be distinct")
        return list(value)
    raise ConfigError("seeds", value, "must be a count >= 1 or a non-empty list of seeds")


def _metrics(value: Any) -> list[str] | None:
    if value is None:
        return None
    if not isinstance(value, list) or not value or not all(isinstance(m, str) and m for m in value):
        raise ConfigError("metrics", value, "must be a non-empty list of metric names")
    if len(set(value)) != len(value):
        raise ConfigError("metrics", value, "metric names must be distinct")
    return list(value)


def _flatten(table: Mapping[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _flatten(value, dotted + ".")
        else:
            yield dotted, value


def _param_table(where: str, table: Any, distinct: bool = True) -> dict[str, list[Any]]:
    if not isinstance(table, dict):
        raise ConfigError(where, table, "must be a table of dotted scenario fields = [values]")
    out: dict[str, list[Any]] = {}
    for key, values in _flatten(table):
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}.{key}", values, "must be a non-empty list of values")
        if distinct and len(set(map(_blob, values))) != len(values):
            raise ConfigError(f"{where}.{key}", values, "values must be distinct")
        out[key] = values
    return out


def _zip_groups(value: Any) -> list[dict[str, list[Any]]]:
    groups = value if isinstance(value, list) else [value]
    out = []
    for i, group in enumerate(groups):
        where = "zip" if isinstance(value, dict) else f"zip.{i}"
        # A zipped list may repeat a value (250 m at two resolutions); its rows may not.
        table = _param_table(where, group, distinct=False)
        if not table:
            continue
        lengths = {k: len(v) for k, v in table.items()}
        if len(set(lengths.values())) > 1:
            raise ConfigError(where, lengths, "zipped lists must all have the same length")
        rows = [_blob(list(row)) for row in zip(*table.values(), strict=True)]
        if len(set(rows)) != len(rows):
            raise ConfigError(where, table, "zipped rows must be distinct")
        out.append(table)
    return out


def _blob(value: Any) -> str:
    return json.dumps(_canonical(value), sort_keys=True)


def _canonical(value: Any) -> Any:
    if isinstance(value, float) and value.is_integer():
        return int(value)
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_canonical(v) for v in value]
    return value


# --- expansion ---------------------------------------------------------------------------------
def _points(sweep: Sweep) -> Iterator[dict[str, Any]]:
    grid_keys = list(sweep.vary)
    grid = itertools.product(*(sweep.vary[k] for k in grid_keys))
    zipped = [list(zip(*g.values(), strict=True)) for g in sweep.zips]
    for values in grid:
        point = dict(zip(grid_keys, values, strict=True))
        for combo in itertools.product(*zipped):
            p = dict(point)
            for group, row in zip(sweep.zips, combo, strict=True):
                p.update(zip(group, row, strict=True))
            yield p


def _where(sweep: Sweep, field_name: str) -> str:
    """The sweep field to blame for a scenario error on `field_name` (e.g. ``vary.cave.x``)."""
    for key in sorted(sweep.params, key=len, reverse=True):
        if field_name == key or field_name.startswith(key + "."):
            section = "vary" if key in sweep.vary else "zip"
            return f"{section}.{field_name}"
    return f"base.{field_name}"


def _expand(sweep: Sweep) -> list[Run]:
    runs: list[Run] = []
    keys: dict[str, int] = {}
    for point in _points(sweep):
        for seed in sweep.seeds:
            try:
                raw = apply_overrides(sweep.base, {**point, "seed": seed})
                scenario = Scenario.from_dict(raw).model_dump()
            except ConfigError as exc:
                # Named by run, so one bad combination of a large grid can be found.
                what = " ".join(f"{k}={v!r}" for k, v in point.items())
                raise ConfigError(
                    _where(sweep, exc.field), exc.value,
                    f"{exc.allowed} (in run {len(runs)}: {what + ' ' if what else ''}seed={seed})",
                ) from None  # fmt: skip
            key = run_key(scenario)
            if key in keys:
                raise ConfigError(
                    "vary",
                    point,
                    f"run {len(runs)} resolves to the same scenario as run "
                    f"{keys[key]}: every combination must differ",
                )
            keys[key] = len(runs)
            runs.append(Run(key=key, index=len(runs), params=point, seed=seed, scenario=scenario))
    return runs
