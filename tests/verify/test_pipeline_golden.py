"""No behaviour change: a tiny seeded ``clare pipeline`` run gives the same model and certificate.

The pipeline's refactors (typed stage values, stage functions, defaults defined once, progress
bars) must not change what it computes. This test pins, for one tiny deterministic run (hash
encoder, 40 steps, one refinement round, small checks; ~15 s on one core), the sha256 of the
model's weights and the sha256 of the certificate with its run-dependent fields removed
(``created``, ``seconds``, ``clare_version`` and ``extra``, the model directory's path).

GOLDEN below is the one place the recorded values live. Float kernels differ between CPUs (the
same code and seed gave another model on an AMD EPYC with AVX2 than on the machine of the first
record), so each record names the machine kind it was recorded on (:func:`machine_kind`: the CPU
vendor and torch's CPU capability), and a run must match the record of its own kind whole (exit
code, model and certificate); on a kind with no record the test is skipped and says how to make
one. A change that alters training or verification *on purpose* re-records in a commit that says
why, and drops the records it cannot re-make; regenerate with::

    .venv/bin/python tests/verify/test_pipeline_golden.py      # prints the record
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
        "--refine-rounds", "1", "--seed", "0", "--starts", "raw", "--stepping", "raw",
        "--no-refusals"]

#: The run pins ``--no-refusals`` (the recipe's sentences to refuse, on by default since
#: 2026-12-22's seventh session, are tested in tests/distill/test_hold.py and
#: tests/test_options.py) and ``--stepping raw`` (snapped steps, the default since, are tested in
#: tests/verify/test_closure.py and tests/runtime/test_runtime.py); ``--starts raw``, the mode
#: every record was made with: the first record's
#: machine cannot be re-run from here, so snapped starts (the default since) have their own tests
#: (tests/verify/test_distilled.py, tests/runtime/test_runtime.py), not a re-recording.
#: first recorded on 418aaef (before issue 15's refactors; model sha256:d8f3cf06...cc27ed), which
#: the refactors kept; re-recorded at the merge of issue 12's training recipe (dwell walks, engine
#: sentences, refinement's dwell and sentence-start checks), and again on 2026-12-22 for the
#: engine's rewrites of every training sentence and the lowered step on a plateau, which change
#: training on purpose (the record of the 2026-12-15 machine could not
#: be re-made and was dropped)
GOLDEN = (
    {"recorded on": "AMD EPYC, 2026-12-22",
     "machine": "AuthenticAMD/AVX2",
     "exit": 1,
     "model": "sha256:f37c2872943326a908d75b2431ea079ff1811ae812aef16577f1f84d028791dc",
     "certificate": "797cad4ef4ebda5d61baf7ea8732d199f875cc8cbb20b7feb9360f9e3bbda532"},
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


def machine_kind() -> str:
    """The CPU vendor and torch's CPU capability (``AuthenticAMD/AVX2``): what the records of
    GOLDEN are kept per."""
    import platform

    import torch

    vendor = platform.machine()
    info = Path("/proc/cpuinfo")
    if info.exists():
        vendor = next((line.split(":", 1)[1].strip() for line in info.read_text().splitlines()
                       if line.startswith("vendor_id")), vendor)
    return f"{vendor}/{torch.backends.cpu.get_cpu_capability()}"


def test_tiny_seeded_pipeline_gives_the_recorded_model_and_certificate(tmp_path, monkeypatch):
    import pytest

    kind = machine_kind()
    known = [{k: v for k, v in g.items() if k not in ("recorded on", "machine")}
             for g in GOLDEN if g["machine"] == kind]
    if not known:
        pytest.skip(f"no golden record for this machine kind ({kind}); record one with "
                    "`python tests/verify/test_pipeline_golden.py`")
    monkeypatch.setenv("CLARE_CACHE_DIR", str(tmp_path / "cache"))
    got = measure(tmp_path / "run")
    assert got in known, f"no recorded run matches {got}; GOLDEN: {GOLDEN}"


if __name__ == "__main__":
    import os
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        os.environ["CLARE_CACHE_DIR"] = str(Path(tmp) / "cache")
        json.dump({"machine": machine_kind(), **measure(Path(tmp) / "run")}, sys.stdout,
                  indent=2)
        print()
