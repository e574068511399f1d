"""Write the exploration-flavoured sub-task family (thesis 4.2, figure 4.10; issue 13 item 5).

    .venv/bin/python examples/explore/make_tasks.py

Four tasks of one shape, ``search`` until the team has found every instructed target
(``all_found``, an event of the ``explore`` scenario), then ``hold``; they differ only in the
exploration label their ``search`` state names (a corner ROI, a colour, a count, a confidence),
so a tracker has to keep that label in its hidden state: nothing in the automaton tells the four
``search`` states apart. Writes ``tasks/explore_*.clare`` and ``paraphrases/explore_*.toml``
beside this file: the ``search`` sentences come from the offline exploration generator
(:func:`clare.explore.describe.describe`), ``train`` from the training part of its lexicon and
template cut and ``heldout`` from the held-out part (seed 0, the cut ``clare sentences --explore``
uses), so held-out sentences share no template or lexicon entry with training ones. Deterministic:
running it again writes the same files.
"""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np

from clare.explore.describe import describe, make_split
from clare.explore.labels import ExploreLabel

HERE = Path(__file__).resolve().parent
TRAIN, HELDOUT = 40, 20


def corner(rows: slice, cols: slice) -> np.ndarray:
    g = np.zeros((10, 10), dtype=np.int64)
    g[rows, cols] = 1
    return g


#: task name -> (its canonical search sentence, its label); row 0 of an ROI is the north
LABELS: dict[str, tuple[str, ExploreLabel]] = {
    "explore_ne": ("Explore the north-east corner for three blue targets.",
                   ExploreLabel.make(corner(slice(0, 3), slice(7, 10)), "blue", 3, "high")),
    "explore_sw": ("Explore the south-west corner for two red targets.",
                   ExploreLabel.make(corner(slice(7, 10), slice(0, 3)), "red", 2, "high")),
    "explore_nw": ("Explore the north-west corner for one green target.",
                   ExploreLabel.make(corner(slice(0, 3), slice(0, 3)), "green", 1, "moderate")),
    "explore_se": ("Explore the south-east corner for four yellow targets.",
                   ExploreLabel.make(corner(slice(7, 10), slice(7, 10)), "yellow", 4, "low")),
}

HOLD = "Hold position: every target is found."
HOLD_TRAIN = ["Stay where you are, the search is over.", "All targets found; hold here.",
              "Keep your position now.", "The search is done: do not move."]
HOLD_HELDOUT = ["Remain stationary, nothing is left to find.",
                "Everything has been located, stand by where you are."]
THEN = " When all are found, hold position."

TASK_FILE = '''# {name}: an exploration-flavoured task (thesis 4.2 and figure 4.10), written by
# examples/explore/make_tasks.py. The search state's label: ROI {roi}, colour {colour},
# count {count}, confidence {confidence}.
TASK = "{task}"
EVENTS = ["target_found", "all_found"]
STATES = {{
    "search": "{search}",
    "hold": "{hold}",
}}
INITIAL = "search"
ACCEPTING = ["hold"]
DELTA = {{
    "search": advance_if(has("all_found"), "hold", "search"),
    "hold": "hold",
}}
'''


def sentences(label: ExploreLabel, part: str, n: int, seed: str) -> list[str]:
    """``n`` distinct generator sentences of ``label`` from the ``part`` of the seed-0 cut."""
    lex = make_split(0).part(part)
    rng = random.Random(seed)
    out: list[str] = []
    for _ in range(50 * n):
        text = describe(label, rng, lex)[0]
        if text not in out:
            out.append(text)
        if len(out) == n:
            break
    return out


def toml_list(items: list[str]) -> str:
    return "[\n" + "".join(f"    {_q(s)},\n" for s in items) + "]"


def _q(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def main() -> None:
    (HERE / "tasks").mkdir(exist_ok=True)
    (HERE / "paraphrases").mkdir(exist_ok=True)
    for name, (search, label) in LABELS.items():
        roi = "rows {}-{}, columns {}-{}".format(
            *(int(v) for v in (*np.nonzero(label.grid)[0][[0, -1]],
                               *np.nonzero(label.grid)[1][[0, -1]])))
        (HERE / "tasks" / f"{name}.clare").write_text(TASK_FILE.format(
            name=name, roi=roi, colour=label.colour, count=label.count,
            confidence=label.confidence, task=search[:-1] + ", then hold position.",
            search=search, hold=HOLD), encoding="utf-8")
        tr = sentences(label, "train", TRAIN, f"{name}/train")
        ho = sentences(label, "heldout", HELDOUT, f"{name}/heldout")
        body = [f"# Paraphrases of tasks/{name}.clare, written by make_tasks.py: the search",
                "# sentences are the exploration generator's (train: the training lexicon and",
                "# templates of its seed-0 cut; heldout: the held-out part).", "",
                "[task]", f"train = {toml_list([s + THEN for s in tr[:TRAIN // 2]])}",
                f"heldout = {toml_list([s + THEN for s in ho[:HELDOUT // 2]])}", "",
                "[states.search]", f"train = {toml_list(tr)}", f"heldout = {toml_list(ho)}", "",
                "[states.hold]", f"train = {toml_list(HOLD_TRAIN)}",
                f"heldout = {toml_list(HOLD_HELDOUT)}", ""]
        (HERE / "paraphrases" / f"{name}.toml").write_text("\n".join(body), encoding="utf-8")
        print(f"wrote tasks/{name}.clare and paraphrases/{name}.toml")


if __name__ == "__main__":
    main()
