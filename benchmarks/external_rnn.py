"""Benchmark: a user's own RNN checked by clare's default suite and by AALpy 2.0's oracles, side
by side (issue 18).

Three plain PyTorch models (``nn.GRUCell(4 -> 64)`` + linear decoder) trained on flag_return by
the recipe of ``tests/verify/external_models.py`` (full size): ``good``, ``short`` (walks of <= 4
steps only: drifts), ``missing`` (never saw ``flag_dropped`` right after ``found_flag``). Each is
checked by

- clare: ``clare.verify.check(model, task)`` at the defaults (exhaustive depth 6, statistical
  epsilon = delta = 1e-3, robustness 10^4-step coverage and dwell runs), and
  ``clare.verify.extract.extract`` (L* + W-method + conformance walks) at its defaults;
- AALpy, with the model as a one-word-at-a-time ``SUL`` over the 16 event vectors and the spec as
  the hypothesis: ``RandomWalkEqOracle`` (5000 steps, AALpy's default), ``RandomWordEqOracle``
  (500 words of 10..30 steps, its default), ``WMethodEqOracle`` (3 + 2 states), and L* with the
  random-walk oracle (at most 8 learning rounds: on a drifting model each round adds states
  and queries over 16 letters, and 30 rounds ran for more than 10 minutes) followed by
  ``bisimilar(learned, spec)``.

Prints, per model and method: detected or not, seconds, counterexample length (AALpy's as found,
clare's after shrinking).

    .venv/bin/python benchmarks/external_rnn.py [--hidden 64] [--steps 600] [--seed 0]
                                                [--variants good short missing]
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).parents[1] / "tests" / "verify"))

from external_models import EVENTS, flag_return, train  # noqa: E402

import clare.verify as cv  # noqa: E402
from clare.verify import extract  # noqa: E402
from clare.verify.adapt import pair_for  # noqa: E402

LETTERS = list(itertools.product((False, True), repeat=len(EVENTS)))


def aalpy_spec(a):
    """flag_return as an AALpy Moore machine over the 16 event vectors."""
    from aalpy.automata import MooreMachine, MooreState

    states = [MooreState(s.name, output=s.name) for s in a.states]
    for q, st in enumerate(states):
        for letter in LETTERS:
            st.transitions[letter] = states[a.step(q, dict(zip(EVENTS, letter, strict=True)))]
    machine = MooreMachine(states[a.initial], states)
    machine.compute_prefixes()  # the W-method oracle reads state.prefix
    return machine


def aalpy_sul(model, a):
    from aalpy.base import SUL

    class ModelSUL(SUL):
        def pre(self):
            self.h = model.initial_hidden(1)

        def post(self):
            pass

        def step(self, letter):
            with torch.no_grad():
                if letter is not None:
                    self.h = model.step_hidden(self.h, torch.tensor([letter], dtype=torch.float32))
                return a.states[int(model.decode(self.h)[0])].name

    return ModelSUL()


def run_aalpy(model, a):
    from aalpy.learning_algs import run_Lstar
    from aalpy.oracles import RandomWalkEqOracle, RandomWordEqOracle, WMethodEqOracle
    from aalpy.utils import bisimilar

    spec = aalpy_spec(a)
    rows = []
    oracles = {
        "AALpy random walk (5000 steps)": lambda s: RandomWalkEqOracle(LETTERS, s, 5000),
        "AALpy random words (500 x 10..30)": lambda s: RandomWordEqOracle(LETTERS, s, 500),
        "AALpy W-method (5 states)": lambda s: WMethodEqOracle(LETTERS, s, a.num_states + 2),
    }
    for name, make in oracles.items():
        sul = aalpy_sul(model, a)
        t0 = time.perf_counter()
        cex = make(sul).find_cex(spec)
        rows.append((name, cex is not None, time.perf_counter() - t0,
                     None if cex is None else len(cex)))
    sul = aalpy_sul(model, a)
    t0 = time.perf_counter()
    learned = run_Lstar(LETTERS, sul, RandomWalkEqOracle(LETTERS, sul, 5000),
                        automaton_type="moore", print_level=0, max_learning_rounds=8)
    cex = bisimilar(learned, spec, return_cex=True)
    rows.append(("AALpy L* + bisimilar", cex is not None, time.perf_counter() - t0,
                 None if cex is None else len(cex)))
    return rows


def run_clare(model, a):
    rows = []
    t0 = time.perf_counter()
    report = cv.check(model, a)
    c = report.counterexample
    rows.append(("clare check (defaults)", not report.passed, time.perf_counter() - t0,
                 None if c is None else len(c.word)))
    t0 = time.perf_counter()
    x = extract.extract(pair_for(model, a))
    c = x.verdict.counterexample
    rows.append(("clare L* extraction (defaults)", c is not None, time.perf_counter() - t0,
                 None if c is None else len(c.word)))
    return rows, report.counterexample


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hidden", type=int, default=64)
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--variants", nargs="+", default=["good", "short", "missing"],
                    choices=["good", "short", "missing"])
    args = ap.parse_args()
    torch.set_num_threads(1)
    a = flag_return()
    print("| model | method | detected | seconds | counterexample steps |")
    print("|---|---|---|---|---|")
    for variant in args.variants:
        t0 = time.perf_counter()
        model = train(variant, hidden=args.hidden, steps=args.steps, seed=args.seed)
        print(f"| {variant} | (training) | | {time.perf_counter() - t0:.1f} | |", flush=True)
        clare_rows, cex = run_clare(model, a)
        rows = clare_rows + run_aalpy(model, a)
        for name, found, secs, length in rows:
            print(f"| {variant} | {name} | {'yes' if found else 'no'} | {secs:.2f} | "
                  f"{'' if length is None else length} |", flush=True)
        if cex is not None:
            print(f"|  | clare's counterexample: {cex.describe(0)} | | | |", flush=True)


if __name__ == "__main__":
    main()
