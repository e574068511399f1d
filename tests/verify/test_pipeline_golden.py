"""No behaviour change: a tiny seeded ``clare pipeline`` run gives the same model and certificate.

The pipeline's refactors (typed stage values, stage functions, defaults defined once, progress
bars) must not change what it computes. This test pins, for one tiny deterministic run (hash
encoder, 40 steps, one refinement round, small checks; ~15 s on one core), the sha256 of the
model's weights and the sha256 of the certificate with its run-dependent fields removed
(``created``, ``seconds``, ``clare_version`` and ``extra``, the model directory's path).

GOLDEN below is the one place the recorded values live. Float kernels differ between CPUs (the
same code and seed gave another model on an AMD EPYC with AVX2 than on the machine of the first
record), so GOLDEN holds one record per machine kind it was recorded on, and a run must match one
of them whole (exit code, model and certificate). A change that alters training or verification
*on purpose* updates every record in a commit that says why; regenerate with::

    .venv/bin/python tests/verify/test_pipeline_golden.py      # prints the two values
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
TASKS = [str(ROOT / "examples/tasks/flag_return.clare"),
         str(ROOT / "examples/tasks/flag_defend.clare")]
ARGS = ["--encoder", "hash-32", "--budget", "1000", "--max-steps", "40", "--walks", "100",
        "--depth", "2", "--epsilon", "0.1", "--delta", "0.1", "--robustness-steps", "50",
        "--refine-rounds", "1", "--seed", "0", "--starts", "raw"]

#: The run pins ``--starts raw``, the mode every record was made with: the first record's
#: machine cannot be re-run from here, so snapped starts (the default since) have their own tests
#: (tests/verify/test_distilled.py, tests/runtime/test_runtime.py), not a re-recording.
#: first recorded on 418aaef (before issue 15's refactors; model sha256:d8f3cf06...cc27ed), which
#: the refactors kept; re-recorded at the merge of issue 12's training recipe (dwell walks, engine
#: sentences, refinement's dwell and sentence-start checks), which changes training on purpose
GOLDEN = (
    {"recorded on": "the CI and development machine of 2026-12-15",
     "exit": 1,
     "model": "sha256:26d878a7b11631d79a698f6d44344e69a9fdadd9e02325339b96ad447703441c",
     "certificate": "3383e447b516743b35ed41a6291e67cca4cc50af20bf4250e0a0c8886ba452e7"},
    {"recorded on": "AMD EPYC, torch CPU capability AVX2, 2026-12-18 (main at f8c6dfc gives it)",
     "exit": 1,
     "model": "sha256:1969c5afe1cd8b6e452dc6fdc0f7ad5ab12ae35c028b38f01218c734ebe358f5",
     "certificate": "77f36d956a21a3c3141fc7543e9eeb23483b83009008d736fb57f10eae97aed2"},
)

_VOLATILE = ("created", "seconds", "extra", "clare_version")


def _stable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _stable(v) for k, v in x.items() if k not in _VOLATILE}
    if isinstance(x, list):
        return [_stable(v) for v in x]
    return x


def measure(run: Path) -> dict[str, Any]:
    """Run the tiny pipeline into ``run`` and return its exit code and two hashes."""
    from clare.cli import main
    from clare.verify.certificate import model_hash

    code = main(["pipeline", *TASKS, "-o", str(run), *ARGS])
    cert = json.loads((run / "certificate.json").read_text(encoding="utf-8"))
    digest = hashlib.sha256(json.dumps(_stable(cert), sort_keys=True).encode()).hexdigest()
    return {"exit": code, "model": model_hash(run / "model"), "certificate": digest}


def test_tiny_seeded_pipeline_gives_the_recorded_model_and_certificate(tmp_path, monkeypatch):
    monkeypatch.setenv("CLARE_CACHE_DIR", str(tmp_path / "cache"))
    got = measure(tmp_path / "run")
    known = [{k: v for k, v in g.items() if k != "recorded on"} for g in GOLDEN]
    assert got in known, f"no recorded run matches {got}; GOLDEN: {GOLDEN}"


if __name__ == "__main__":
    import os
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        os.environ["CLARE_CACHE_DIR"] = str(Path(tmp) / "cache")
        json.dump(measure(Path(tmp) / "run"), sys.stdout, indent=2)
        print()
