"""Training walks for what the verifier does after a start: long dwells, and starts from many
sentences (issue 12, item 2; docs/distill.md, *Holding a state*).

Two kinds of walk join the training walks of :mod:`.walks`:

- **Dwell walks**: walks of ``length`` steps from the verifier's own distribution
  (:class:`clare.verify.walks.WalkSampler`, the robustness check's dwell walks: least-used
  transition first, the read events held in runs of geometric length, mean ``run_mean``, unread
  events redrawn at every step). Training walks were at most 64 steps and latent grounding
  replaced h by a sentence embedding every 4 steps on average, so the GRU never ran more than a
  few steps on its own; under an input held for hundreds of steps it drifted (flag_return after
  1,062 steps of ``on_base``). Dwell walks are never grounded (:class:`clare.distill.train.Trainer`
  batches walks longer than the data's ``long_length`` apart and does not ground them), and every
  step is supervised.
- **Sentence starts**: a fraction ``sentence_start`` of the dwell walks starts in a uniformly
  chosen reachable state from h0 = E(one of that state's training sentences), resampled at every
  batch like every NL-initialised walk, so the dynamics after the start step from any sentence
  are trained, not only the decoded start.

The training sentences themselves grow with ``DataConfig.engine_sentences``:
:func:`with_engine` adds the sentence engine's (:mod:`.sentences`) *training* split to every
task and sub-task of a paraphrase set, dropping any sentence that is an exact or near duplicate
(same content words) of one of the set's held-out sentences, so nothing held out is trained on.
The engine rewrites every training sentence of a label, not only its canonical one, the ``n``
shared evenly, so that the added sentences carry the shapes of the hand-written ones too, not
only the description's in many words. With ``DataConfig.engine_refusals`` (``--refusals``) it
also adds sentences to refuse (:func:`engine_refusals`: off-topic orders and orders that name
two tasks equally), as ``clare distill --sentences`` does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np

from clare.automata.automaton import Automaton
from clare.automata.table import bfs_order, lower
from clare.distill.paraphrases import ParaphraseSet
from clare.distill.walks import WalkBatch
from clare.errors import DistillError


@dataclass(frozen=True)
class HoldConfig:
    """Dwell walks per automaton (module docstring); ``walks = 0`` turns them off."""

    walks: int = 64
    length: int = 256
    run_mean: float = 64.0
    sentence_start: float = 0.5
    #: probability of each event the automaton does not read (the verifier's default)
    noise: float = 0.5

    def __post_init__(self) -> None:
        if self.walks < 0 or self.length < 1 or self.run_mean < 1:
            raise DistillError("hold: walks >= 0, length >= 1 and run_mean >= 1 are needed")
        for name in ("sentence_start", "noise"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise DistillError(f"hold: {name} must be a probability")

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


#: what ``clare pipeline`` and ``clare distill`` train with (``DataConfig(**RECIPE)``): 64 dwell
#: walks of 256 steps per automaton, 400 engine sentences per label, and the engine's sentences
#: to refuse (``--no-refusals`` turns them off)
RECIPE: dict[str, object] = {"hold": HoldConfig(), "engine_sentences": 400,
                             "engine_refusals": True}


def dwell_walks(
    automata: Sequence[Automaton], family_events: Sequence[str], config: HoldConfig,
    rng: np.random.Generator,
) -> WalkBatch | None:
    """``config.walks`` dwell walks of ``config.length`` steps per automaton (None if 0)."""
    from clare.verify.pair import Pair
    from clare.verify.sul import DFASUL
    from clare.verify.walks import WalkSampler

    if config.walks == 0:
        return None
    parts = []
    for j, a in enumerate(automata):
        pair = Pair(a, DFASUL(a, family_events))
        sampler = WalkSampler(pair, noise=config.noise)
        reach = bfs_order(lower(a)).tolist()  # reachable states, BFS order
        nl = rng.random(config.walks) < config.sentence_start
        starts = np.where(nl, rng.choice(reach, size=config.walks), a.initial)
        for q0 in np.unique(starts):
            rows = int((starts == q0).sum())
            words, lengths = sampler.sample(rows, config.length, rng, int(q0),
                                            min_length=config.length, run_mean=config.run_mean)
            states = np.full((rows, config.length + 1), int(q0), dtype=np.int32)
            q = np.full(rows, int(q0), dtype=np.int64)
            for t in range(config.length):
                q = pair.spec_sul.step(q, words[:, t])
                states[:, t + 1] = q
            parts.append(WalkBatch(np.full(rows, j, dtype=np.int32), states, words,
                                   lengths.astype(np.int32),
                                   np.full(rows, int(q0) != a.initial, dtype=bool)))
    return WalkBatch.concat(parts)


def with_engine(a: Automaton, p: ParaphraseSet, n: int, seed: int = 0) -> ParaphraseSet:
    """``p`` plus up to ``n`` engine training sentences per label of ``a`` (module docstring)."""
    from clare.distill import sentences as engine

    if n <= 0:
        return p
    name = a.name or "task"
    cut = engine.make_split(seed)
    held = {engine.near_key(t) for t in p.task_heldout}
    for texts in p.states_heldout.values():
        held |= {engine.near_key(t) for t in texts}

    def more(state: str | None, text: str, have: tuple[str, ...]) -> tuple[str, ...]:
        seeds = list(dict.fromkeys((text, *have)))
        keys = {engine.near_key(t) for t in have} | held
        keep: list[str] = []
        for i, seed_text in enumerate(seeds):
            k = n // len(seeds) + (i < n % len(seeds))
            for s in engine.generate(engine.Label(name, state, seed_text), k, "train", seed, cut):
                key = engine.near_key(s.text)
                if key not in keys:
                    keys.add(key)
                    keep.append(s.text)
        return (*have, *keep)

    states = {s.name: more(s.name, s.description or s.name.replace("_", " "),
                           p.states_train[s.name]) for s in a.states}
    return replace(p, task_train=more(None, a.task or name, p.task_train), states_train=states)


def engine_refusals(automata: Sequence[Automaton], n: int,
                    seed: int = 0) -> list[tuple[str, tuple[str, ...]]]:
    """A quarter of ``n`` off-topic orders and as many that name two of the family's tasks
    equally, from the engine's training split: the sentences ``Tracker.reset(threshold=...)``
    must refuse, trained with the paraphrase sets as ``clare distill --sentences`` trains them."""
    from clare.distill import sentences as engine

    if n <= 0:
        return []
    cut, k = engine.make_split(seed), max(1, n // 4)
    return engine.refusals(engine.off_topic(k, "train", seed, cut)
                           + engine.ambiguous(automata, k, "train", seed, cut))
