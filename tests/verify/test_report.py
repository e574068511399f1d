"""The report's drawings: a counterexample's path is highlighted on the automaton."""

from __future__ import annotations

from clare.verify import report
from clare.verify.counterexample import Counterexample


def test_counterexample_path_is_drawn_in_red(flag_return_automaton):
    a = flag_return_automaton
    cex = Counterexample(word=(frozenset({"found_flag"}), frozenset({"flag_dropped"})), step=2,
                         expected="explore", got="idle_at_base",
                         path=("explore", "navigate_home", "explore"))
    dot = report.highlighted_dot(a, cex)
    red = [line for line in dot.splitlines() if report.RED in line]
    assert any("explore -> navigate_home" in line and "step 1" in line for line in red)
    assert any("navigate_home -> explore" in line and "step 2" in line for line in red)
    assert not any("-> idle_at_base" in line for line in red)
    assert any(line.strip().startswith("explore [") and "filled" in line for line in red)
    assert report.highlighted_dot(a, None) == report.highlighted_dot(a, None).replace(
        report.RED, "")


def test_svg_is_inlinable(flag_return_automaton):
    drawing = report.svg(report.highlighted_dot(flag_return_automaton, None))
    assert drawing.startswith("<svg") and drawing.rstrip().endswith("</svg>")


def test_training_curves_are_a_png():
    from clare.distill.results import EvalPoint

    history = [EvalPoint.from_dict({"step": s, "train_loss": 1 / s,
                                    "val": {"loss": 1 / s, "state_acc": 0.5, "walk_acc": 0.2}})
               for s in (1, 2, 3)]
    assert report.curves_png(history)[:8] == b"\x89PNG\r\n\x1a\n"
    assert report.curves_png([]) is None
