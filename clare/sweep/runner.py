"""Run a sweep's jobs: on Ray (local or a cluster), or one after another in this process.

Each job is its ``clare`` command run as a subprocess (the same command a user types; its stdout
and stderr are kept in the job's directory), so a job that crashes takes nothing else down and
a Ray worker needs nothing but clare installed. A job's outcome is written atomically to
``WORKDIR/result.json``; a later run of the same spec skips every job whose result is there
with status ``ok`` or ``check-failed`` (a verification that found a counterexample is a result,
not a failure), and runs the rest. A job whose model job ended in error is ``blocked``.

On Ray, a job requests the spec's ``[resources.STAGE]`` (default one CPU, no GPU; a stage with
``device = "cuda"`` requests one GPU), and waits for its model's job through Ray's own
dependency (the model job's ObjectRef is its argument).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from clare.errors import ClareError
from clare.sweep.jobs import Job

DONE = ("ok", "check-failed")
Log = Callable[[str], None]


def _write_json(path: Path, doc: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1, default=str) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def read_result(job: Job) -> dict[str, Any] | None:
    """The finished result of ``job`` (by its key), or None."""
    path = Path(job.workdir) / "result.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    if doc.get("key") != job.key or doc.get("status") not in DONE:
        return None
    return doc


def _stdout_json(text: str) -> Any:
    """The JSON document a command printed (``--json``); None if there is none."""
    start = min((i for i in (text.find("{"), text.find("[")) if i >= 0), default=-1)
    if start < 0:
        return None
    try:
        return json.loads(text[start:])
    except json.JSONDecodeError:
        return None


def execute(job: dict[str, Any], *upstream: dict[str, Any]) -> dict[str, Any]:
    """Run one job (a :meth:`Job.to_dict`) and write its result; ``upstream``: the result of the
    job it needs (passed by Ray so that it runs after it)."""
    workdir = Path(job["workdir"])
    base = {k: job[k] for k in ("key", "name", "stage", "family", "setting", "seed")}
    bad = [u for u in upstream if u.get("status") != "ok"]
    if bad:
        return {**base, "status": "blocked", "reason": f"{bad[0]['name']}: {bad[0]['status']}",
                "seconds": 0.0, "metrics": {}}
    workdir.mkdir(parents=True, exist_ok=True)
    argv = [sys.executable, "-m", "clare", job["stage"], *job["argv"]]
    t0 = time.perf_counter()
    with open(workdir / "stdout.txt", "w") as out, open(workdir / "stderr.txt", "w") as err:
        proc = subprocess.run(argv, stdout=out, stderr=err, stdin=subprocess.DEVNULL)
    seconds = time.perf_counter() - t0
    doc = _stdout_json((workdir / "stdout.txt").read_text(encoding="utf-8", errors="replace"))
    from clare.sweep.report import metrics

    if proc.returncode == 0:
        status = "ok"
    elif proc.returncode == 1 and job["stage"] == "verify" and doc is not None:
        status = "check-failed"
    else:
        status = "error"
    result = {**base, "status": status, "exit": proc.returncode, "seconds": round(seconds, 3),
              "host": os.uname().nodename, "argv": argv[1:],
              "metrics": metrics(job["stage"], doc, workdir) if status in DONE else {}}
    if status == "error":
        tail = (workdir / "stderr.txt").read_text(encoding="utf-8", errors="replace")
        result["error"] = tail.strip().splitlines()[-1] if tail.strip() else ""
    _write_json(workdir / "result.json", result)
    return result


class SerialExecutor:
    """The jobs one after another in this process (no Ray): the baseline a sweep is compared
    with, and a sweep on a machine without Ray."""

    name = "serial"

    def run(self, jobs: Sequence[Job], done: dict[str, dict[str, Any]],
            log: Log) -> dict[str, dict[str, Any]]:
        results = dict(done)
        for job in jobs:
            up = [results[job.needs]] if job.needs else []
            r = execute(job.to_dict(), *up)
            results[job.key] = r
            log(_line(r, len(results) - len(done), len(jobs)))
        return results


class RayExecutor:
    """The jobs as Ray tasks: ``address`` None starts a local Ray with ``workers`` CPUs (so at
    most that many one-CPU jobs at once); else joins that cluster (``"auto"``, ``ray://...``)."""

    name = "ray"

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        self.address, self.workers = address, workers

    def run(self, jobs: Sequence[Job], done: dict[str, dict[str, Any]],
            log: Log) -> dict[str, dict[str, Any]]:
        from clare.ray_runtime import session

        with session(require_ray(), self.address, self.workers) as ray:
            remote = ray.remote(execute)
            refs: dict[str, Any] = {}
            by_ref: dict[Any, Job] = {}
            for job in jobs:
                deps = []
                if job.needs in refs:
                    deps = [refs[job.needs]]
                elif job.needs:
                    deps = [done[job.needs]]
                ref = remote.options(num_cpus=job.resources.cpus, num_gpus=job.resources.gpus,
                                     max_retries=0).remote(job.to_dict(), *deps)
                refs[job.key] = ref
                by_ref[ref] = job
            results = dict(done)
            pending = list(by_ref)
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for ref in ready:
                    r = ray.get(ref)
                    results[r["key"]] = r
                    log(_line(r, len(results) - len(done), len(jobs)))
            return results


def require_ray():
    from clare.ray_runtime import require_ray as _require

    return _require("clare sweep runs its jobs",
                    "--serial runs the jobs one after another without Ray")


def _line(r: dict[str, Any], i: int, n: int) -> str:
    extra = f" ({r.get('error') or r.get('reason')})" if r["status"] in ("error", "blocked") \
        else ""
    return f"[{i}/{n}] {r['name']}: {r['status']} in {r['seconds']:.1f}s{extra}"


def run(jobs: Sequence[Job], executor: SerialExecutor | RayExecutor,
        log: Log = lambda m: None) -> tuple[dict[str, dict[str, Any]], list[str], float]:
    """Run what is not done yet; returns (results by key, keys skipped as done, wall seconds)."""
    done = {}
    for job in jobs:
        r = read_result(job)
        if r is not None:
            done[job.key] = r
    todo = [j for j in jobs if j.key not in done]
    log(f"{len(jobs)} jobs: {len(done)} done already (skipped), {len(todo)} to run "
        f"({executor.name})")
    t0 = time.perf_counter()
    try:
        results = executor.run(todo, done, log) if todo else dict(done)
    except ClareError:
        raise
    return results, list(done), time.perf_counter() - t0
