"""Raw against snapped steps on the same models: the pipeline's verification (its suite, its
held-out state sentences of the paraphrase files, snapped starts) run with ``stepping="raw"``
and ``stepping="snap"`` side by side, with each mode's failing starts and seconds.

    python benchmarks/verify_stepping.py MODEL_DIR [MODEL_DIR ...] --tasks TASK_FILE ...

Prints one line per model, task and mode, and the seconds; ``--json`` writes them.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import torch

from clare.distill.paraphrases import find_file
from clare.distill.paraphrases import load as load_paraphrases
from clare.distill.tracker import Tracker
from clare.dsl import load_task
from clare.verify.settings import DEFAULTS
from clare.verify.verify_model import verify_tracker


def heldout(task_files: list[str]) -> dict[str, dict[str, list[str]]]:
    """The pipeline's NL starts: each task's held-out state sentences (never trained on)."""
    out = {}
    for f in task_files:
        a = load_task(f)
        src = find_file(Path(f))
        p = load_paraphrases(a, src)
        out[a.name] = {k: list(v) for k, v in p.states_heldout.items() if v}
    return out


def failing(cert: dict) -> dict[str, object]:
    """Which starts failed, by which checks, at which step."""
    starts: dict[str, dict[str, int | None]] = {}
    for check in cert["checks"]:
        for row in check["counts"].get("per_start", []):
            if not row["passed"]:
                key = json.dumps(row["start"])
                starts.setdefault(key, {})[check["method"]] = row.get("step")
    return {"passed": cert["passed"], "failing_starts": len(starts),
            "methods": sorted({m for v in starts.values() for m in v}),
            "checks": {c["method"]: c["passed"] for c in cert["checks"]},
            "starts": starts}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("models", nargs="+")
    ap.add_argument("--tasks", nargs="+", required=True)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    torch.set_num_threads(1)
    sentences = heldout(args.tasks)
    rows = []
    for model in args.models:
        tracker = Tracker.load(model)
        for stepping in ("raw", "snap"):
            t0 = time.perf_counter()
            bundle, _ = verify_tracker(tracker, Path(model), DEFAULTS, sentences_by_task=sentences,
                                       stepping=stepping, progress=False)
            seconds = time.perf_counter() - t0
            for cert in bundle.to_dict()["certificates"]:
                row = {"model": model, "task": cert["automaton"]["name"], "stepping": stepping,
                       "seconds": round(seconds, 1), "load": round(os.getloadavg()[0], 1),
                       **failing(cert)}
                rows.append(row)
                print(f"{model} {row['task']:12s} {stepping:4s} "
                      f"{'PASSED' if row['passed'] else 'FAILED'} failing starts "
                      f"{row['failing_starts']:2d} {row['methods']} checks {row['checks']} "
                      f"[{seconds:.0f} s for the family, load {row['load']}]", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
