"""The jobs of a sweep: one per grid point (family x setting x seed) and stage, each a ``clare``
command line, named by a key that hashes everything that determines its result.

A job's key is the sha256 of its stage, its command's options, the content of its task files,
its seed and the key of the job whose model it uses; a finished job is found again by its key
(``OUT/jobs/NAME/result.json``), so a sweep resumed after an interruption, or re-run with one more
seed, runs only what is new or changed.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from clare.sweep.spec import Resources, SpecError, SweepSpec, Value

#: the command-line module of each stage (clare.commands.*)
MODULES = {"distill": "distill", "verify": "verify", "export": "export",
           "train-policy": "train_policy"}


@dataclass(frozen=True)
class Job:
    key: str
    name: str  # family-setting-sSEED-stage, readable; the directory is name + key[:8]
    stage: str
    family: str
    setting: str
    seed: int
    argv: tuple[str, ...]  # after ``clare STAGE``
    workdir: str
    needs: str | None  # key of the job whose model this one uses
    resources: Resources

    def to_dict(self) -> dict[str, Any]:
        return {"key": self.key, "name": self.name, "stage": self.stage, "family": self.family,
                "setting": self.setting, "seed": self.seed, "argv": list(self.argv),
                "workdir": self.workdir, "needs": self.needs,
                "resources": {"cpus": self.resources.cpus, "gpus": self.resources.gpus}}


def _flags(parser: argparse.ArgumentParser, options: dict[str, Value]) -> list[str]:
    """``--name value`` for each option, as the command's parser spells it."""
    by_flag = parser._option_string_actions  # every spelling, hidden aliases included
    out: list[str] = []
    for name, value in options.items():
        action = by_flag.get(f"--{name}")
        if action is None:
            raise KeyError(name)
        if isinstance(action, argparse.BooleanOptionalAction):
            out.append(f"--{name}" if value else f"--no-{name}")
        elif action.nargs == 0:  # store_true / store_false
            if not isinstance(value, bool):
                raise ValueError(f"--{name} is a flag: true or false")
            if value:
                out.append(f"--{name}")
        elif isinstance(value, list):
            out += [f"--{name}", *map(str, value)]
        else:
            if isinstance(value, bool):
                raise ValueError(f"--{name} takes a value, not true/false")
            out += [f"--{name}", str(value)]
    return out


class _Raise(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise ValueError(message)


def parser_of(stage: str) -> argparse.ArgumentParser:
    import importlib

    mod = importlib.import_module(f"clare.commands.{MODULES[stage]}")
    p = _Raise(prog=f"clare {stage}", add_help=False)
    mod.add_arguments(p)
    return p


def check_options(spec: SweepSpec, where: Any) -> None:
    """Every stage's options, in every setting, through the command's own parser."""
    for setting in spec.settings:
        for stage in spec.stages:
            opts = spec.stage_options(setting, stage)
            parser = parser_of(stage)
            try:
                argv = _flags(parser, opts)
                parser.parse_args(_placeholders(stage) + argv)
            except KeyError as err:
                name = err.args[0]
                at = _origin(spec, setting, stage, name)
                raise SpecError(f"{where(*at)}: clare {stage} has no option --{name}",
                                hint=f"see `clare {stage} --help`") from None
            except ValueError as err:
                raise SpecError(f"{where(*_table(spec, setting, stage))}: clare {stage}: {err}",
                                hint=f"see `clare {stage} --help`") from None


def _table(spec: SweepSpec, setting: str, stage: str) -> tuple[str, ...]:
    if stage in spec.settings.get(setting, {}):
        return ("settings", setting, stage)
    return (stage,)


def _origin(spec: SweepSpec, setting: str, stage: str, name: str) -> tuple[str, ...]:
    table = _table(spec, setting, stage)
    raw = spec.settings.get(setting, {}).get(stage, {}) if table[0] == "settings" else \
        spec.options.get(stage, {})
    if name not in raw:
        table = (stage,)
    return (*table, name) if "_" not in name else table


def _placeholders(stage: str) -> list[str]:
    return {"distill": ["T.clare", "-o", "M"], "verify": ["M"], "export": ["M", "-o", "B"],
            "train-policy": ["S", "--task", "T", "--tracker", "M", "-o", "P"]}[stage]


def _digest(paths: tuple[str, ...]) -> str:
    h = hashlib.sha256()
    for p in paths:
        h.update(Path(p).read_bytes())
    return h.hexdigest()


def plan(spec: SweepSpec, out: str | Path) -> list[Job]:
    """Every job of the spec, dependencies before the jobs that need them."""
    out = Path(out).resolve()
    jobs: list[Job] = []
    parsers = {s: parser_of(s) for s in spec.stages}
    for fam in spec.families:
        tasks = _digest(fam.tasks)
        for setting in spec.settings:
            for seed in spec.seeds:
                model_key = model_dir = None
                for stage in spec.stages:
                    opts = spec.stage_options(setting, stage)
                    flags = _flags(parsers[stage], opts)
                    body = {"stage": stage, "flags": flags, "tasks": tasks, "seed": seed,
                            "needs": model_key,
                            "scenario": fam.scenario if stage == "train-policy" else None}
                    key = hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()
                    name = f"{fam.name}-{setting}-s{seed}-{stage}"
                    workdir = out / "jobs" / f"{name}-{key[:8]}"
                    if stage == "distill":
                        argv = [*fam.tasks, "-o", str(workdir / "model"), "--seed", str(seed),
                                "--json", "-q", *flags]
                    elif stage == "verify":
                        argv = [str(model_dir), "--certificate", str(workdir / "certificate.json"),
                                "--seed", str(seed), "--json", *flags]
                    elif stage == "export":
                        argv = [str(model_dir), "-o", str(workdir / "bundle"), "--seed",
                                str(seed), "--force", "--json", "--no-certificate", *flags]
                    else:
                        argv = [str(fam.scenario), "--task", *fam.tasks, "--tracker",
                                str(model_dir), "-o", str(workdir / "policy"), "--seed",
                                str(seed), "--quiet", *flags]
                    res = spec.resources.get(stage, Resources())
                    if opts.get("device") == "cuda" and res.gpus == 0:
                        res = Resources(res.cpus, 1.0)  # a job that wants a GPU requests one
                    jobs.append(Job(key, name, stage, fam.name, setting, seed, tuple(argv),
                                    str(workdir), model_key if stage != "distill" else None, res))
                    if stage == "distill":
                        model_key, model_dir = key, workdir / "model"
    return jobs
