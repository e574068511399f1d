"""The distillation dataset: walks, sentences and their embeddings (thesis 4.1.3, Table 4.1).

:func:`build` draws training walks and *held-out* walks (a separate random stream) on every
automaton of a family, embeds every sentence once (task and sub-task paraphrases, train and
held-out), and keeps four splits:

- ``train``: the training walks (a fraction start in a random state, see :mod:`.walks`);
- ``val``: held-out walks from the initial state with h0 = 0, phrased with *training* task
  sentences (per-step state accuracy on unseen walks);
- ``val_para``: the same walks phrased with *held-out* task paraphrases (task identification and
  per-step accuracy on sentences nobody trained on);
- ``val_init``: walks from every reachable state with h0 = E(held-out sub-task sentence) (NL
  initialisation, thesis 4.5; a state without held-out sentences uses its training ones, so
  without a paraphrase file this split measures recall, not generalisation).

A walk's Table 4.1 record (W, y, alpha, Q, w, G, E) is :meth:`Dataset.record`. Training resamples
the task sentence W and the sub-task sentences w of every walk at each batch from the training
lists (the record keeps one fixed choice), which costs nothing and shows the model more phrasings.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from clare.automata.automaton import Automaton
from clare.automata.table import bfs_order, lower
from clare.distill.encoders import Encoder
from clare.distill.hold import HoldConfig, dwell_walks, engine_refusals, with_engine
from clare.distill.paraphrases import ParaphraseSet
from clare.distill.paraphrases import load as load_paraphrases
from clare.distill.walks import (
    Coverage,
    Sampler,
    WalkBatch,
    WalkConfig,
    random_walks,
)
from clare.errors import DistillError


@dataclass(frozen=True)
class DataConfig:
    """Sizes of a dataset. Walk counts are per automaton."""

    walks: WalkConfig = field(default_factory=WalkConfig)
    val_walks: int = 200
    init_walks: int = 2
    init_length: int = 6
    #: dwell walks and their sentence starts (:mod:`.hold`), beside ``walks``; off here (the
    #: library's small configs stay as they were), on in ``clare pipeline`` and ``clare distill``
    #: (:data:`.hold.RECIPE`)
    hold: HoldConfig = field(default_factory=lambda: HoldConfig(walks=0))
    #: sentence-engine training sentences added per task and sub-task (:func:`.hold.with_engine`;
    #: 0: only the paraphrase sets' own)
    engine_sentences: int = 0
    #: with engine sentences, also train the engine's sentences to refuse
    #: (:func:`.hold.engine_refusals`); off here, on in the CLI's recipe (:data:`.hold.RECIPE`)
    engine_refusals: bool = False

    def to_dict(self) -> dict[str, object]:
        d: dict[str, object] = {
            "walks": self.walks.__dict__.copy(),
            "val_walks": self.val_walks,
            "init_walks": self.init_walks,
            "init_length": self.init_length,
            "hold": self.hold.to_dict(),
            "engine_sentences": self.engine_sentences,
        }
        if self.engine_refusals:  # absent when off: checkpoints from before it existed resume
            d["engine_refusals"] = True
        return d


@dataclass(frozen=True)
class FamilyInfo:
    """The names a tracker's outputs and inputs use (from :class:`clare.automata.family.Family`)."""

    events: tuple[str, ...]
    states: tuple[str, ...]
    tasks: tuple[str, ...]
    #: per automaton, local state index -> index into ``states``
    state_map: tuple[tuple[int, ...], ...]

    @property
    def labels(self) -> tuple[str, ...]:
        """Output labels in decoder order: tasks, then states."""
        return self.tasks + self.states


def family_info(automata: Sequence[Automaton]) -> FamilyInfo:
    """Event/state unions of a family, via ``clare.automata.family.Family``."""
    if not automata:
        raise DistillError("a family needs at least one automaton")
    names = [a.name or f"task{j}" for j, a in enumerate(automata)]
    if len(set(names)) != len(names):
        raise DistillError(f"automata of a family need distinct names, got {names}")
    fam = _family(automata)
    states = tuple(fam.states)
    state_map = tuple(tuple(int(fam.state_index(s.name)) for s in a.states) for a in automata)
    return FamilyInfo(tuple(fam.events), states, tuple(names), state_map)


def _family(automata: Sequence[Automaton]):  # noqa: ANN202
    from clare.automata.family import Family

    return Family(list(automata))


@dataclass(frozen=True)
class WalkRecord:
    """One generated sequence S_{j,k} as in thesis Table 4.1."""

    W: str  # noqa: N815 - the thesis' symbols
    y: np.ndarray
    alpha: int
    Q: tuple[str, ...]  # noqa: N815
    w: tuple[str, ...]
    G: np.ndarray  # noqa: N815
    E: np.ndarray  # noqa: N815


@dataclass(frozen=True)
class Split:
    """Walks plus one fixed choice of sentence indices: ``task_text[N]`` and, per step,
    ``state_text[N, T+1]`` (-1 padding); ``init_text[N]`` is the h0 sentence or -1 (h0 = 0)."""

    walks: WalkBatch
    task_text: np.ndarray
    state_text: np.ndarray
    init_text: np.ndarray

    def __len__(self) -> int:
        return len(self.walks)


class Dataset:
    """Everything training and validation need (module docstring)."""

    def __init__(
        self,
        automata: Sequence[Automaton],
        info: FamilyInfo,
        paraphrases: Sequence[ParaphraseSet],
        texts: list[str],
        embeddings: np.ndarray,
        splits: dict[str, Split],
        coverage: list[Coverage],
        config: DataConfig,
        seed: int,
        encoder_id: str,
        rejects: np.ndarray | None = None,
        reject_targets: np.ndarray | None = None,
    ) -> None:
        self.automata = tuple(automata)
        self.info = info
        self.paraphrases = tuple(paraphrases)
        self.texts = texts
        self.embeddings = embeddings
        self.splits = splits
        self.coverage = coverage
        self.config = config
        self.seed = seed
        self.encoder_id = encoder_id
        #: sentences to refuse (text indices) and their task targets [K, J]: zeros for a
        #: sentence that means no task, 1/2 on each of two tasks it names equally
        self.rejects = np.zeros(0, dtype=np.int64) if rejects is None else rejects
        self.reject_targets = (np.zeros((0, len(automata)), dtype=np.float32)
                               if reject_targets is None else reject_targets)
        index = {t: i for i, t in enumerate(texts)}
        self.task_train, self.task_heldout, self.state_train, self.state_heldout = (
            _index_tables(automata, paraphrases, index))

    @property
    def dim(self) -> int:
        return int(self.embeddings.shape[1])

    def record(self, split: str, k: int) -> WalkRecord:
        """The Table 4.1 record of walk ``k`` of a split."""
        s = self.splits[split]
        j = int(s.walks.task[k])
        n = int(s.walks.lengths[k])
        a = self.automata[j]
        q = s.walks.states[k, : n + 1]
        w_idx = s.state_text[k, : n + 1]
        return WalkRecord(
            W=self.texts[int(s.task_text[k])],
            y=self.embeddings[int(s.task_text[k])],
            alpha=j,
            Q=tuple(a.states[int(x)].name for x in q),
            w=tuple(self.texts[int(i)] for i in w_idx),
            G=self.embeddings[w_idx],
            E=s.walks.events[k, :n],
        )

    def summary(self) -> dict[str, object]:
        return {
            "seed": self.seed,
            "encoder": self.encoder_id,
            "config": self.config.to_dict(),
            "sizes": {name: len(s) for name, s in self.splits.items()},
            "sentences": len(self.texts),
            "rejects": int(len(self.rejects)),
            "paraphrases": {a.name: p.counts() for a, p in
                            zip(self.automata, self.paraphrases, strict=True)},
            "coverage": [c.to_dict() for c in self.coverage],
        }


def _index_tables(
    automata: Sequence[Automaton], paraphrases: Sequence[ParaphraseSet], index: dict[str, int],
) -> tuple[list, list, list, list]:
    """Sentence indices: task train/held-out per automaton, state train/held-out per
    (automaton, local state)."""
    def ids(texts: Sequence[str]) -> np.ndarray:
        return np.array([index[t] for t in texts], dtype=np.int64)

    pairs = list(zip(automata, paraphrases, strict=True))
    return (
        [ids(p.task_train) for p in paraphrases],
        [ids(p.task_heldout) for p in paraphrases],
        [[ids(p.states_train[s.name]) for s in a.states] for a, p in pairs],
        [[ids(p.states_heldout[s.name]) for s in a.states] for a, p in pairs],
    )


def _choose(rng: np.random.Generator, pool: np.ndarray) -> int:
    return int(pool[rng.integers(len(pool))])


def build(
    automata: Sequence[Automaton],
    encoder: Encoder,
    config: DataConfig | None = None,
    seed: int = 0,
    paraphrases: Sequence[ParaphraseSet] | None = None,
    rejects: Sequence[tuple[str, tuple[str, ...]]] = (),
) -> Dataset:
    """Draw walks, collect and embed sentences, and split (module docstring). ``rejects``:
    (sentence, the tasks it names equally; () for none) pairs a tracker must refuse."""
    config = config or DataConfig()
    automata = list(automata)
    info = family_info(automata)
    if paraphrases is None:
        paraphrases = [load_paraphrases(a) for a in automata]
    if len(paraphrases) != len(automata):
        raise DistillError("one paraphrase set per automaton is needed")
    if config.engine_sentences > 0:
        paraphrases = [with_engine(a, p, config.engine_sentences, seed)
                       for a, p in zip(automata, paraphrases, strict=True)]
        if config.engine_refusals and not rejects:
            rejects = engine_refusals(automata, config.engine_sentences, seed)
    texts: list[str] = []
    for p in paraphrases:
        texts += [*p.task_train, *p.task_heldout]
        for name in p.states_train:
            texts += [*p.states_train[name], *p.states_heldout[name]]
    texts += [t for t, _ in rejects]
    texts = list(dict.fromkeys(texts))
    embeddings = np.asarray(encoder.encode(texts), dtype=np.float32)
    if embeddings.shape != (len(texts), encoder.dim):
        raise DistillError(f"encoder {encoder.id} returned shape {embeddings.shape}")
    index = {t: i for i, t in enumerate(texts)}
    names = [a.name or f"task{j}" for j, a in enumerate(automata)]
    rej = np.array([index[t] for t, _ in rejects], dtype=np.int64)
    rej_t = np.zeros((len(rejects), len(automata)), dtype=np.float32)
    for k, (_, tasks) in enumerate(rejects):
        unknown = [x for x in tasks if x not in names]
        if unknown:
            raise DistillError(f"reject sentence names unknown tasks {unknown}")
        for x in tasks:
            rej_t[k, names.index(x)] = 1.0 / len(tasks)

    root = np.random.SeedSequence(seed)
    # a fifth stream for the dwell walks leaves the first four (and their walks) as they were
    s_train, s_val, s_init, s_text, s_hold = (np.random.default_rng(s) for s in root.spawn(5))
    train_walks, cov = random_walks(automata, info.events, config.walks, s_train)
    held_walks = dwell_walks(automata, info.events, config.hold, s_hold)
    if held_walks is not None:
        train_walks = WalkBatch.concat([train_walks, held_walks])
    val_cfg = WalkConfig(**{**config.walks.__dict__, "walks": config.val_walks,
                            "random_start": 0.0})
    val_walks, _ = random_walks(automata, info.events, val_cfg, s_val)
    if held_walks is not None:  # the held-out walks hold states too (a quarter as many)
        val_hold = replace(config.hold, walks=max(1, config.hold.walks // 4), sentence_start=0.0)
        extra = dwell_walks(automata, info.events, val_hold, s_hold)
        if extra is not None:
            val_walks = WalkBatch.concat([val_walks, extra])

    task_train, task_held, st_train, st_held = _index_tables(automata, paraphrases, index)

    def state_texts(w: WalkBatch) -> np.ndarray:
        out = np.full(w.states.shape, -1, dtype=np.int64)
        for k in range(len(w)):
            j = int(w.task[k])
            for t in range(int(w.lengths[k]) + 1):
                out[k, t] = _choose(s_text, st_train[j][int(w.states[k, t])])
        return out

    def task_texts(w: WalkBatch, pools: list[np.ndarray]) -> np.ndarray:
        return np.array([_choose(s_text, pools[int(j)]) for j in w.task], dtype=np.int64)

    splits: dict[str, Split] = {}
    tr_init = np.full(len(train_walks), -1, dtype=np.int64)
    tr_states = state_texts(train_walks)
    tr_init[train_walks.random_start] = tr_states[train_walks.random_start, 0]
    splits["train"] = Split(train_walks, task_texts(train_walks, task_train), tr_states, tr_init)
    none = np.full(len(val_walks), -1, dtype=np.int64)
    val_states = state_texts(val_walks)
    splits["val"] = Split(val_walks, task_texts(val_walks, task_train), val_states, none)
    if all(len(p) for p in task_held):
        splits["val_para"] = Split(val_walks, task_texts(val_walks, task_held), val_states, none)

    # NL initialisation: every reachable state x every held-out sentence of it (or, if a state has
    # none, its training sentences) x ``init_walks`` continuations.
    parts, inits, tasks = [], [], []
    for j, a in enumerate(automata):
        for q in bfs_order(lower(a)).tolist():  # the reachable states, BFS order
            pool = st_held[j][q] if len(st_held[j][q]) else st_train[j][q]
            for text in pool:
                for _ in range(config.init_walks):
                    parts.append((j, q))
                    inits.append(int(text))
                    tasks.append(_choose(s_init, task_train[j]))
    if parts:
        init_walks = _walks_from(automata, info.events, parts, config, s_init)
        init_states = state_texts(init_walks)
        splits["val_init"] = Split(init_walks, np.array(tasks, dtype=np.int64), init_states,
                                   np.array(inits, dtype=np.int64))
    return Dataset(automata, info, paraphrases, texts, embeddings, splits, cov, config, seed,
                   encoder.id, rej, rej_t)


def _walks_from(
    automata: Sequence[Automaton], events: Sequence[str], starts: list[tuple[int, int]],
    config: DataConfig, rng: np.random.Generator,
) -> WalkBatch:
    """One walk of ``config.init_length`` steps from each (automaton, state) in ``starts``."""
    samplers = {j: Sampler(automata[j], events) for j in {j for j, _ in starts}}
    n, T = len(starts), config.init_length
    states = np.full((n, T + 1), -1, dtype=np.int32)
    ev = np.zeros((n, T, len(events)), dtype=bool)
    for k, (j, q) in enumerate(starts):
        s = samplers[j]
        states[k, 0] = q
        for t in range(T):
            loops = s.loops[q]
            if len(loops) and rng.random() < config.walks.dwell:
                c = int(rng.choice(loops))
            else:
                c = int(rng.integers(automata[j].alphabet.size))
            ev[k, t] = s.vector(c, rng, config.walks.quiet)
            q = int(s.table[q, c])
            states[k, t + 1] = q
    task = np.array([j for j, _ in starts], dtype=np.int32)
    random_start = np.array([q != automata[j].initial for j, q in starts], dtype=bool)
    return WalkBatch(task, states, ev, np.full(n, T, dtype=np.int32), random_start)
