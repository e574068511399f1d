"""The standard battery: every checker on one (spec, system) pair, with the defaults of
:mod:`clare.verify.settings` (re-exported here as :class:`SuiteConfig`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from clare.verify import closure, exhaustive, extract, robustness, statistical
from clare.verify.counterexample import Verdict
from clare.verify.pair import Pair, nl_starts
from clare.verify.settings import DEFAULTS, SuiteConfig
from clare.verify.sul import Start

__all__ = ["DEFAULTS", "SuiteConfig", "methods", "run", "starts_for"]


def starts_for(pair: Pair, sentences: dict[str, list[str]] | None = None) -> list[Start | None]:
    """Every start the suite checks: the initial state; for a system that takes sentences also
    every state's description and every given sentence (default: the task file's paraphrases of
    each state; states the spec lacks are skipped). A system without sentence input: the initial
    state alone."""
    starts = pair.starts()
    if not pair.takes_sentences:
        return starts
    if sentences is None:  # the task file's own paraphrases of each state
        sentences = {s.name: list(s.paraphrases) for s in pair.spec.states if s.paraphrases}
    known = {s.name for s in pair.spec.states}
    extra = nl_starts(pair.spec, {k: v for k, v in sentences.items() if k in known},
                      include_initial=False) if sentences else []
    return _dedupe(starts + extra)


def methods(config: SuiteConfig) -> list[str]:
    """The checks ``config`` runs, in the order :func:`run` runs them."""
    return [m for m, on in (("closure", config.closure),
                            ("exhaustive", config.depth is not None),
                            ("statistical", config.epsilon is not None),
                            ("robustness", bool(config.robustness_steps)),
                            ("extraction", config.extract)) if on]


def run(
    pair: Pair,
    config: SuiteConfig = DEFAULTS,
    sentences: dict[str, list[str]] | None = None,
    extractions: list[extract.ExtractedMachine] | None = None,
    on_check: Callable[[str], None] | None = None,
) -> list[Verdict]:
    """Closure (where it applies: :func:`clare.verify.closure.applies`), exhaustive,
    statistical, robustness (and extraction when asked) on ``pair``, each from
    every start of :func:`starts_for` (``sentences``: state name -> sentences for NL
    initialisation), so every sentence gets its decoded start, the exhaustive words, its share
    of the statistical words and the long runs. The extracted machine (from the initial state) is
    appended to ``extractions`` when given; ``on_check(method)`` is called after each check
    (progress bars)."""
    starts = starts_for(pair, sentences)
    verdicts: list[Verdict] = []
    done = on_check or (lambda _method: None)
    if config.closure:
        if closure.applies(pair):
            verdicts.append(closure.check(pair, starts))
        done("closure")
    if config.depth is not None:
        verdicts.append(exhaustive.check(pair, config.depth, starts))
        done("exhaustive")
    if config.epsilon is not None:
        verdicts.append(statistical.check(
            pair, config.epsilon, config.delta, config.max_length, starts, seed=config.seed,
            noise=config.noise, mean_length=config.mean_length,
            run_fraction=config.run_fraction, run_mean=config.run_mean,
        ))
        done("statistical")
    if config.robustness_steps:
        verdicts.append(robustness.check(
            pair, config.robustness_steps, config.robustness_words, starts,
            seed=config.seed, noise=config.noise, dwell_mean=config.dwell_mean,
        ))
        done("robustness")
    if config.extract:
        x = extract.extract(pair, extra_states=config.extra_states,
                            conformance_words=config.conformance_words, seed=config.seed)
        verdicts.append(x.verdict)
        if extractions is not None:
            extractions.append(x)
        done("extraction")
    return verdicts


def _dedupe(starts: Sequence[Start | None]) -> list[Start | None]:
    out: list[Start | None] = []
    for s in starts:
        if s not in out:
            out.append(s)
    return out
