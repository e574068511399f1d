"""A sweep's spec file (TOML): the grid of seeds x task families x settings, and the stages.

::

    seeds = [0, 1, 2]
    stages = ["distill", "verify"]          # run per grid point, in this order

    [families]
    ctf = ["../examples/tasks/flag_return.clare", "../examples/tasks/flag_defend.clare"]
    four_flags = { tasks = ["../examples/tasks/four_flags_*.clare"], scenario = "four_flags" }

    [distill]                               # options of `clare distill` (long names)
    budget = 60

    [verify]
    depth = 4

    [settings.small.distill]                # an axis of named settings; each overrides options
    decoder-hidden = 64

    [resources.train-policy]                # Ray resources per job of a stage
    gpus = 1

Task paths are relative to the spec file (globs allowed). Options are checked against the
command's own argument parser when the spec is read, so a misspelt option or a bad value is
reported as ``SPEC:line:col`` before any job starts. See docs/sweep.md.
"""

from __future__ import annotations

import glob
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from clare.errors import ClareError

#: the commands a sweep runs, in dependency order (each needs the model of ``distill``).
STAGES = ("distill", "verify", "export", "train-policy")
#: options a sweep sets itself (per job), never taken from the spec.
RESERVED = {"output", "seed", "json", "quiet", "task", "tracker", "certificate", "force",
            "resume", "restart"}
Value = bool | int | float | str | list


class SpecError(ClareError):
    """A sweep spec cannot be used; the message starts with ``FILE:line:col``."""

    exit_code = 2


@dataclass(frozen=True)
class Family:
    """A task family: its task files (absolute), and the scenario train-policy runs on."""

    name: str
    tasks: tuple[str, ...]
    scenario: str | None = None


@dataclass(frozen=True)
class Resources:
    cpus: float = 1.0
    gpus: float = 0.0


@dataclass(frozen=True)
class SweepSpec:
    path: str
    seeds: tuple[int, ...]
    stages: tuple[str, ...]
    families: tuple[Family, ...]
    #: stage -> option -> value (the spec's stage tables)
    options: dict[str, dict[str, Value]] = field(default_factory=dict)
    #: setting name -> stage -> option -> value; one setting "default" when none is given
    settings: dict[str, dict[str, dict[str, Value]]] = field(default_factory=dict)
    resources: dict[str, Resources] = field(default_factory=dict)

    def stage_options(self, setting: str, stage: str) -> dict[str, Value]:
        return {**self.options.get(stage, {}), **self.settings.get(setting, {}).get(stage, {})}


class _Where:
    """file:line:col of a key path in the TOML text (tomllib reports no positions of values)."""

    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.lines = text.splitlines()

    def __call__(self, *keys: str) -> str:
        table: tuple[str, ...] = ()
        best = (1, 1)
        want = tuple(k for k in keys)
        for i, line in enumerate(self.lines, 1):
            s = line.strip()
            m = re.match(r"^\[\[?\s*([^\]]+?)\s*\]\]?", s)
            if m:
                table = tuple(p.strip().strip('"') for p in m.group(1).split("."))
                if table == want:
                    return f"{self.path}:{i}:{line.index('[') + 1}"
                continue
            k = re.match(r"^([A-Za-z0-9_\-\"' .]+?)\s*=", s)
            if not k:
                continue
            full = table + tuple(p.strip().strip("\"'") for p in k.group(1).split("."))
            if full == want:
                return f"{self.path}:{i}:{line.index(s[0]) + 1}"
            if want[: len(full)] == full and len(full) > 0:  # an inline table holds the key
                best = (i, line.index(s[0]) + 1)
            elif table and want[: len(table)] == table and best == (1, 1):
                best = (i, 1)
        return f"{self.path}:{best[0]}:{best[1]}"


def load(path: str | Path) -> SweepSpec:
    """Read and check a spec file (module docstring)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise SpecError(f"{path}: cannot read the spec ({err})") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        msg = str(err)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        where = f"{path}:{m.group(1)}:{m.group(2)}" if m else str(path)
        raise SpecError(f"{where}: not valid TOML: {re.sub(r' ?[(]at line.*', '', msg)}",
                        hint="docs/sweep.md shows a spec") from None
    return parse(doc, path, _Where(path, text))


def parse(doc: dict[str, Any], path: Path, where: _Where | None = None) -> SweepSpec:
    where = where or _Where(path, "")
    base = path.parent
    known = {"seeds", "stages", "families", "settings", "resources", *STAGES}
    for key in doc:
        if key not in known:
            raise SpecError(f"{where(key)}: unknown key {key!r}",
                            hint=f"a spec has {', '.join(sorted(known))}")
    seeds = doc.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds or not all(
            isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds):
        raise SpecError(f"{where('seeds')}: seeds must be a non-empty list of integers >= 0")
    if len(set(seeds)) != len(seeds):
        raise SpecError(f"{where('seeds')}: seeds repeat")
    stages = doc.get("stages", [s for s in STAGES if s in doc] or ["distill"])
    if not isinstance(stages, list) or not stages or not all(isinstance(s, str) for s in stages):
        raise SpecError(f"{where('stages')}: stages must be a non-empty list of names")
    for s in stages:
        if s not in STAGES:
            raise SpecError(f"{where('stages')}: unknown stage {s!r}",
                            hint=f"stages are {', '.join(STAGES)}")
    if len(set(stages)) != len(stages):
        raise SpecError(f"{where('stages')}: a stage repeats")
    if "distill" not in stages:
        raise SpecError(f"{where('stages')}: {stages[0]} needs the model of distill",
                        hint='stages = ["distill", ...]')
    stages = sorted(stages, key=STAGES.index)

    fams = doc.get("families")
    if not isinstance(fams, dict) or not fams:
        raise SpecError(f"{where('families')}: a spec needs a [families] table of task files",
                        hint='e.g. [families]\\nctf = ["tasks/a.clare", "tasks/b.clare"]')
    families = []
    for name, value in fams.items():
        if not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*", name):
            raise SpecError(f"{where('families', name)}: family name {name!r}: use letters, "
                            "digits, '_', '-', '.'")
        scenario = None
        if isinstance(value, dict):
            extra = set(value) - {"tasks", "scenario"}
            if extra:
                raise SpecError(f"{where('families', name)}: unknown key {sorted(extra)[0]!r} "
                                "in a family", hint="a family has tasks and scenario")
            scenario = value.get("scenario")
            if scenario is not None and not isinstance(scenario, str):
                raise SpecError(f"{where('families', name, 'scenario')}: scenario must be a "
                                "string")
            value = value.get("tasks")
        if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
            raise SpecError(f"{where('families', name)}: family {name!r} needs a non-empty "
                            "list of task files")
        files: list[str] = []
        for pattern in value:
            p = Path(pattern) if Path(pattern).is_absolute() else base / pattern
            hits = sorted(glob.glob(str(p))) if glob.has_magic(pattern) else (
                [str(p)] if p.is_file() else [])
            if not hits:
                raise SpecError(f"{where('families', name)}: no task file {pattern!r} "
                                f"(relative to {base})")
            files += [str(Path(h).resolve()) for h in hits]
        if "train-policy" in stages and scenario is None:
            raise SpecError(f"{where('families', name)}: train-policy needs the family's "
                            "scenario", hint=f'{name} = {{ tasks = [...], scenario = "..." }}')
        families.append(Family(name, tuple(dict.fromkeys(files)), scenario))

    options = {}
    for stage in STAGES:
        if stage in doc:
            if stage not in stages:
                raise SpecError(f"{where(stage)}: options for {stage}, which is not in stages")
            options[stage] = _options(doc[stage], stage, where, (stage,))
    settings: dict[str, dict[str, dict[str, Value]]] = {}
    raw = doc.get("settings", {})
    if not isinstance(raw, dict):
        raise SpecError(f"{where('settings')}: settings must be a table of named settings")
    for name, table in raw.items():
        if not isinstance(table, dict):
            raise SpecError(f"{where('settings', name)}: setting {name!r} must be a table of "
                            "stage tables", hint=f"[settings.{name}.distill]")
        if not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*", name):
            raise SpecError(f"{where('settings', name)}: setting name {name!r}: use letters, "
                            "digits, '_', '-', '.'")
        settings[name] = {}
        for stage, opts in table.items():
            if stage not in stages:
                raise SpecError(f"{where('settings', name, stage)}: {stage!r} is not a stage "
                                "of this sweep", hint=f"stages: {', '.join(stages)}")
            settings[name][stage] = _options(opts, stage, where, ("settings", name, stage))
    if not settings:
        settings = {"default": {}}
    resources = {}
    raw = doc.get("resources", {})
    if not isinstance(raw, dict):
        raise SpecError(f"{where('resources')}: resources must be a table of stage tables")
    for stage, table in raw.items():
        if stage not in STAGES or not isinstance(table, dict) or set(table) - {"cpus", "gpus"}:
            raise SpecError(f"{where('resources', stage)}: expected [resources.STAGE] with "
                            "cpus and/or gpus", hint=f"stages: {', '.join(STAGES)}")
        for k, v in table.items():
            if isinstance(v, bool) or not isinstance(v, int | float) or v < 0:
                raise SpecError(f"{where('resources', stage, k)}: {k} must be a number >= 0")
        resources[stage] = Resources(float(table.get("cpus", 1)), float(table.get("gpus", 0)))
    spec = SweepSpec(str(path), tuple(seeds), tuple(stages), tuple(families), options,
                     settings, resources)
    from clare.sweep.jobs import check_options

    check_options(spec, where)
    return spec


def _options(table: Any, stage: str, where: _Where, at: tuple[str, ...]) -> dict[str, Value]:
    if not isinstance(table, dict):
        raise SpecError(f"{where(*at)}: [{'.'.join(at)}] must be a table of options")
    out: dict[str, Value] = {}
    for key, value in table.items():
        name = key.replace("_", "-")
        if name in RESERVED:
            raise SpecError(f"{where(*at, key)}: the sweep sets --{name} itself")
        if isinstance(value, dict) or (isinstance(value, list) and not all(
                isinstance(v, str | int | float) and not isinstance(v, bool) for v in value)):
            raise SpecError(f"{where(*at, key)}: option {key!r} must be a string, number, "
                            "boolean or a list of strings/numbers")
        out[name] = value
    return out
