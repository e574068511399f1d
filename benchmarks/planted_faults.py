"""Issue 17's planted faults: each planted once in a scratch copy, the tests that should catch it
run, the failing ones printed (``pytest -rf``). The worktree is never modified. Not part of CI::

    python benchmarks/planted_faults.py          # all; or give indices: ... 0 3
"""

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FAULTS = [
    (
        "walk generator never advances its state (Hypothesis walks)",
        "clare/automata/strategies.py",
        "        q = target\n    return out",
        "        pass\n    return out",
        [
            "tests/verify/test_strategies.py",
            "tests/verify/test_pytest_plugin.py",
            "tests/verify/test_walk_generator.py",
        ],
    ),
    (
        "walk generator never advances its state (vectorised P)",
        "clare/automata/walks.py",
        "            q = target\n",
        "            q = q\n",
        ["tests/verify/test_statistical.py", "tests/verify/test_walk_generator.py"],
    ),
    (
        "pytest plugin ignores its command-line settings",
        "clare/verify/pytest_plugin.py",
        "getattr(DEFAULTS, k) if v is None else v",
        "getattr(DEFAULTS, k)",
        ["tests/verify/test_pytest_plugin.py"],
    ),
    (
        "full-task success uses | instead of &",
        "clare/policy/metrics.py",
        "np.asarray(world, dtype=bool) & accepting[states].all(axis=1)",
        "np.asarray(world, dtype=bool) | accepting[states].all(axis=1)",
        ["tests/policy/test_metrics.py", "tests/policy/test_runner.py"],
    ),
    (
        "full-task success ignores the automata's acceptance",
        "clare/policy/metrics.py",
        "np.asarray(world, dtype=bool) & accepting[states].all(axis=1)",
        "np.asarray(world, dtype=bool)",
        ["tests/policy/test_metrics.py", "tests/policy/test_runner.py"],
    ),
    (
        "full-task success: any robot instead of all",
        "clare/policy/metrics.py",
        "accepting[states].all(axis=1)",
        "accepting[states].any(axis=1)",
        ["tests/policy/test_metrics.py", "tests/policy/test_runner.py"],
    ),
    (
        "oracle skills' force clamp removed",
        "clare/policy/skills.py",
        "    return force * torch.clamp(1.0 / norm.clamp(min=1e-9), max=1.0)",
        "    return force",
        ["tests/policy/test_skills.py"],
    ),
    (
        "GRU step ignores the events",
        "clare/distill/model.py",
        "        a = events.to(h.dtype) @ self.w_e.weight[:, :-1].T + ctx\n",
        "        a = (0 * events.to(h.dtype)) @ self.w_e.weight[:, :-1].T + ctx\n",
        ["tests/distill/test_model.py", "tests/distill/test_train.py"],
    ),
    (
        "certificate bundle always says passed (the dict route: verify BUNDLE, --model)",
        "clare/verify/certificate.py",
        '"passed": all(c["passed"] for c in certificates)',
        '"passed": True',
        [
            "tests/verify/test_certificate.py",
            "tests/verify/test_pipeline.py",
            "tests/verify/test_distilled.py",
            "tests/export/test_export.py",
            "tests/verify/test_external.py",
        ],
    ),
    (
        "certificate bundle always says passed (the typed Bundle: verify MODEL_DIR, pipeline)",
        "clare/verify/certificate.py",
        "        return all(c.passed for c in self.certificates)",
        "        return True",
        [
            "tests/verify/test_certificate.py",
            "tests/verify/test_pipeline.py",
            "tests/verify/test_distilled.py",
        ],
    ),
    (
        "a real tracker in the loop is fed its family's events in the wrong order",
        "clare/policy/tracking.py",
        "self.tracker.step(_select(events, self.cols))",
        "self.tracker.step(_select(events, self.cols[::-1]))",
        ["tests/policy/test_real_tracker.py", "tests/policy/test_tracking.py"],
    ),
    (
        "tracker/DFA agreement counted over episodes that have ended",
        "clare/policy/runner.py",
        "agree += int(same[live].sum())",
        "agree += int(same.sum())",
        ["tests/policy/test_real_tracker.py", "tests/policy/test_runner.py"],
    ),
]
only = sys.argv[1:]
with tempfile.TemporaryDirectory(prefix="clare-plant-") as tmp:
    work = Path(tmp)
    for n in ("clare", "tests", "examples"):
        shutil.copytree(ROOT / n, work / n, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", work / "pyproject.toml")
    for i, (name, path, old, new, tests) in enumerate(FAULTS):
        if only and str(i) not in only:
            continue
        f = work / path
        text = f.read_text()
        assert text.count(old) == 1, (name, text.count(old))
        f.write_text(text.replace(old, new))
        t0 = time.time()
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "pytest",
                "-q",
                "-p",
                "no:cacheprovider",
                "-rf",
                "--slow-scale",
                "0.1",
                *tests,
            ],
            cwd=work,
            capture_output=True,
            text=True,
            env={**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(work)},
        )
        f.write_text(text)
        failed = [ln.split(" ")[1] for ln in r.stdout.splitlines() if ln.startswith("FAILED")]
        last = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else r.stderr[-300:]
        print(f"[{i}] {name}: rc={r.returncode} {time.time() - t0:.0f}s; {last}", flush=True)
        for x in failed:
            print("     caught by", x, flush=True)
