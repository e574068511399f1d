"""A sweep's results: the figures of each job, one table (JSON + Markdown) and a plot of the
spread over seeds.

Per stage the figures are (from the command's ``--json`` output, or its output files):

- distill: ``state_acc``, ``task_acc``, ``walk_acc`` on the held-out validation walks (``val``),
  ``state_acc`` on held-out paraphrases (``para_state_acc``), ``steps``, ``train_s``;
- verify: ``passed`` (every check of every automaton), ``checks_passed`` (the fraction of
  checks that passed), ``counterexamples``;
- export: ``parity`` (passed), ``max_abs_outputs`` (over every engine and word set);
- train-policy: the last row of ``curve.csv`` (its numeric columns).
"""

from __future__ import annotations

import csv
import json
import math
import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from clare.sweep.jobs import Job


def metrics(stage: str, doc: Any, workdir: Path) -> dict[str, Any]:
    """The figures of one finished job (module docstring)."""
    out: dict[str, Any] = {}
    if stage == "distill" and isinstance(doc, dict):
        val = doc.get("final", {}).get("val", {})
        para = doc.get("final", {}).get("val_para", {})
        for k in ("state_acc", "task_acc", "walk_acc"):
            if k in val:
                out[k] = val[k]
        if "state_acc" in para:
            out["para_state_acc"] = para["state_acc"]
        out["steps"] = doc.get("steps")
        out["train_s"] = doc.get("train_seconds")
    elif stage == "verify" and isinstance(doc, dict):
        certs = doc.get("certificates", [doc])
        checks = [c for cert in certs for c in cert.get("checks", [])]
        out["passed"] = bool(doc.get("passed"))
        out["checks_passed"] = sum(bool(c.get("passed")) for c in checks) / max(1, len(checks))
        out["counterexamples"] = sum(1 for c in checks if c.get("counterexample"))
    elif stage == "export" and isinstance(doc, dict):
        parity = doc.get("parity", {})
        out["parity"] = bool(parity.get("passed"))
        diffs = [r.get("max_abs_outputs", 0.0) for r in parity.get("results", [])]
        out["max_abs_outputs"] = max(diffs) if diffs else None
    elif stage == "train-policy":
        path = workdir / "policy" / "curve.csv"
        if path.is_file():
            with open(path, newline="") as f:
                rows = list(csv.DictReader(f))
            if rows:
                for k, v in rows[-1].items():
                    try:
                        out[k] = float(v)
                    except (TypeError, ValueError):
                        continue
    return {k: v for k, v in out.items() if v is not None}


def table(jobs: Sequence[Job], results: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per grid point (family, setting, seed): ``stage.figure`` columns, each stage's
    status and wall seconds."""
    rows: dict[tuple[str, str, int], dict[str, Any]] = {}
    for job in jobs:
        row = rows.setdefault((job.family, job.setting, job.seed),
                              {"family": job.family, "setting": job.setting, "seed": job.seed})
        r = results.get(job.key)
        row[f"{job.stage}.status"] = r["status"] if r else "not run"
        if r:
            row[f"{job.stage}.seconds"] = r.get("seconds")
            for k, v in r.get("metrics", {}).items():
                row[f"{job.stage}.{k}"] = v
    return list(rows.values())


def _numeric(rows: list[dict[str, Any]]) -> list[str]:
    cols: list[str] = []
    for r in rows:
        for k, v in r.items():
            if k not in cols and k != "seed" and isinstance(v, int | float) and \
                    not isinstance(v, bool) and not k.endswith(".seconds"):
                cols.append(k)
    return cols


def summary(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (family, setting): mean, sample std, min and max over seeds of every figure."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["family"], r["setting"]), []).append(r)
    out = []
    for (fam, setting), rs in groups.items():
        row: dict[str, Any] = {"family": fam, "setting": setting, "seeds": len(rs)}
        for col in _numeric(rs):
            vals = [float(r[col]) for r in rs if isinstance(r.get(col), int | float)]
            if vals:
                row[col] = {"mean": statistics.fmean(vals),
                            "std": statistics.stdev(vals) if len(vals) > 1 else 0.0,
                            "min": min(vals), "max": max(vals), "n": len(vals)}
        for col in sorted({k for r in rs for k in r if k.endswith(".passed")}):
            row[col] = f"{sum(bool(r.get(col)) for r in rs)}/{len(rs)}"
        out.append(row)
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}" if not math.isnan(v) else "nan"
    if isinstance(v, dict):
        return f"{v['mean']:.4g} ± {v['std']:.2g}"
    return str(v)


def markdown(rows: list[dict[str, Any]], summ: list[dict[str, Any]], header: str) -> str:
    cols = [c for c in dict.fromkeys(k for r in rows for k in r) if c not in ("family",
                                                                             "setting", "seed")]
    lines = [header, "", "| family | setting | seed | " + " | ".join(cols) + " |",
             "|" + "---|" * (3 + len(cols))]
    for r in rows:
        lines.append(f"| {r['family']} | {r['setting']} | {r['seed']} | " +
                     " | ".join(_fmt(r.get(c, "")) for c in cols) + " |")
    scols = [c for c in dict.fromkeys(k for r in summ for k in r) if c not in ("family",
                                                                              "setting", "seeds")]
    lines += ["", "Over seeds (mean ± sample std; passed: seeds that passed):", "",
              "| family | setting | seeds | " + " | ".join(scols) + " |",
              "|" + "---|" * (3 + len(scols))]
    for r in summ:
        lines.append(f"| {r['family']} | {r['setting']} | {r['seeds']} | " +
                     " | ".join(_fmt(r.get(c, "")) for c in scols) + " |")
    return "\n".join(lines) + "\n"


def plot(rows: list[dict[str, Any]], path: Path, max_panels: int = 6) -> list[str]:
    """One panel per figure: each (family, setting) a column of its seeds' values (dots) and
    their mean (a bar). Returns the figures drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    per_stage: dict[str, list[str]] = {}
    for col in _numeric(rows):
        per_stage.setdefault(col.split(".")[0], []).append(col)
    take = max(1, max_panels // max(1, len(per_stage)))  # every stage gets panels
    cols = [c for cs in per_stage.values() for c in cs[:take]][:max_panels]
    if not cols:
        return []
    groups = list(dict.fromkeys((r["family"], r["setting"]) for r in rows))
    fig, axes = plt.subplots(1, len(cols), figsize=(3.2 * len(cols), 3.4), squeeze=False)
    for ax, col in zip(axes[0], cols, strict=False):
        for i, g in enumerate(groups):
            vals = [float(r[col]) for r in rows if (r["family"], r["setting"]) == g
                    and isinstance(r.get(col), int | float)]
            if not vals:
                continue
            ax.bar(i, statistics.fmean(vals), color="#cfd8e3", width=0.6)
            ax.scatter([i] * len(vals), vals, color="#2b5d8a", s=18, zorder=3)
        ax.set_xticks(range(len(groups)))
        ax.set_xticklabels([f if s == "default" else f"{f}\n{s}" for f, s in groups],
                           fontsize=8)
        ax.set_title(col, fontsize=9)
        ax.tick_params(axis="y", labelsize=8)
    fig.suptitle("spread over seeds (dots: seeds, bars: mean)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return cols


def write(out: Path, jobs: Sequence[Job], results: dict[str, dict[str, Any]],
          info: dict[str, Any]) -> dict[str, Path]:
    """``OUT/results.json``, ``OUT/results.md`` and ``OUT/spread.png``."""
    rows = table(jobs, results)
    summ = summary(rows)
    doc = {**info, "rows": rows, "summary": summ,
           "jobs": [{**j.to_dict(), "result": results.get(j.key)} for j in jobs]}
    paths = {"json": out / "results.json", "markdown": out / "results.md",
             "plot": out / "spread.png"}
    tmp = paths["json"].with_suffix(".json.tmp")
    tmp.write_text(json.dumps(doc, indent=1, default=str) + "\n", encoding="utf-8")
    tmp.replace(paths["json"])
    header = (f"Sweep {info.get('spec')}: {len(jobs)} jobs on {info.get('executor')}, "
              f"wall {info.get('wall_s', 0):.1f} s ({info.get('skipped', 0)} skipped as done)")
    paths["markdown"].write_text(markdown(rows, summ, header), encoding="utf-8")
    if not plot(rows, paths["plot"]):
        paths.pop("plot")
    return paths
