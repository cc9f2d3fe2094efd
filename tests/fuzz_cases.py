"""Bad inputs for fuzzing the boundary: CLI calls, scenario files and sweep files, each built
from a random source so that hypothesis (tests/test_fuzz_boundary.py) and the campaign script
(scripts/fuzz_boundary.py) draw from the same catalogue.

Every input drawn here holds at least one value the boundary must refuse (mixed with values
that may be valid), so the contract is the same for all: exit status 2, one line on stderr, no
traceback, no usage block, and no file left in the folder the call ran in.

A source is any object with `choice(seq)`, `random()` and `randint(a, b)` (random.Random, or
`HypothesisSource` over hypothesis' `data.draw`).
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path
from typing import Any, Protocol

REPO = Path(__file__).resolve().parent.parent
LONG = "n" * 300
# TOML literals no numeric scenario field accepts (every one is bounded above -1 or below inf,
# and types are strict).
NUMBER_BAD = ["-1", "nan", "inf", "-inf", '"12"', "true", "[1]", "{ a = 1 }", "-1e308"]
TEXT_BAD = ["5", "true", "[1]", "{ a = 1 }", "1.5"]
BOOL_BAD = ["1", '"yes"', "[true]", "0.0"]
ENCODINGS = ["utf-16", "utf-16-be", "latin-1-accent", "binary", "truncated-utf8"]


class Source(Protocol):
    def choice(self, seq: Any) -> Any: ...
    def random(self) -> float: ...
    def randint(self, a: int, b: int) -> int: ...


class HypothesisSource:
    """A `Source` drawing from hypothesis, so that failures shrink."""

    def __init__(self, data: Any):
        from hypothesis import strategies as st

        self.data, self.st = data, st

    def choice(self, seq: Any) -> Any:
        return self.data.draw(self.st.sampled_from(list(seq)))

    def random(self) -> float:
        return self.data.draw(self.st.floats(0.0, 1.0, exclude_max=True))

    def randint(self, a: int, b: int) -> int:
        return self.data.draw(self.st.integers(a, b))


def junk(src: Source) -> str:
    """A value that is usually not what any option wants."""
    return src.choice([
        "", " ", "-1", "0", "nan", "inf", "-inf", "1e999", "1e-300", "3.5", "x", "--", "-",
        str(2**63), str(-(2**64)), "None", "[]", "{}", "true", "'", '"', "\\", "é", "\x7f",
        "a=b", "../..", "/proc", "/dev/null", LONG,
    ])  # fmt: skip


# --- CLI calls ---------------------------------------------------------------------------------
# Per command: positional arguments (valid ones; `BAD_POSITIONAL` has bad ones), and per option
# values that are refused (bad) and values that may be valid (maybe). Each call gets one bad.
SEEDS_BAD = ["-1", str(2**63), "3.5", "x", "1e3"]
OUT_FILE_BAD = ["/proc/x", LONG, "missing/x", "", "sub/"]
COMMANDS: dict[str, dict[str, Any]] = {
    "generate": {
        "args": [],
        "bad": {
            "--seed": SEEDS_BAD,
            "--length": ["-5", "nan", "inf", "0", "1e9", "x"],
            "--width": ["0", "-1", "nan", "1e9"],
            "--n-branches": ["-1", "1.5", "201"],
            "--preset": ["nope", ""],
            "--body": ["venus", ""],
            "--ring-vertices": ["3", "1e3"],
            "--station-step": ["0", "100", "nan"],
            "--grade": ["1", "-nan"],
            "-o": [*(p + ".glb" for p in OUT_FILE_BAD[:3]), "x.txt", "", "/proc/x.glb"],
            "--preview": ["/proc/x.png", LONG + ".png", "x.gif", ""],
        },
        "maybe": {
            "--seed": ["0", "7"],
            "--length": ["60", "100"],
            "--preset": ["paper", "moon_marius"],
        },
    },
    "relays": {
        "args": [],
        "bad": {
            "--seed": SEEDS_BAD,
            "--range": ["0", "-1", "nan", "1e-300", "1e300", "inf"],
            "--length": ["-5", "nan", "0", "x"],
            "--cave": ["", " ", "nothere.glb", "/proc"],
            "--format": ["xml", ""],
            "--preset": ["nope"],
        },
        "maybe": {"--seed": ["0"], "--range": ["30", "10"], "--format": ["json", "csv"]},
    },
    "simulate": {
        "args": ["paper_250m"],
        "bad": {
            "--seed": SEEDS_BAD,
            "--policy": ["nope", ""],
            "--set": [
                "x",
                "=1",
                "cave.length_m=-5",
                "team.n_robots=2",
                "seed=false",
                "nope.x=1",
                "cave.nope=1",
                "mission.resolution_mm2_per_px=0.1",
                "radio.buffer_bytes=1e23",
                "team.robot.radius_m=10",
                "cave.station_step_m=[1]",
                "team.propellant_kg=5.0",
                "faults.rockfalls=[{t_s=1, station_m=-1e9}]",
                "mission.time_limit_s=1e300",
                "radio.range_m=1e-300",
                "camera.in_flight=1",
                "name=5",
            ],
            "--out": ["/proc/x", LONG, "missing/x", ""],
        },
        "maybe": {
            "--seed": ["0", "3"],
            "--policy": ["frontier", "random"],
            "--quiet": [None],
            "--no-animation": [None],
        },  # fmt: skip
    },
    "table4": {
        "args": [],
        "bad": {
            "--lengths": ["0", "-5", "x", "1 mi", ""],
            "--resolutions": ["0", "x", "5km", "-1"],
            "--format": ["xml"],
            "--model": ["nope", ""],
            "--workers": ["0", "-1", "x"],
            "--plot": ["/proc/x.png", "x.txt", LONG + ".png", "missing/x.png"],
            "--seed": SEEDS_BAD,
            "--set": ["cave.length_m=-5", "x", "team.n_robots=2"],
        },
        "maybe": {
            "--lengths": ["250"],
            "--resolutions": ["5,10"],
            "--format": ["csv"],
            "--simulate": [None],
            "--model": ["paper_fit"],
        },  # fmt: skip
    },
    "propellants": {
        "args": [],
        "bad": {
            "--body": ["venus", "-1", "nan", "0", "inf"],
            "--propellant-kg": ["-1", "nan", "5", "x", "inf"],
        },  # fmt: skip
        "maybe": {"--body": ["mars", "moon", "3.71"], "--propellant-kg": ["0.2"]},
    },
    "figures": {
        "args": [],
        "bad": {"--out": ["/proc/f", LONG, "missing/f", "afile"], "--only": ["nope", ""]},
        "maybe": {},
    },
    "sweep": {
        "args": ["SWEEP"],
        "bad": {
            "--workers": ["0", "-1", "x"],
            "--backend": ["nope", ""],
            "--limit": ["-1", "x"],
            "--address": ["ray://nowhere:1"],
            "--run": ["x", "a:b", "no.such.module:f", ":f"],
            "--db": ["/proc/x.db", LONG + ".db", "missing/x.db", "afolder"],
        },
        "maybe": {"--quiet": [None], "--workers": ["1"], "--limit": ["1"]},
    },
    "report": {
        "args": ["missing.db"],
        "bad": {
            "--table": ["nope"],
            "--format": ["xml"],
            "-o": ["/proc/x", LONG, "afolder"],
            "--plot": ["x.txt", "/proc/x.png", LONG + ".png"],
            "--group-by": ["nope"],
        },  # fmt: skip
        "maybe": {"--format": ["csv", "json"], "--failures": [None]},
    },
}
BAD_POSITIONAL = {
    "simulate": ["nothere.toml", "", "/proc", ".", "afolder", "afile"],
    "sweep": ["nothere.toml", "", "afolder", "afile"],
    "report": ["missing.db", "afile", "afolder", "/proc", ""],
}
SWEEP_OK = 'base = "paper_250m"\nseeds = 1\n[vary]\nmission.resolution_mm2_per_px = [5, 10]\n'


def setup_folder(folder: Path) -> None:
    """What every call's folder holds before it: a valid sweep file, a text file that is not a
    database or scenario (`afile`) and an empty folder (`afolder`)."""
    (folder / "SWEEP").write_text(SWEEP_OK)
    (folder / "afile").write_text("not a scenario, not a database\n")
    (folder / "afolder").mkdir()


def cli_call(src: Source) -> list[str]:
    """argv of one bad call (see the module doc)."""
    cmd = src.choice(sorted(COMMANDS))
    spec = COMMANDS[cmd]
    args = list(spec["args"])
    bad_positional = cmd in BAD_POSITIONAL and src.random() < 0.25
    if bad_positional:
        args = [src.choice(BAD_POSITIONAL[cmd])]
    give_bad = not bad_positional or src.random() < 0.5
    bad_opt = src.choice(sorted(spec["bad"])) if give_bad else None
    groups: list[list[str]] = []
    for _ in range(src.randint(0, 3)):  # values that may be valid, before and after
        pool = spec["maybe"] if spec["maybe"] and src.random() < 0.7 else spec["bad"]
        # Not the bad option again, unless it repeats (--set): click keeps the last value.
        names = sorted(o for o in pool if o != bad_opt or o == "--set")
        if names:
            opt = src.choice(names)
            value = src.choice(pool[opt]) if src.random() < 0.8 else junk(src)
            groups.append([opt] if value is None else [opt, value])
    if bad_opt is not None:
        groups.insert(src.randint(0, len(groups)), [bad_opt, src.choice(spec["bad"][bad_opt])])
    opts = [a for g in groups for a in g]
    if src.random() < 0.1:  # an option no command has, or a value missing at the end
        opts.append(src.choice(["--no-such-option", "--seed", "-z"]))
    return [cmd, *args, *opts]


# --- scenario and sweep files ------------------------------------------------------------------
def _toml(value: Any) -> str | None:
    """A TOML literal of a plain value (None: no TOML form, the key is left out)."""
    if value is None:
        return None
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return ("nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")) if not \
            math.isfinite(value) else repr(value)  # fmt: skip
    if isinstance(value, int | str):
        return json.dumps(value) if isinstance(value, str) else str(value)
    if isinstance(value, list):
        items = [_toml(v) for v in value]
        return "[" + ", ".join(i for i in items if i is not None) + "]"
    if isinstance(value, dict):
        items = [(k, _toml(v)) for k, v in value.items()]
        return "{ " + ", ".join(f"{json.dumps(k)} = {v}" for k, v in items if v is not None) + " }"
    raise TypeError(type(value))


def _leaves(d: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out = []
    for k, v in d.items():
        if isinstance(v, dict) and v and k not in ("params", "policy_params"):
            out += _leaves(v, f"{prefix}{k}.")
        else:
            out.append((f"{prefix}{k}", v))
    return out


def dotted_toml(items: list[tuple[str, str]]) -> str:
    """`key = literal` lines; dotted keys quoted part by part so any key survives."""
    lines = []
    for key, lit in items:
        quoted = ".".join(json.dumps(p) if not p.isidentifier() else p for p in key.split("."))
        lines.append(f"{quoted} = {lit}")
    return "\n".join(lines) + "\n"


def base_scenario_items(name: str = "paper_250m") -> list[tuple[str, Any]]:
    from caveswarm.config import Scenario

    sc = Scenario.load(REPO / "scenarios" / f"{name}.toml")
    return [(k, v) for k, v in _leaves(sc.model_dump()) if v is not None]


def _bad_for(value: Any, src: Source) -> str:
    if isinstance(value, bool):
        pool = BOOL_BAD
    elif isinstance(value, int | float):
        pool = NUMBER_BAD
    elif isinstance(value, str):
        pool = TEXT_BAD
    else:
        pool = ["5", '"x"', "true", "[[1]]", "{ t_s = -1 }"]
    # Not the value it has: `inf` is bad for most fields but is the default of the MTBFs.
    return src.choice([lit for lit in pool if lit != _toml(value)])


def scenario_text(src: Source, items: list[tuple[str, Any]]) -> str:
    """A scenario (dotted keys) with one field refused: a bad value, an unknown key or bad TOML."""
    kind = src.choice(["value", "value", "value", "unknown", "syntax"])
    out = [(k, _toml(v)) for k, v in items]
    out = [(k, v) for k, v in out if v is not None]
    if kind == "value":
        i = src.randint(0, len(out) - 1)
        out[i] = (out[i][0], _bad_for(dict(items)[out[i][0]], src))
    elif kind == "unknown":
        section = src.choice(["", "team.", "radio.", "camera.", "mission.", "faults.", "cave."])
        out.insert(src.randint(0, len(out)), (f"{section}no_such_field", "1"))
    text = dotted_toml(out)
    if kind == "syntax":
        cut = src.randint(1, max(1, len(text) - 1))
        text = text[:cut] + src.choice(["= =", "[", '"', "\n[[x]\n", "\x00"]) + text[cut:]
    return text


VARY_FIELDS = ["cave.length_m", "team.propellant_kg", "team.n_robots",
               "mission.resolution_mm2_per_px", "radio.range_m", "seed_x"]  # fmt: skip


def sweep_text(src: Source) -> str:
    """A sweep file with one mistake in it (see caveswarm/sweep/grid.py for the format)."""
    parts = {"base": '"paper_250m"', "seeds": "1",
             "vary": {"mission.resolution_mm2_per_px": "[5, 10]"}}  # fmt: skip
    kind = src.choice(["seeds", "vary", "vary_value", "base", "metrics", "unknown", "run", "zip"])
    if kind == "seeds":
        parts["seeds"] = src.choice(["0", "-1", "1.5", "true", "[]", "[1, 1]", '"x"', "100001",
                                     "[-1]", "[1.5]"])  # fmt: skip
    elif kind == "vary":
        parts["vary"] = {src.choice(["cave.length_m", "team.n_robots", "seed", "nope.x"]):
                         src.choice(["5", "[]", "[1, 1]", '"x"', "{ a = 1 }"])}  # fmt: skip
    elif kind == "vary_value":
        field = src.choice(VARY_FIELDS)
        parts["vary"] = {field: f"[{src.choice(['5.0', '100'])}, {src.choice(NUMBER_BAD)}]"}
    elif kind == "base":
        parts["base"] = src.choice(['"nothere"', "5", "[1]", '{ team = { n_robots = 2 } }',
                                    '{ cave = { length_m = -5 } }', '""'])  # fmt: skip
    elif kind == "metrics":
        parts["metrics"] = src.choice(["[]", '"x"', "[1]", '["a", "a"]'])
    elif kind == "unknown":
        parts["bogus"] = "1"
    elif kind == "run":
        parts["run"] = src.choice(['"x"', '"a:b:c"', '"no_such_module_x:f"', '""', "5"])
    else:
        parts["zip"] = {"mission.resolution_mm2_per_px": "[5, 10]", "cave.length_m": "[250]"}
    lines = [f"{k} = {v}" for k, v in parts.items() if not isinstance(v, dict)]
    for table in ("vary", "zip"):
        if table in parts:
            lines.append(f"[{table}]")
            lines += [f"{k} = {v}" for k, v in parts[table].items()]
    return "\n".join(lines) + "\n"


def encode(text: str, src: Source) -> bytes:
    """`text` as UTF-8 (often), or in an encoding the boundary refuses."""
    how = src.choice(["utf-8"] * 3 + ["utf-8-bom"] + ENCODINGS)
    if how == "utf-8":
        return text.encode()
    if how == "utf-8-bom":
        return b"\xef\xbb\xbf" + text.encode()
    if how == "latin-1-accent":
        return ('name = "Grotte d\'\xe9t\xe9"\n' + text).encode("latin-1")
    if how == "binary":
        return bytes(src.randint(0, 255) for _ in range(64)) + b"\xff\xfe\x00"
    if how == "truncated-utf8":
        return text.encode() + "é".encode()[:1]
    return text.encode(how)


def always_refused(data: bytes) -> bool:
    """Whether the boundary must refuse this file whatever its content (an encoding it does
    not read): used to skip the UTF-8 text check of files that were re-encoded."""
    try:
        tomllib.loads(data.decode("utf-8-sig"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError):
        return True
    return False
