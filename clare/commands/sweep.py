"""``clare sweep SPEC.toml [-o OUT] [--workers N | --address ADDR | --serial] [--dry-run]``.

Runs the spec's grid (seeds x task families x settings; per grid point the stages distill,
verify, export, train-policy it names) as Ray tasks: a local Ray with ``--workers`` CPUs by
default, or the cluster at ``--address``; ``--serial`` runs the same jobs one after another
without Ray. Finished jobs are skipped by their key, so an interrupted sweep resumes. Writes
``OUT/results.json``, ``OUT/results.md`` and ``OUT/spread.png`` (the spread over seeds). Exit 0
when every job finished (a verification that fails is a result), 1 when a job ended in error
or was blocked, 2 on bad usage or a bad spec (``SPEC:line:col``). See docs/sweep.md.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from clare.errors import UsageError

HELP = "run a grid of distill / verify / train-policy jobs on Ray (resumable)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", metavar="SPEC.toml", help="the sweep spec (docs/sweep.md)")
    parser.add_argument("-o", "--output", metavar="OUT",
                        help="the sweep directory (default: the spec's name without .toml, "
                        "beside it)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="CPUs of the local Ray (default: every CPU): at most N one-CPU "
                       "jobs at once")
    from clare.commands.options import add_address

    add_address(where)
    where.add_argument("--serial", action="store_true",
                       help="run the jobs one after another in this process, without Ray")
    parser.add_argument("--dry-run", action="store_true",
                        help="print the jobs (and which are done) and run nothing")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.add_argument("-q", "--quiet", action="store_true", help="no line per finished job")


def run(args: argparse.Namespace) -> int:
    from clare.sweep import jobs as jobs_mod
    from clare.sweep import report, runner
    from clare.sweep import spec as spec_mod

    if args.workers is not None and args.workers < 1:
        raise UsageError("--workers must be >= 1")
    path = Path(args.spec)
    if not path.is_file():
        raise UsageError(f"{path}: no such spec file", hint="docs/sweep.md shows one")
    spec = spec_mod.load(path)
    out = Path(args.output) if args.output else path.with_suffix("")
    jobs = jobs_mod.plan(spec, out)
    if args.dry_run:
        for j in jobs:
            done = "done" if runner.read_result(j) else "todo"
            print(f"{done}  {j.name:<40} {j.key[:12]}  clare {j.stage} {' '.join(j.argv)}")
        return 0
    executor = runner.SerialExecutor() if args.serial else \
        runner.RayExecutor(args.address, args.workers)
    if not args.serial:
        runner.require_ray()  # the install hint before anything is written
    out.mkdir(parents=True, exist_ok=True)
    log = (lambda m: None) if args.quiet else (lambda m: print(m, file=sys.stderr, flush=True))
    results, skipped, wall = runner.run(jobs, executor, log)
    info = {"spec": str(path), "executor": executor.name if args.serial else
            (f"ray {args.address}" if args.address else f"local ray, {args.workers or 'all'} "
             "CPUs"), "wall_s": round(wall, 2), "skipped": len(skipped)}
    paths = report.write(out, jobs, results, info)
    bad = [r for r in results.values() if r["status"] not in runner.DONE]
    if args.json:
        sys.stdout.write(json.dumps(json.loads(paths["json"].read_text()), indent=1) + "\n")
    else:
        sys.stdout.write(paths["markdown"].read_text())
        print(f"\nwrote {', '.join(str(p) for p in paths.values())}")
    return 1 if bad else 0
