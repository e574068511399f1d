"""A recorded random sample of one module's mutmut mutants, for ``mutation.py --mutants``.

mutmut names its mutants deterministically (``<module>.x_<function>__mutmut_<k>``) from the
source, so a sample of names is reproducible for a given source. This starts ``mutmut run`` in a
scratch copy (as :mod:`mutation` sets it up), reads every mutant's name once mutmut has generated
them, stops it, and writes ``N`` names drawn with ``random.Random(seed)`` to
``benchmarks/mutation_samples/<module>.txt``::

    python benchmarks/mutation_sample.py clare/verify/robustness.py 100
    python benchmarks/mutation.py clare/verify/robustness.py \\
        --mutants benchmarks/mutation_samples/clare.verify.robustness.py.txt
"""

from __future__ import annotations

import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mutation  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    module, n = args[0], int(args[1])
    seed = int(args[2]) if len(args) > 2 else 0
    work = Path(tempfile.mkdtemp(prefix="clare-mutmut-names-"))
    try:
        for name in ("clare", "tests", "examples"):
            shutil.copytree(mutation.ROOT / name, work / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        text = (mutation.ROOT / "pyproject.toml").read_text(encoding="utf-8")
        (work / "pyproject.toml").write_text(
            text + mutation._section(module, mutation.TARGETS[module]), encoding="utf-8")
        proc = subprocess.Popen([str(Path(sys.executable).with_name("mutmut")), "run"], cwd=work,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
        meta = work / "mutants" / (module + ".meta")
        while not meta.exists() and proc.poll() is None:
            time.sleep(1)
        time.sleep(2)
        names = sorted(json.loads(meta.read_text())["exit_code_by_key"])
        os.killpg(proc.pid, 15)
        proc.wait()
    finally:
        shutil.rmtree(work, ignore_errors=True)
    random.Random(seed).shuffle(names)
    out = mutation.ROOT / "benchmarks" / "mutation_samples" / (module.replace("/", ".") + ".txt")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(sorted(names[:n])) + "\n", encoding="utf-8")
    print(f"{min(n, len(names))} of {len(names)} mutants of {module} -> {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
