"""Inference with a distilled model: one robot or many, one task or several (thesis 4.5).

High level (numpy in, numpy out)::

    tracker = Tracker.load("runs/ctf")
    state, probs, h = tracker.reset("Find the flag and defend it.", init_text=None, batch=4)
    state, probs, h = tracker.step(events)      # events: bool [B, len(tracker.events)]

``state`` indexes ``tracker.states`` (the family's union of state names), ``probs`` is
``[B, len(tracker.labels)]`` over ``tracker.labels`` = task names then state names (thesis figures
4.8/4.9), ``h`` is the hidden state ``[B, d]``. ``reset`` returns the initial step (after the
start step, see :mod:`clare.distill.model`). ``task_text``/``init_text`` may be one string for all
robots or one per robot; ``init_text`` entries may be None (h0 = 0, the initial state).

Low level, batched, hidden state in / hidden state out (torch, no grad, CPU; for ``clare.verify``
and simulators; ``ctx`` rows broadcast, so one task context serves 10^5 hidden states)::

    ctx = tracker.context(task_texts)              # [B|1, 3d]  (W_y y + b, once per task)
    h   = tracker.start(ctx, init=None, batch=B)   # [B, d]     (h0 = 0 or E(init), start step)
    h   = tracker.advance(h, events, ctx)          # [B, d]     (one event step)
    out = tracker.outputs(h)                       # Decoded(state[B], task[B], probs[B, L])

Bound to one task, with the ``initial_hidden`` / ``step_hidden`` / ``decode`` protocol of
``clare.verify.sul.TorchSUL``::

    model = tracker.bind("Find the flag and defend it.")
    h = model.initial_hidden(batch, sentence=None)  # [B, d]
    h = model.step_hidden(h, events)                # events [B, n] bool/float
    model.decode(h)                                 # LongTensor [B] into model.labels (states)
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from clare.distill.checkpoint import finite, read_model
from clare.distill.model import TrackerNet
from clare.distill.starts import snapping
from clare.distill.stepping import snapping_steps
from clare.errors import DistillError

TextOrTexts = str | Sequence[str | None] | np.ndarray | torch.Tensor | None


#: Default confidence below which ``clare rollout`` refuses a start (``Tracker.reset(threshold)``)
THRESHOLD = 0.6


class StartRefused(DistillError):
    """A task or start-state sentence decodes to no task, or to two about equally: nothing runs.
    ``decision`` is the :class:`StartDecision` of the first robot refused."""

    def __init__(self, message: str, decision: StartDecision, *, hint: str | None = None) -> None:
        super().__init__(message, hint=hint)
        self.decision = decision


@dataclass(frozen=True)
class StartDecision:
    """What the start step decoded for one robot: the task and the start state with their
    probabilities, and the runners-up (the output of thesis 4.5's NL initialisation).

    ``*_p`` is the output's probability (a sigmoid for the BCE loss, a softmax for CE);
    ``*_share`` its share of its block (p / sum p), which is 1/2 when two candidates are equally
    likely; the confidence is the smaller of the two."""

    task: str
    task_p: float
    task_share: float
    task_second: str
    task_second_p: float
    state: str
    state_p: float
    state_share: float
    state_second: str
    state_second_p: float
    snapped: bool = False

    @property
    def task_confidence(self) -> float:
        return min(self.task_p, self.task_share)

    @property
    def state_confidence(self) -> float:
        return min(self.state_p, self.state_share)

    def to_dict(self) -> dict[str, object]:
        return {"task": self.task, "task_p": round(self.task_p, 6),
                "task_confidence": round(self.task_confidence, 6),
                "task_second": [self.task_second, round(self.task_second_p, 6)],
                "state": self.state, "state_p": round(self.state_p, 6),
                "state_confidence": round(self.state_confidence, 6),
                "state_second": [self.state_second, round(self.state_second_p, 6)],
                "snapped": self.snapped}


@dataclass(frozen=True)
class Decoded:
    """Decoded outputs of a batch: state and task indices, and the output probabilities."""

    state: torch.Tensor
    task: torch.Tensor
    probs: torch.Tensor


class Tracker:
    """A loaded model plus its encoder (module docstring)."""

    def __init__(self, net: TrackerNet, meta: dict[str, Any], encoder: Any = None) -> None:
        self.net = net.eval()
        for p in self.net.parameters():
            p.requires_grad_(False)
        self.meta = meta
        fam = meta["family"]
        self.events: tuple[str, ...] = tuple(fam["events"])
        self.states: tuple[str, ...] = tuple(fam["states"])
        self.tasks: tuple[str, ...] = tuple(fam["tasks"])
        self.labels: tuple[str, ...] = self.tasks + self.states
        self.automata_info: list[dict] = meta.get("automata", [])
        self.loss_kind = meta.get("train", {}).get("loss", "bce")
        self._encoder = encoder
        self._h: torch.Tensor | None = None
        self._ctx: torch.Tensor | None = None
        self._embed_cache: dict[str, torch.Tensor] = {}
        #: what the last ``reset`` decoded, one per robot
        self.decisions: list[StartDecision] = []
        #: rows per chunk of a large batched step (see ``advance``)
        self.chunk = 128
        #: whether :meth:`step` snaps (:mod:`clare.distill.stepping`), and each robot's task
        self._step_snap = False
        self._task_idx: torch.Tensor | None = None
        self._tables: dict[int, tuple[torch.Tensor, torch.Tensor]] = {}
        self._table_outputs: dict[int, Decoded] = {}

    # -- loading -----------------------------------------------------------------------------

    @classmethod
    def load(cls, model_dir: str | Path, encoder: Any = None,
             cache_dir: str | Path | None = None) -> Tracker:
        """Load ``model_dir``; the encoder named in its metadata is loaded lazily (offline)."""
        loaded = read_model(model_dir)  # metadata schema, tensor shapes and finiteness
        net = TrackerNet(loaded.config)
        try:
            net.load_state_dict(loaded.state)
        except RuntimeError as err:
            raise DistillError(f"{model_dir}: weights do not match the metadata: {err}") from None
        tracker = cls(net, loaded.meta, encoder)
        tracker._cache_dir = cache_dir
        return tracker

    @property
    def family(self) -> dict[str, Any]:
        """Events, states, tasks and per-automaton info (hash, descriptions) of the family."""
        return {"events": self.events, "states": self.states, "tasks": self.tasks,
                "automata": self.automata_info}

    @property
    def dim(self) -> int:
        return self.net.dim

    @property
    def encoder(self) -> Any:
        if self._encoder is None:
            from clare.distill.encoders import get_encoder

            enc = self.meta["encoder"]
            self._encoder = get_encoder(enc["id"], cache_dir=getattr(self, "_cache_dir", None))
            if self._encoder.dim != enc["dim"]:
                raise DistillError(
                    f"encoder {enc['id']} has dimension {self._encoder.dim}, "
                    f"the model was trained with {enc['dim']}")
        return self._encoder

    def automata(self) -> list[Any]:
        """The family's automata, rebuilt from the IR stored in the metadata."""
        from clare.automata.io_json import from_dict

        out = []
        for info in self.automata_info:
            if info.get("ir") is None:
                raise DistillError(f"the model stores no IR for automaton {info['name']!r}")
            out.append(from_dict(info["ir"]))
        return out

    def description(self, task: int | str, state: int | str) -> str:
        """The description of ``state`` in task ``task`` (empty if that task has no such state)."""
        j = task if isinstance(task, int) else self.tasks.index(task)
        name = self.states[state] if isinstance(state, int) else state
        for s in self.automata_info[j]["states"]:
            if s["name"] == name:
                return s["description"]
        return ""

    # -- sentences -> tensors ----------------------------------------------------------------

    def embed(self, texts: Sequence[str]) -> torch.Tensor:
        """Sentence embeddings ``[N, d]`` (memoised per text)."""
        todo = [t for t in dict.fromkeys(texts) if t not in self._embed_cache]
        if todo:
            vecs = self.encoder.encode(todo)
            for t, v in zip(todo, vecs, strict=True):
                self._embed_cache[t] = torch.as_tensor(np.asarray(v, dtype=np.float32))
        if not texts:
            return torch.zeros(0, self.dim)
        return torch.stack([self._embed_cache[t] for t in texts])

    def _vectors(self, x: TextOrTexts, batch: int | None) -> tuple[torch.Tensor, torch.Tensor]:
        """Embeddings [B|1, d] and a mask of rows given (None entries are zero rows)."""
        if isinstance(x, str):
            return self.embed([x]), torch.ones(1, dtype=torch.bool)
        if isinstance(x, np.ndarray | torch.Tensor):
            t = torch.as_tensor(np.asarray(x, dtype=np.float32) if isinstance(x, np.ndarray)
                                else x.float())
            t = t[None] if t.dim() == 1 else t
            return t, torch.ones(t.shape[0], dtype=torch.bool)
        items = list(x)
        mask = torch.tensor([s is not None for s in items], dtype=torch.bool)
        out = torch.zeros(len(items), self.dim)
        given = [s for s in items if s is not None]
        if given:
            out[mask] = self.embed(given)
        return out, mask

    # -- low level ---------------------------------------------------------------------------

    @torch.no_grad()
    def context(self, task: TextOrTexts) -> torch.Tensor:
        """c = W_y E(task) + b, ``[B, 3d]`` (``task``: text(s) or embeddings ``[B, d]``)."""
        if task is None:
            raise DistillError("a task sentence is needed")
        y, mask = self._vectors(task, None)
        if not bool(mask.all()):
            raise DistillError("every robot needs a task sentence")
        return _checked(self.net.context(y), "task context")

    @torch.no_grad()
    def start(self, ctx: torch.Tensor, init: TextOrTexts = None,
              batch: int | None = None) -> torch.Tensor:
        """Hidden states after the start step: h0 = 0, or E(init) (thesis 4.5)."""
        rows = max(ctx.shape[0], batch or 1)
        if init is None:
            h0 = torch.zeros(rows, self.dim)
        else:
            h0, _ = self._vectors(init, None)
            rows = max(rows, h0.shape[0])
            h0 = h0.expand(rows, -1) if h0.shape[0] == 1 else h0
        if h0.shape[0] != rows:
            raise DistillError(f"{h0.shape[0]} init sentences for a batch of {rows}")
        ctx = ctx.expand(rows, -1) if ctx.shape[0] == 1 else ctx
        if ctx.shape[0] != rows:
            raise DistillError(f"{ctx.shape[0]} task contexts for a batch of {rows}")
        return _checked(self.net.start(h0.contiguous(), ctx), "start state")

    @torch.no_grad()
    def advance(self, h: torch.Tensor, events: Any, ctx: torch.Tensor) -> torch.Tensor:
        """One event step of every row: ``events`` ``[B, n_events]`` (bool/float, family order)."""
        ev = torch.as_tensor(np.asarray(events, dtype=np.float32)) if not isinstance(
            events, torch.Tensor) else events.float()
        if ev.dim() == 1:
            ev = ev[None]
        if ev.shape[-1] != len(self.events):
            raise DistillError(
                f"event vectors have {ev.shape[-1]} columns; the model reads "
                f"{len(self.events)}: {list(self.events)}")
        n, c = h.shape[0], self.chunk
        if n <= c:
            return self.net.step(h, ev, ctx)
        # big batches in cache-sized chunks: ~1.5x the robot-steps/s of one 16k-row product
        out = torch.empty_like(h)
        one = ctx.shape[0] == 1
        for i in range(0, n, c):
            out[i : i + c] = self.net.step(h[i : i + c], ev[i : i + c],
                                           ctx if one else ctx[i : i + c])
        return out

    @torch.no_grad()
    def outputs(self, h: torch.Tensor) -> Decoded:
        """Decode hidden states: state/task argmax and output probabilities ``[B, L]``."""
        logits = _checked(self.net.decode(h), "output")
        nt = len(self.tasks)
        if self.loss_kind == "ce":
            probs = torch.cat([torch.softmax(logits[..., :nt], -1),
                               torch.softmax(logits[..., nt:], -1)], -1)
        else:
            probs = torch.sigmoid(logits)
        return Decoded(logits[..., nt:].argmax(-1), logits[..., :nt].argmax(-1), probs)

    # -- high level --------------------------------------------------------------------------

    def vector(self, step: Iterable[str] | Any) -> np.ndarray:
        """One step given as a set of true event names -> a bool vector in ``events`` order."""
        names = set(step)
        unknown = names - set(self.events)
        if unknown:
            raise DistillError(f"unknown events {sorted(unknown)}; the model reads "
                               f"{list(self.events)}")
        return np.array([e in names for e in self.events], dtype=bool)

    def reset(self, task_text: TextOrTexts, init_text: TextOrTexts = None,
              batch: int = 1, *, threshold: float | None = None,
              snap: bool | None = None,
              step_snap: bool | None = None) -> tuple[np.ndarray, np.ndarray, torch.Tensor]:
        """Start B robots on a task (optionally in the sub-task ``init_text`` names).

        What the start step decoded is in :attr:`decisions` (one :class:`StartDecision` per
        robot). With ``threshold``, a robot whose task or start-state confidence is below it,
        or whose decoded state is not a state of its decoded task, raises
        :class:`StartRefused` naming the two best candidates, and nothing is started. With
        ``snap``, each robot's task context and hidden state are replaced by the decoded task's
        canonical ones: the context of its ``TASK`` sentence and the start step from h0 = 0
        (the initial state) or from E(the decoded state's description), exactly the starts
        ``clare verify`` checks. ``snap=None``: :data:`clare.distill.starts.START_MODE`
        (snap), the mode ``clare verify`` and the pipeline check by default. ``step_snap``:
        whether each later :meth:`step` snaps to the canonical state of the decoded task
        (:mod:`clare.distill.stepping`; None: :data:`~clare.distill.stepping.STEP_MODE`)."""
        snap = snapping(snap)
        ctx = self.context(task_text)
        h = self.start(ctx, init_text, batch)
        if ctx.shape[0] == 1 and h.shape[0] > 1:
            ctx = ctx.expand(h.shape[0], -1).contiguous()
        decisions = self.decide(h)
        if threshold is not None:
            for d in decisions:
                self._check(d, threshold)
        if snap:
            ctx, h = self._snap(decisions)
            decisions = [replace(d, snapped=True) for d in decisions]
        self._ctx, self._h = ctx, h
        self.decisions = decisions
        self._step_snap = snapping_steps(step_snap)
        self._task_idx = torch.tensor([self.tasks.index(d.task) for d in decisions])
        return self._result()

    def decide(self, h: torch.Tensor) -> list[StartDecision]:
        """The :class:`StartDecision` of every row of ``h`` (hidden states after a start)."""
        probs = self.outputs(h).probs
        nt = len(self.tasks)
        out = []
        cache: dict[bytes, StartDecision] = {}
        for row in probs:
            key = row.numpy().tobytes()
            if key not in cache:
                cache[key] = self._decision(row[:nt], row[nt:])
            out.append(cache[key])
        return out

    def _decision(self, pt: torch.Tensor, ps: torch.Tensor) -> StartDecision:
        def top2(p: torch.Tensor, names: tuple[str, ...]) -> tuple[str, float, float, str, float]:
            order = torch.argsort(p, descending=True)
            i = int(order[0])
            j = int(order[1]) if len(order) > 1 else i
            share = float(p[i] / p.sum().clamp(min=1e-12))
            second = (names[j], float(p[j])) if j != i else ("-", 0.0)
            return names[i], float(p[i]), share, *second

        return StartDecision(*top2(pt, self.tasks), *top2(ps, self.states))

    def _check(self, d: StartDecision, threshold: float) -> None:
        states = self._task_states(d.task)
        if d.task_confidence < threshold:
            raise StartRefused(
                f"the task sentence matches no task clearly: best {d.task!r} "
                f"(p={d.task_p:.2f}), then {d.task_second!r} (p={d.task_second_p:.2f}); "
                f"confidence {d.task_confidence:.2f} < {threshold:.2f}", d,
                hint="rephrase the task, or name one of the tasks: " + ", ".join(self.tasks))
        if d.state_confidence < threshold:
            raise StartRefused(
                f"the start sentence matches no sub-task clearly: best {d.state!r} "
                f"(p={d.state_p:.2f}), then {d.state_second!r} (p={d.state_second_p:.2f}); "
                f"confidence {d.state_confidence:.2f} < {threshold:.2f}", d,
                hint=f"rephrase it, or start from a sub-task of {d.task!r}: "
                + ", ".join(states))
        if d.state not in states:
            raise StartRefused(
                f"the start sentence decodes to {d.state!r}, which is not a sub-task of "
                f"{d.task!r} (second best {d.state_second!r})", d,
                hint=f"the sub-tasks of {d.task!r} are " + ", ".join(states))

    def _task_states(self, task: str) -> list[str]:
        j = self.tasks.index(task)
        return [s["name"] for s in self.automata_info[j]["states"]] if self.automata_info \
            else list(self.states)

    def canonical(self, task: str, state: str) -> tuple[torch.Tensor, torch.Tensor]:
        """(context [1, 3d], hidden state [1, d]) of ``task`` started in ``state`` the way
        ``clare verify`` starts it: the task's own sentence, h0 = 0 for its initial state, else
        h0 = E(the state's description)."""
        j = self.tasks.index(task)
        info = self.automata_info[j]
        if state not in self._task_states(task):
            raise DistillError(f"{state!r} is not a sub-task of {task!r}")
        ctx = self.context(info["task"] or task)
        init = None if state == info.get("initial") else self.description(j, state)
        return ctx, self.start(ctx, init or None, 1)

    def canonical_table(self, task: int) -> tuple[torch.Tensor, torch.Tensor]:
        """The canonical hidden state of every state of task ``task`` (:meth:`canonical`) as
        rows ``[len(states), d]`` of the family's state order, and a mask of the rows that are
        states of the task (the others are zero). Memoised."""
        if task not in self._tables:
            name = self.tasks[task]
            table = torch.zeros(len(self.states), self.dim)
            mask = torch.zeros(len(self.states), dtype=torch.bool)
            for state in self._task_states(name):
                q = self.states.index(state)
                table[q] = self.canonical(name, state)[1][0]
                mask[q] = True
            self._tables[task] = (table, mask)
        return self._tables[task]

    @torch.no_grad()
    def snap_hidden(self, h: torch.Tensor, task: int | torch.Tensor) -> torch.Tensor:
        """Every row of ``h`` replaced by the canonical hidden state of the state it decodes to
        in its task (``task``: one index for all rows, or one per row); rows that decode to a
        state of no such task are kept (:mod:`clare.distill.stepping`)."""
        return self._snapped(h, task, self.outputs(h))[0]

    def _snapped(self, h: torch.Tensor, task: int | torch.Tensor,
                 out: Decoded) -> tuple[torch.Tensor, Decoded]:
        """:meth:`snap_hidden` given ``h``'s decoded outputs ``out``, and the outputs of the
        result: a snapped row's are its canonical state's, decoded once per task (memoised), so
        a snapped step decodes once."""
        t = torch.as_tensor(task)
        tasks = t.expand(h.shape[0]) if t.dim() == 0 else t
        h, state, tsk, probs = h.clone(), out.state.clone(), out.task.clone(), out.probs.clone()
        for j in torch.unique(tasks).tolist():
            table, mask = self.canonical_table(int(j))
            canon = self._canonical_outputs(int(j))
            rows = (tasks == j) & mask[out.state]
            q = out.state[rows]
            h[rows], state[rows], tsk[rows], probs[rows] = (
                table[q], canon.state[q], canon.task[q], canon.probs[q])
        return h, Decoded(state, tsk, probs)

    def _canonical_outputs(self, task: int) -> Decoded:
        """The decoded outputs of :meth:`canonical_table`'s rows (memoised)."""
        if task not in self._table_outputs:
            self._table_outputs[task] = self.outputs(self.canonical_table(task)[0])
        return self._table_outputs[task]

    def _snap(self, decisions: list[StartDecision]) -> tuple[torch.Tensor, torch.Tensor]:
        memo: dict[tuple[str, str], tuple[torch.Tensor, torch.Tensor]] = {}
        ctxs, hs = [], []
        for d in decisions:
            key = (d.task, d.state)
            if key not in memo:
                if d.state not in self._task_states(d.task):
                    raise StartRefused(
                        f"cannot snap: {d.state!r} is not a sub-task of {d.task!r}", d,
                        hint="pass a threshold to refuse such starts, or rephrase")
                memo[key] = self.canonical(*key)
            ctxs.append(memo[key][0])
            hs.append(memo[key][1])
        return torch.cat(ctxs).contiguous(), torch.cat(hs).contiguous()

    def step(self, events: Any) -> tuple[np.ndarray, np.ndarray, torch.Tensor]:
        """Advance every robot by one event vector; (state indices, probabilities, h)."""
        if self._h is None or self._ctx is None:
            raise DistillError("call reset(task_text) before step(events)")
        h = self.advance(self._h, events, self._ctx)
        out = self.outputs(h)
        if self._step_snap:
            h, out = self._snapped(h, self._task_idx, out)
        self._h = h
        return out.state.numpy(), out.probs.numpy(), h

    def _result(self) -> tuple[np.ndarray, np.ndarray, torch.Tensor]:
        out = self.outputs(self._h)
        return out.state.numpy(), out.probs.numpy(), self._h

    def bind(self, task_text: str, automaton: str | None = None, *,
             snap: bool = False, step_snap: bool = False) -> BoundTracker:
        """This tracker fixed to one task (the ``clare.verify`` protocol, module docstring);
        ``snap``: sentence starts are snapped as :meth:`reset` snaps them; ``step_snap``: every
        step snaps as :meth:`step` does after ``reset(step_snap=True)``."""
        return BoundTracker(self, task_text, automaton, snap=snap, step_snap=step_snap)

    # -- timing --------------------------------------------------------------------------------

    def latency(self, steps: int = 2000) -> float:
        """Median seconds of one ``step`` of a single robot (after ``reset``)."""
        if self._h is None:
            raise DistillError("call reset(task_text) first")
        ev = np.zeros(len(self.events), dtype=bool)
        times = []
        for _ in range(steps):
            t0 = time.perf_counter()
            self.step(ev)
            times.append(time.perf_counter() - t0)
        return float(np.median(times))


def _checked(x: torch.Tensor, what: str) -> torch.Tensor:
    """``x`` if it is finite; DistillError otherwise (a NaN must never be decoded as a state)."""
    if not finite(x):
        raise DistillError(f"the model computed a non-finite {what} (NaN or infinity)",
                           hint="its weights or the sentence embedding are damaged: "
                                "re-create the model with `clare distill`")
    return x


class BoundTracker:
    """A tracker with its task fixed: ``initial_hidden`` / ``step_hidden`` / ``decode``."""

    #: ``initial_hidden(batch, sentence)`` grounds h0 in a sentence (clare.verify's capability)
    takes_sentences = True

    def __init__(self, tracker: Tracker, task_text: str, automaton: str | None = None, *,
                 snap: bool = False, step_snap: bool = False) -> None:
        self.tracker = tracker
        self.task_text = task_text
        self.snap = snap
        self.step_snap = step_snap
        self.ctx = tracker.context(task_text)
        self.events = tracker.events
        self.labels = tracker.states
        j = None
        if automaton is not None:
            if automaton not in tracker.tasks:
                raise DistillError(f"no task {automaton!r} in the family {list(tracker.tasks)}")
            j = tracker.tasks.index(automaton)
        else:
            for k, info in enumerate(tracker.automata_info):
                if info.get("task") == task_text:
                    j = k
            if j is None:
                j = int(tracker.outputs(tracker.start(self.ctx)).task[0])
        self.task_index = j
        self.descriptions = {s["name"]: s["description"]
                             for s in tracker.automata_info[j]["states"]} if \
            tracker.automata_info else {}

    @torch.no_grad()
    def initial_hidden(self, batch: int, sentence: str | None = None) -> torch.Tensor:
        """h after the start step from ``sentence``; with ``snap``, the canonical start of the
        state it decodes to (:meth:`Tracker.reset`), when that is a state of this task (else the
        raw start, whose wrong output the checks report at step 0)."""
        h = self.tracker.start(self.ctx, sentence, batch)
        if not self.snap or sentence is None:
            return h
        d = self.tracker.decide(h[:1])[0]
        task = self.tracker.tasks[self.task_index]
        if d.task != task or d.state not in self.tracker._task_states(task):
            return h
        return self.tracker.canonical(task, d.state)[1].expand(batch, -1).contiguous()

    @torch.no_grad()
    def step_hidden(self, h: torch.Tensor, events: Any) -> torch.Tensor:
        h = self.tracker.advance(h, events, self.ctx)
        return self.tracker.snap_hidden(h, self.task_index) if self.step_snap else h

    @torch.no_grad()
    def decode(self, h: torch.Tensor) -> torch.Tensor:
        return self.tracker.outputs(h).state

    @torch.no_grad()
    def decode_outputs(self, h: torch.Tensor) -> Decoded:
        return self.tracker.outputs(h)
