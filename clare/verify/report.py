"""The pipeline's report: one self-contained HTML page and its Markdown twin.

Each automaton drawn (Graphviz SVG inline; a counterexample's path in red, the state where the
tracker and the spec part ways filled), the training curves (a PNG inline, base64), rollout tables
(spec state against decoded state, step by step), and the certificate's results.
"""

from __future__ import annotations

import base64
import html
import io
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from clare.automata.automaton import Automaton
from clare.distill.results import EvalPoint
from clare.verify.certificate import Bundle, Certificate
from clare.verify.counterexample import Counterexample

RED = "#d62728"


def highlighted_dot(a: Automaton, cex: Counterexample | None) -> str:
    """DOT source of ``a`` (``clare.automata.dot``) with ``cex``'s spec path drawn in red."""
    from clare.automata.dot import to_dot

    source = to_dot(a)
    if cex is None or not cex.path:
        return source
    names = set(cex.path)
    edges = {(cex.path[i], cex.path[i + 1]) for i in range(len(cex.path) - 1)}
    steps: dict[tuple[str, str], list[str]] = {}
    for i in range(len(cex.path) - 1):
        steps.setdefault((cex.path[i], cex.path[i + 1]), []).append(str(i + 1))

    def node(name: str) -> str:
        return r'(?:"' + re.escape(name) + r'"|' + re.escape(name) + r")"

    lines = []
    for line in source.splitlines():
        out = line
        for src, dst in edges:
            if re.match(r"\s*" + node(src) + r"\s*->\s*" + node(dst) + r"\s*\[", line):
                tag = ",".join(steps[(src, dst)])
                out = line.replace("[", f'[color="{RED}" fontcolor="{RED}" penwidth=2.5 '
                                        f'xlabel="step {tag}" ', 1)
        for name in names:
            if re.match(r"\s*" + node(name) + r"\s*\[", line):
                fill = ' style=filled fillcolor="#f7c6c7"' if name == cex.expected else ""
                out = line.replace("[", f'[color="{RED}" penwidth=2{fill} ', 1)
        lines.append(out)
    return "\n".join(lines) + "\n"


def svg(dot_source: str) -> str | None:
    """``dot -Tsvg`` of a DOT source (None when no ``dot`` is there or it fails)."""
    from clare.automata.dot import run_dot
    from clare.errors import RenderError

    try:
        text = run_dot(dot_source, "svg", timeout=60).decode("utf-8", "replace")
    except RenderError:
        return None
    return text[text.find("<svg"):]  # drop the XML prologue and DOCTYPE for inlining


def curves_png(history: Sequence[EvalPoint]) -> bytes | None:
    """Training curves (loss, accuracies against step) as PNG bytes, or None without history."""
    if not history:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [h.step for h in history]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.4))
    ax1.plot(steps, [h.train_loss for h in history], label="train")
    for split in ("val", "val_init"):
        if split in history[0].splits:
            ax1.plot(steps, [h.splits[split].loss for h in history], label=split)
            ax2.plot(steps, [h.splits[split].state_acc for h in history], label=f"{split} state")
            ax2.plot(steps, [h.splits[split].walk_acc for h in history], "--",
                     label=f"{split} walk")
    ax1.set_yscale("log")
    ax1.set_xlabel("step")
    ax1.set_title("loss")
    ax1.legend()
    ax2.set_xlabel("step")
    ax2.set_title("accuracy")
    ax2.set_ylim(0, 1.02)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


Row = tuple[int, str, str, str, bool]


def _table_html(rows: Sequence[Row]) -> str:
    head = "<tr><th>t</th><th>events</th><th>spec</th><th>tracker</th><th></th></tr>"
    body = "".join(
        f"<tr class='{'ok' if ok else 'bad'}'><td>{t}</td><td>{html.escape(ev) or '&ndash;'}</td>"
        f"<td>{html.escape(e)}</td><td>{html.escape(g)}</td><td>{'' if ok else '&#10007;'}</td>"
        "</tr>"
        for t, ev, e, g, ok in rows
    )
    return f"<table class='rollout'>{head}{body}</table>"


def _table_md(rows: Sequence[Row]) -> str:
    lines = ["| t | events | spec | tracker | |", "|---|---|---|---|---|"]
    lines += [f"| {t} | {ev or '-'} | {e} | {g} | {'' if ok else 'x'} |"
              for t, ev, e, g, ok in rows]
    return "\n".join(lines)


def _check_rows(cert: Certificate) -> list[tuple[str, str, str, str]]:
    rows = []
    for v in cert.checks:
        params = {k: x for k, x in v.parameters.items() if k not in ("starts", "distribution")}
        counts = {k: x for k, x in v.counts.items() if k not in ("per_start",)}
        if v.counterexample is None:
            result = "passed: " + v.statement
        else:
            result = "COUNTEREXAMPLE: " + v.counterexample.describe()
        rows.append((v.method, json.dumps(params), json.dumps(counts), result))
    return rows


CSS = """
body { font-family: Helvetica, Arial, sans-serif; max-width: 1100px; margin: 2em auto;
       color: #222; line-height: 1.4; }
h1 { border-bottom: 2px solid #444; } h2 { margin-top: 2em; border-bottom: 1px solid #aaa; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.9em; }
td, th { border: 1px solid #ccc; padding: 3px 8px; vertical-align: top; text-align: left; }
tr.bad td { background: #fbe3e4; } .pass { color: #1a7f37; font-weight: bold; }
.fail { color: #d62728; font-weight: bold; } code, pre { font-size: 0.85em; }
.drawing svg { max-width: 100%; height: auto; }
"""


@dataclass(frozen=True)
class StageRecord:
    """One row of the report's stage table."""

    stage: str
    status: str
    seconds: float
    details: str = ""


def _stages(stages: Sequence[StageRecord]) -> tuple[list[str], list[str]]:
    h = ["<h2>Stages</h2><table><tr><th>stage</th><th>status</th><th>seconds</th>"
         "<th>details</th></tr>"]
    md = ["## Stages", "", "| stage | status | seconds | details |", "|---|---|---|---|"]
    for s in stages:
        h.append(f"<tr><td>{s.stage}</td><td>{s.status}</td><td>{s.seconds:.1f}</td>"
                 f"<td>{html.escape(s.details)}</td></tr>")
        md.append(f"| {s.stage} | {s.status} | {s.seconds:.1f} | {s.details} |")
    h.append("</table>")
    md.append("")
    return h, md


def _automaton(a: Automaton, cert: Certificate | None, rollouts: list[tuple[str, list[Row]]],
               files: Path) -> tuple[list[str], list[str]]:
    """One automaton's section: verdict, drawing (counterexample path in red), checks, rollouts."""
    cex = cert.counterexample if cert is not None else None
    ok = cert is not None and cert.passed
    digest = cert.automaton.hash if cert else ""
    h = [f"<h2>{html.escape(a.name)} <span class='{'pass' if ok else 'fail'}'>"
         f"{'passed' if ok else 'failed'}</span></h2>",
         f"<p><b>Task:</b> {html.escape(a.task)}<br><b>Automaton hash:</b> "
         f"<code>{digest}</code></p>"]
    md = [f"## {a.name}: {'passed' if ok else 'failed'}", "",
          f"Task: {a.task}", "", f"Automaton hash: `{digest}`" if cert else "", ""]
    dot_source = highlighted_dot(a, cex)
    drawing = svg(dot_source)
    (files / f"{a.name}.dot").write_text(dot_source, encoding="utf-8")
    if drawing is not None:
        (files / f"{a.name}.svg").write_text(drawing, encoding="utf-8")
        h.append(f"<div class='drawing'>{drawing}</div>")
        md += [f"![{a.name}](report_files/{a.name}.svg)", ""]
    else:
        h.append(f"<pre>{html.escape(dot_source)}</pre>")
        md += ["```dot", dot_source, "```", ""]
    if cex is not None:
        h.append(f"<p class='fail'>Counterexample (red path): {html.escape(cex.describe())}</p>")
        md += [f"**Counterexample** (red path): {cex.describe()}", ""]
    if cert is not None:
        h.append("<table><tr><th>method</th><th>parameters</th><th>counts</th>"
                 "<th>result</th></tr>")
        md += ["| method | parameters | counts | result |", "|---|---|---|---|"]
        for method, params, counts, result in _check_rows(cert):
            h.append(f"<tr><td>{method}</td><td><code>{html.escape(params)}</code></td>"
                     f"<td><code>{html.escape(counts)}</code></td>"
                     f"<td>{html.escape(result)}</td></tr>")
            md.append(f"| {method} | `{params}` | `{counts}` | {result} |")
        h.append("</table>")
        md.append("")
    for caption, rows in rollouts:
        h.append(f"<h3>{html.escape(caption)}</h3>" + _table_html(rows))
        md += [f"### {caption}", "", _table_md(rows), ""]
    return h, md


def write(
    out_dir: str | Path,
    automata: Sequence[Automaton],
    bundle: Bundle,
    rollouts: dict[str, list[tuple[str, list[Row]]]],
    history: Sequence[EvalPoint] = (),
    stages: Sequence[StageRecord] = (),
    title: str = "clare pipeline report",
) -> tuple[Path, Path]:
    """Write ``report.html`` and ``report.md`` (+ ``report_files/`` for the Markdown images)."""
    out = Path(out_dir)
    files = out / "report_files"
    files.mkdir(parents=True, exist_ok=True)
    certs = {c.automaton.name: c for c in bundle.certificates}
    verdict = "PASSED" if bundle.passed else "FAILED"
    h: list[str] = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>"
                    f"{html.escape(title)}</title><style>{CSS}</style></head><body>",
                    f"<h1>{html.escape(title)}</h1>",
                    f"<p>Verification: <span class='{'pass' if bundle.passed else 'fail'}'>"
                    f"{verdict}</span></p>"]
    md: list[str] = [f"# {title}", "", f"Verification: **{verdict}**", ""]
    if stages:
        sh, smd = _stages(stages)
        h += sh
        md += smd
    png = curves_png(history)
    if png is not None:
        (files / "training.png").write_bytes(png)
        h.append("<h2>Training</h2><img alt='training curves' src='data:image/png;base64,"
                 + base64.b64encode(png).decode() + "'>")
        md += ["## Training", "", "![training curves](report_files/training.png)", ""]
    for a in automata:
        ah, amd = _automaton(a, certs.get(a.name), rollouts.get(a.name, []), files)
        h += ah
        md += amd
    h.append("<h2>Certificate</h2><details><summary>certificate.json</summary><pre>"
             + html.escape(json.dumps(bundle.to_dict(), indent=2))
             + "</pre></details></body></html>")
    md += ["## Certificate", "", "See `certificate.json`.", ""]
    html_path, md_path = out / "report.html", out / "report.md"
    html_path.write_text("\n".join(h), encoding="utf-8")
    md_path.write_text("\n".join(md) + "\n", encoding="utf-8")
    return html_path, md_path
