"""NL initialisation from sentences (issue 12, item 4): every check from every sentence start,
per-sentence results in the certificate."""

from __future__ import annotations

import json
from pathlib import Path

from external_models import OffManifold, flag_return

import clare.verify as cv
import clare.verify.sul  # noqa: F401  (cv.sul.Start)
from clare.cli import main

TASK = str(Path(__file__).parents[2] / "examples" / "tasks" / "flag_return.clare")


def test_init_sentences_catch_a_tracker_that_leaves_an_absorbing_state(tmp_path, capsys):
    # The tracker decodes every unseen sentence's state right at step 0 but its h0 is off the
    # trained manifold: from idle_at_base (absorbing) it leaves on found_flag, from explore on
    # on_base. Before, `--init-sentences` ran only the long runs from those starts and reported
    # the first wrong start alone.
    a = flag_return()
    sentences = {s.name: list(s.paraphrases) for s in a.states}
    path = tmp_path / "sentences.json"
    path.write_text(json.dumps(sentences))
    cert_path = tmp_path / "cert.json"
    code = main(["verify", "--model", "external_models:off_manifold", "--task", TASK,
                 "--init-sentences", str(path), "--certificate", str(cert_path),
                 "--epsilon", "0.01", "--robustness-steps", "300"])
    out = capsys.readouterr().out
    assert code == 1
    cert = json.loads(cert_path.read_text())["certificates"][0]
    rows = {(r["start"] or {}).get("sentence"): r for r in cert["starts"] if r["start"] is None
            or r["start"]["sentence"] is not None}
    assert len(cert["starts"]) == 1 + 3 + 6  # initial, three descriptions, six sentences
    assert all(r["passed"] for r in cert["starts"] if r["start"] is None
               or r["start"]["sentence"] is None)  # the grounded starts are exact
    # every unseen sentence of the absorbing state fails one event in, in every check
    for text in sentences["idle_at_base"] + sentences["explore"]:
        row = rows[text]
        assert row["exhaustive"] == 1 and row["statistical"] == 1 and row["robustness"] == 1
    failing = [r for r in cert["starts"] if not r["passed"]]
    assert len(failing) >= 4  # all of them reported, not only the first
    assert f"{len(failing)} of 10 start(s) failed" in out
    exhaustive = next(c for c in cert["checks"] if c["method"] == "exhaustive")
    assert exhaustive["counterexample"]["step"] == 1


def test_every_check_runs_from_every_sentence_start():
    given = {"state": "navigate_home", "sentence": "Agents, return to the home base."}
    report = cv.check(OffManifold(), flag_return(), sentences={given["state"]: [given["sentence"]]},
                      epsilon=0.05, robustness_steps=100)
    # the unseen sentence lands off the manifold: caught from its own start, and only there
    assert not report.passed and all(c.start == cv.sul.Start(**given)
                                     for c in report.counterexamples)
    for v in report:
        starts = v.parameters["starts"]
        assert given in starts and len(starts) == 1 + 3 + 1
        assert len(v.counts["per_start"]) == len(starts)
