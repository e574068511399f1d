"""Mutation testing with mutmut: one module at a time, against the tests of that module.

For each module named (default: all of TARGETS), the repository's ``clare/``, ``tests/``,
``examples/``, ``benchmarks/`` (tests/automata loads the benchmark's generators) and
``pyproject.toml`` are copied to a scratch directory, a ``[tool.mutmut]``
section that mutates only that module and runs only its tests is appended to the copy's
pyproject.toml (the real one is never touched), and ``mutmut run`` runs there. Printed per
module: killed / total and the score; written to ``--out`` (default ``runs/mutation``): one
``<module>.txt`` per module with every surviving mutant's diff, and ``scores.json``.

Not part of CI (minutes per module on 2 cores). Needs ``pip install -e '.[test,dev]'``::

    python benchmarks/mutation.py clare/policy/metrics.py clare/verify/certificate.py
    python benchmarks/mutation.py --list
    python benchmarks/mutation.py --rerun-survivors clare/verify/certificate.py  # after new tests
    python benchmarks/mutation.py clare/verify/extract.py \
        --mutants benchmarks/mutation_samples/clare.verify.extract.py.txt   # a random sample

A score counts killed and timed-out mutants over all mutants (mutmut's own definition);
docs/benchmarks.md, *Mutation testing*, lists the measured scores and why each survivor is
equivalent or harmless.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: module -> the tests that exercise it (mutmut runs only the tests that reach a mutant)
TARGETS: dict[str, list[str]] = {
    # metrics.py: its own hand-built-episode tests (test_runner.py simulates VMAS per mutant)
    "clare/policy/metrics.py": ["tests/policy/test_metrics.py"],
    "clare/verify/certificate.py": ["tests/verify/test_certificate.py"],
    "clare/automata/canonical.py": ["tests/automata/test_canonical.py"],
    "clare/automata/equivalence.py": ["tests/automata/test_equivalence.py"],
    "clare/dsl/compiler.py": ["tests/dsl/test_compiler.py", "tests/dsl/test_diagnostics.py",
                              "tests/dsl/test_examples.py", "tests/dsl/test_properties.py"],
    "clare/automata/minimize.py": ["tests/automata/test_minimize.py"],
    "clare/automata/hopcroft.py": ["tests/automata/test_minimize.py"],
    "clare/automata/minimize_fast.py": ["tests/automata/test_minimize.py"],
    # the checkers and the verdict (issue 17): each checker's own tests and the planted
    # faults of test_caught; not test_laws, whose one Hypothesis law over all four checkers
    # costs 18 s a mutant on an idle machine (minutes under load)
    "clare/verify/exhaustive.py": ["tests/verify/test_exhaustive.py",
                                   "tests/verify/test_caught.py"],
    "clare/verify/statistical.py": ["tests/verify/test_statistical.py",
                                    "tests/verify/test_caught.py"],
    "clare/verify/robustness.py": ["tests/verify/test_robustness.py",
                                   "tests/verify/test_caught.py"],
    "clare/verify/extract.py": ["tests/verify/test_extract.py", "tests/verify/test_caught.py"],
    "clare/verify/counterexample.py": ["tests/verify/test_counterexample.py",
                                       "tests/verify/test_caught.py"],
    # the one least-used-transition walk generator (issue 15 item 5): its pinned seeds and laws
    "clare/automata/walks.py": ["tests/verify/test_walk_generator.py",
                                "tests/verify/test_statistical.py"],
}


def _section(module: str, tests: list[str]) -> str:
    quoted = ", ".join(f'"{t}"' for t in tests)
    return (
        "\n[tool.mutmut]\n"
        'source_paths = ["clare"]\n'
        f'only_mutate = ["{module}"]\n'
        f"pytest_add_cli_args_test_selection = [{quoted}]\n"
        'pytest_add_cli_args = ["-p", "no:cacheprovider", "-x", "-q"]\n'
        'also_copy = ["examples", "benchmarks"]\n'
    )


def _mutmut(work: Path, *args: str, timeout: float | None = None) -> str:
    exe = Path(sys.executable).with_name("mutmut")
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    out = subprocess.run([str(exe), *args], cwd=work, env=env, capture_output=True, text=True,
                         timeout=timeout)
    return out.stdout + out.stderr


def _mutmut_until(work: Path, *args: str, timeout: float | None = None) -> bool:
    """``_mutmut`` that stops at ``timeout`` and keeps what was measured (mutmut writes each
    result as it comes); False when it timed out."""
    try:
        _mutmut(work, *args, timeout=timeout)
    except subprocess.TimeoutExpired:
        return False
    return True


#: mutmut's exit codes (mutmut.stats.status_by_exit_code) that count as killed
KILLED_CODES = {1, 3, 24, -24, 36, 152, 255}
#: a name that matches no mutant: ``mutmut run`` with it only generates the mutants
_NO_MUTANT = "__clare_no_such_mutant__"


def _sampled(work: Path, module: str, children: int, timeout: float, sample: int,
             seed: int) -> tuple[dict, list[str]]:
    """Run ``sample`` mutants of ``module`` drawn uniformly (``random.Random(seed)``) from all
    of them; returns mutmut-like stats over the sample and the names not killed."""
    _mutmut(work, "run", "--max-children", str(children), _NO_MUTANT, timeout=timeout)
    meta_path = work / "mutants" / (module + ".meta")
    names = sorted(json.loads(meta_path.read_text())["exit_code_by_key"])
    chosen = sorted(random.Random(seed).sample(names, min(sample, len(names))))
    finished = _mutmut_until(work, "run", "--max-children", str(children), *chosen,
                             timeout=timeout)
    codes = json.loads(meta_path.read_text())["exit_code_by_key"]
    killed = [n for n in chosen if codes.get(n) in KILLED_CODES]
    not_run = sum(codes.get(n) is None for n in chosen)  # a time-out leaves some unrun
    chosen = [n for n in chosen if codes.get(n) is not None]
    stats = {"killed": len(killed), "timeout": 0, "total": len(chosen), "population": len(names),
             "survived": sum(codes.get(n) == 0 for n in chosen),
             "not_checked": not_run, "finished": finished}
    return stats, [n for n in chosen if n not in set(killed)]


def run_module(module: str, tests: list[str], children: int, timeout: float,
               out_dir: Path, only: list[str] | None = None, sample: int = 0,
               seed: int = 0) -> dict:
    with tempfile.TemporaryDirectory(prefix="clare-mutmut-") as tmp:
        work = Path(tmp)
        ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
        for name in ("clare", "tests", "examples", "benchmarks"):
            shutil.copytree(ROOT / name, work / name, ignore=ignore)
        text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
        (work / "pyproject.toml").write_text(text + _section(module, tests), encoding="utf-8")
        t0 = time.perf_counter()
        if sample:
            stats, names = _sampled(work, module, children, timeout, sample, seed)
            seconds = time.perf_counter() - t0
            alive = names
        else:
            finished = _mutmut_until(work, "run", "--max-children", str(children),
                                     *(only or []), timeout=timeout)
            seconds = time.perf_counter() - t0
            _mutmut(work, "export-cicd-stats")
            stats = json.loads((work / "mutants" / "mutmut-cicd-stats.json").read_text())
            codes = json.loads((work / "mutants" / (module + ".meta")).read_text())
            stats["not_checked"] = sum(c is None for c in codes["exit_code_by_key"].values())
            if not finished:  # mutmut's total counts the mutants a time-out left unrun
                stats["total"] -= stats["not_checked"]
            rows = [line.split(":", 1) for line in _mutmut(work, "results").splitlines()
                    if ":" in line]
            names = [n.strip() for n, status in rows if status.strip() != "not checked"]
            alive = [n.strip() for n, status in rows
                     if status.strip() not in ("not checked", "timeout")]
        # the survivors' diffs only (one ``mutmut show`` each: seconds apiece on a busy machine)
        diffs = [f"== {n}\n{_mutmut(work, 'show', n)}" for n in alive]
    killed = stats["killed"] + stats["timeout"]
    total = stats["total"]
    result = {"module": module, "tests": tests, "killed": killed, "total": total,
              "score": round(killed / total, 4) if total else None,
              "not_killed": {k: stats[k] for k in ("survived", "no_tests", "suspicious",
                                                    "skipped", "segfault") if stats.get(k)},
              "survivors": alive, "seconds": round(seconds, 1)}
    if sample:
        result["sample"] = {"size": total, "of": stats["population"], "seed": seed,
                            "not_run": stats["not_checked"], "finished": stats["finished"]}
    elif not finished:  # stopped by --timeout: the score is over the mutants run
        result["stopped"] = {"not_run": stats["not_checked"]}
    if only is not None:  # only the survivors of an earlier run: its killed ones stay killed
        result["rerun_of"] = len(only)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / (module.replace("/", ".") + ".txt")).write_text("\n".join(diffs) + "\n",
                                                                 encoding="utf-8")
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("modules", nargs="*", help="modules to mutate (default: all targets)")
    ap.add_argument("--list", action="store_true", help="print the targets and their tests")
    ap.add_argument("--children", type=int, default=2, help="parallel mutmut workers")
    ap.add_argument("--timeout", type=float, default=1800, help="seconds per module at most")
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "mutation")
    ap.add_argument("--sample", type=int, default=0, metavar="N",
                    help="run only N mutants per module, drawn uniformly (0: all); for modules "
                         "too large to mutate in full on a shared machine")
    ap.add_argument("--seed", type=int, default=0, help="the sample's random seed")
    ap.add_argument("--mutants", type=Path, default=None,
                    help="run only the mutants named in this file, one a line (a random sample "
                    "of a module too big for the time at hand); the score is over those")
    ap.add_argument("--rerun-survivors", action="store_true",
                    help="mutate again only the survivors recorded in --out's scores.json (after "
                    "tests were added: tests only added cannot let a killed mutant live)")
    args = ap.parse_args(argv)
    if args.list:
        for module, tests in TARGETS.items():
            print(module, "<-", " ".join(tests))
        return 0
    unknown = [m for m in args.modules if m not in TARGETS]
    if unknown:
        ap.error(f"no tests configured for {unknown}; targets: {sorted(TARGETS)}")
    path = args.out / "scores.json"
    for module in args.modules or list(TARGETS):
        before = json.loads(path.read_text()).get(module) if args.rerun_survivors else None
        if args.rerun_survivors and not before:
            ap.error(f"no earlier run of {module} in {path}")
        only = before["survivors"] if before else None
        if args.mutants is not None:
            only = [n.strip() for n in args.mutants.read_text().splitlines() if n.strip()]
        if before and not only:
            print(f"{module}: no survivors to rerun")
            continue
        r = run_module(module, TARGETS[module], args.children, args.timeout, args.out, only,
                       args.sample, args.seed)
        if args.mutants is not None and not before and "stopped" not in r:
            r["total"] = len(only)  # killed: mutmut's count (time-outs included) over these
            r["score"] = round(r["killed"] / r["total"], 4)
            r["sample"] = str(args.mutants)
        if before:
            r["killed"] = before["killed"] + r["killed"]
            r["total"] = before["total"]
            r["score"] = round(r["killed"] / r["total"], 4) if r["total"] else None
            r["first_run"] = {k: before[k] for k in ("killed", "total", "score", "seconds")}
        print(f"{module}: {r['killed']}/{r['total']} killed ({100 * (r['score'] or 0):.1f}%), "
              f"{len(r['survivors'])} not killed, {r['seconds']:.0f} s", flush=True)
        scores = json.loads(path.read_text()) if path.exists() else {}
        scores[module] = r  # after every module, so an interrupted run keeps what it measured
        path.write_text(json.dumps(scores, indent=2) + "\n", encoding="utf-8")
    print(f"survivors' diffs and scores in {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
