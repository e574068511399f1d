"""A bundle at run time: the exported tracker, stepped with numpy or onnxruntime, no torch.

::

    bundle = Bundle.load("runs/ctf-bundle")            # checks every file's hash
    bundle.reset(task="flag_defend")                   # or an instruction the bundle caches
    state, description, action = bundle.step({"found_flag"})   # one robot
    bundle.reset("Find the flag and defend it.", batch=8)
    out = bundle.step(events)                          # events: bool [8, n]; out.state: 8 names

``reset`` takes the instruction (a task sentence) or a task name; ``init`` optionally starts the
robots in a sub-task, named by a state or by a sentence (thesis 4.5, h0 = E(sentence)). Sentences
are looked up in the bundle's cached embeddings; a sentence the bundle does not cache needs an
encoder: the bundle's own (``clare export --encoder``: ONNX + the ``tokenizers`` package, no
torch; :mod:`clare.runtime.encoder`), or ``Bundle.load(..., encoder=...)``, anything with
``encode(list[str]) -> [N, d]``.

``action`` is None unless the bundle holds a policy (``clare export --policy``) and ``step`` is
given the team's observations: ``bundle.step(events, obs=obs)``; :meth:`Bundle.act` runs the
policy alone. The event step and the decode are one call, so a control tick costs one engine
call (two with the policy).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from clare.distill.starts import snapping
from clare.distill.stepping import snapping_steps
from clare.runtime import engines
from clare.runtime.manifest import BundleError, read

Texts = str | Sequence[str | None] | None


@dataclass(frozen=True)
class Step:
    """Decoded outputs of one step: for one robot a name and a description, for a batch arrays
    of them (numpy, dtype object). Unpacks as ``state, description, action``."""

    state: str | np.ndarray
    description: str | np.ndarray
    action: Any
    #: state indices into ``Bundle.states`` (an int, or an int array for a batch)
    index: Any
    #: the decoded task's name (one robot) or names (batch)
    task: str | np.ndarray
    #: the decoder's logits ``[B, L]`` over ``Bundle.labels``
    logits: np.ndarray = field(repr=False)

    def __iter__(self) -> Iterator[Any]:
        return iter((self.state, self.description, self.action))


class Bundle:
    """An exported tracker (module docstring). ``engine``: ``"numpy"`` (the manifest's default;
    fastest for a few robots) or ``"onnx"`` (onnxruntime; for large batches). ``threads``: BLAS
    (numpy) or intra-op (onnxruntime) threads; 2 halves one robot's step on a CPU whose
    per-core L2 cache is smaller than the tracker's weights (docs/export.md, *Latency*)."""

    def __init__(self, root: Path, manifest: dict[str, Any], files: dict[str, bytes],
                 engine: str | None = None, threads: int = 1, encoder: Any = None) -> None:
        if engine is None:  # the manifest's (bundles before it was recorded: numpy)
            engine = manifest.get("runtime", {}).get("engine", "numpy")
        self.root = root
        self.manifest = manifest
        self.hash: str = manifest["content_hash"]
        self.events: tuple[str, ...] = tuple(manifest["events"])
        self.states: tuple[str, ...] = tuple(manifest["states"])
        self.tasks: tuple[str, ...] = tuple(manifest["tasks"])
        self.labels: tuple[str, ...] = self.tasks + self.states
        self.automata: list[dict[str, Any]] = manifest["automata"]
        self.engine = engines.make(engine, {k: files[v] for k, v in manifest["graphs"].items()},
                                   threads)
        #: the bundle's own sentence encoder (clare export --encoder) when none is given
        if encoder is None and manifest.get("sentence_encoder"):
            from clare.runtime.encoder import OnnxSentenceEncoder

            entry = manifest["sentence_encoder"]
            encoder = OnnxSentenceEncoder(files[entry["graph"]], files[entry["tokenizer"]],
                                          entry["config"], threads)
        self.encoder = encoder
        #: the learned policy's actor (``clare export --policy``), or None
        self.policy = None
        if manifest.get("policy"):
            from clare.runtime import policy as _policy

            entry = manifest["policy"]
            # one thread: its products are small (a team's rows), and a second BLAS thread
            # measured ~7 ms a step on a loaded 2-core machine (docs/benchmarks.md)
            self.policy = _policy.make(engine, files[entry["graph"]], entry["config"], 1)
        self._index = {e: i for i, e in enumerate(self.events)}
        self._embeddings = {t: np.asarray(v, dtype=np.float32)
                            for t, v in manifest["embeddings"].items()}
        self._nt = len(self.tasks)
        #: descriptions[task][state]: the sub-task sentence of each state (empty if none)
        self._desc = [[""] * len(self.states) for _ in self.tasks]
        for j, a in enumerate(self.automata):
            for s in a["states"]:
                self._desc[j][self.states.index(s["name"])] = s["description"]
        self._state_names = np.asarray(self.states, dtype=object)
        self._task_names = np.asarray(self.tasks, dtype=object)
        self._desc_table = np.asarray(self._desc, dtype=object).reshape(len(self.tasks), -1)
        #: in_task[j, q]: whether state q is a state of task j (what a snapped step may land on)
        self.in_task = np.zeros((len(self.tasks), len(self.states)), dtype=bool)
        for j, a in enumerate(self.automata):
            for s in a["states"]:
                self.in_task[j, self.states.index(s["name"])] = True
        self._h: np.ndarray | None = None
        self._ctx: np.ndarray | None = None
        self._task: np.ndarray | None = None
        self._single = True
        self._hot: engines._Hot | None = None  # the numpy engine's one-robot path, after reset
        #: whether steps snap (clare.distill.stepping); canonical (h, logits) per (task, state)
        self._step_snap = False
        self._canon: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._canon_tables: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._desc0: list[str] = []
        self._n1 = (len(self.events),)
        self._pad: np.ndarray | None = None  # h of a team whose other robots are not ours

    @classmethod
    def load(cls, path: str | Path, engine: str | None = None, threads: int = 1,
             encoder: Any = None) -> Bundle:
        """Read ``path`` (every file checked against the manifest's hashes); ``engine`` None:
        the one the manifest names (``runtime.engine``, ``numpy``)."""
        root = Path(path)
        manifest, files = read(root)
        return cls(root, manifest, files, engine, threads, encoder)

    # -- sentences -----------------------------------------------------------------------------

    def embed(self, texts: Sequence[str]) -> np.ndarray:
        """Embeddings ``[N, d]``: from the bundle's cache, else from the encoder."""
        todo = [t for t in dict.fromkeys(texts) if t not in self._embeddings]
        if todo:
            if self.encoder is None:
                raise BundleError(
                    f"the bundle caches no embedding of {todo[0]!r} and has no encoder",
                    hint="use a task name or a cached sentence (Bundle.sentences), export "
                    "the bundle with --encoder, or load it with encoder=... (docs/export.md, "
                    "'New instructions')")
            vecs = np.asarray(self.encoder.encode(todo), dtype=np.float32)
            for t, v in zip(todo, vecs, strict=True):
                self._embeddings[t] = v
        return np.stack([self._embeddings[t] for t in texts])

    @property
    def sentences(self) -> tuple[str, ...]:
        """The sentences whose embeddings the bundle caches."""
        return tuple(self.manifest["embeddings"])

    def task_index(self, name: str) -> int:
        if name not in self.tasks:
            raise BundleError(f"no task {name!r} in the bundle", hint=f"its tasks are "
                              f"{list(self.tasks)}")
        return self.tasks.index(name)

    def _init_text(self, task: int | None, init: str) -> str:
        """A state name of the task (-> its description) or a sentence, as given."""
        if task is not None and init in self.states:
            desc = self._desc[task][self.states.index(init)]
            if desc:
                return desc
        return init

    # -- stepping ------------------------------------------------------------------------------

    def reset(self, instruction: Texts = None, *, task: str | Sequence[str] | None = None,
              init: Texts = None, batch: int = 1, snap: bool | None = None,
              step_snap: bool | None = None) -> Step:
        """Start ``batch`` robots on an instruction (sentence) or task (name); returns the
        decoded start step. ``snap`` (default :data:`clare.distill.starts.START_MODE`, as
        ``Tracker.reset``): each robot goes on from the canonical start of the task and state
        its start step decoded (the task's own sentence, h0 = 0 or E(the state's description)),
        the start ``clare verify`` checks; a decoded state that is not a state of the decoded
        task is refused (:class:`BundleError`). ``step_snap`` (default
        :data:`clare.distill.stepping.STEP_MODE`, as ``Tracker.reset``): every later step goes
        on from the canonical hidden state of the state it decodes to in the robot's task."""
        if (instruction is None) == (task is None):
            raise BundleError("give an instruction or a task name (one of them)")
        if task is not None:
            names = [task] if isinstance(task, str) else list(task)
            idx = [self.task_index(t) for t in names]
            texts = [self.automata[j]["task"] for j in idx]
        else:
            texts = [instruction] if isinstance(instruction, str) else list(instruction)
            known = {a["task"]: j for j, a in enumerate(self.automata)}
            idx = [known.get(t) for t in texts]
        rows = max(batch, len(texts))
        for n in (len(texts),) + ((len(init),) if init is not None and not isinstance(
                init, str) else ()):
            if n not in (1, rows):
                raise BundleError(f"{n} sentences for a batch of {rows} robots")
        ctx = self.engine.context(self.embed(texts))
        h0 = np.zeros((rows, self.engine_dim), dtype=np.float32)
        if init is not None:
            inits = [init] * rows if isinstance(init, str) else list(init)
            if len(inits) == 1:
                inits = inits * rows
            for r, text in enumerate(inits):
                if text is not None:
                    j = idx[r if len(idx) > 1 else 0]
                    h0[r] = self.embed([self._init_text(j, text)])[0]
        if ctx.shape[0] == 1 and rows > 1:
            ctx = np.ascontiguousarray(np.broadcast_to(ctx, (rows, ctx.shape[1])))
        h, logits = self.engine.start(h0, ctx)
        if snapping(snap):
            ctx, h, logits = self._snap(ctx, h, logits)
        self._ctx, self._h = ctx, h
        decoded_task = logits[:, : self._nt].argmax(-1)
        self._task = np.asarray([decoded_task[r] if (j := idx[r if len(idx) > 1 else 0]) is None
                                 else j for r in range(rows)], dtype=np.int64)
        self._single = rows == 1 and batch == 1
        self._step_snap = snapping_steps(step_snap)
        self._hot = None
        if self._single and isinstance(self.engine, engines.NumpyEngine):
            self._hot = self.engine.one_robot(h, ctx, self._nt)
            self._desc0 = self._desc[int(self._task[0])]
        return self._result(logits)

    def _snap(self, ctx: np.ndarray, h: np.ndarray,
              logits: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every row replaced by the canonical start of its decoded (task, state)."""
        nt = self._nt
        tasks, states = logits[:, :nt].argmax(-1), logits[:, nt:].argmax(-1)
        memo: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        ctx, h, logits = ctx.copy(), h.copy(), logits.copy()
        for r, key in enumerate(zip(tasks.tolist(), states.tolist(), strict=True)):
            if key not in memo:
                j, q = key
                name = self.states[q]
                if not self.in_task[j, q]:
                    raise BundleError(
                        f"cannot snap: the start decodes to {name!r}, which is not a sub-task "
                        f"of {self.tasks[j]!r}", hint="rephrase the instruction, or reset with "
                        "snap=False to run the sentence's own start")
                memo[key] = self._canonical(j, q)
            ctx[r], h[r], logits[r] = memo[key]
        return ctx, h, logits

    def _canonical(self, j: int, q: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(context, h, logits) of task ``j`` started in state ``q`` as ``Tracker.canonical``
        starts it: the task's own sentence, h0 = 0 for its initial state, else E(description)."""
        if (j, q) not in self._canon:
            a = self.automata[j]
            c = self.engine.context(self.embed([a["task"]]))
            h0 = np.zeros((1, self.engine_dim), dtype=np.float32)
            if self.states[q] != a.get("initial") and self._desc[j][q]:
                h0 = self.embed([self._desc[j][q]])
            hc, lc = self.engine.start(h0, c)
            self._canon[(j, q)] = (c[0].copy(), hc[0].copy(), lc[0].copy())
        return self._canon[(j, q)]

    def canonical_table(self, j: int) -> tuple[np.ndarray, np.ndarray]:
        """The canonical (h ``[S, d]``, logits ``[S, L]``) of every state of task ``j``, in
        the family's state order (zero rows for states of other tasks: ``in_task[j]``),
        memoised: what a snapped step of a robot on task ``j`` lands on."""
        if j not in self._canon_tables:
            rows = [self._canonical(j, int(q)) for q in np.flatnonzero(self.in_task[j])]
            h = np.zeros((len(self.states), rows[0][1].shape[-1]), dtype=rows[0][1].dtype)
            logits = np.zeros((len(self.states), rows[0][2].shape[-1]), dtype=rows[0][2].dtype)
            h[self.in_task[j]] = np.stack([r[1] for r in rows])
            logits[self.in_task[j]] = np.stack([r[2] for r in rows])
            self._canon_tables[j] = (h, logits)
        return self._canon_tables[j]

    def snap_steps(self, h: np.ndarray, logits: np.ndarray,
                   tasks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every row replaced by the canonical (h, logits) of the state it decodes to in its
        task (``tasks``: one index per row); rows decoding to a state of no such task are kept
        (:mod:`clare.distill.stepping`). Vectorised per task, not per robot."""
        states = logits[:, self._nt :].argmax(-1)
        snap = self.in_task[tasks, states]
        h, logits = h.copy(), logits.copy()
        for j in np.unique(tasks[snap]).tolist():
            rows = snap & (tasks == j)
            table_h, table_logits = self.canonical_table(j)
            h[rows], logits[rows] = table_h[states[rows]], table_logits[states[rows]]
        return h, logits

    @property
    def engine_dim(self) -> int:
        return int(self.manifest["model"]["dim"])

    @property
    def hidden(self) -> np.ndarray:
        """The robots' hidden states ``[B, d]`` (read-only; for one robot on the numpy engine a
        view that stays valid through the next step: copy it to keep it)."""
        if self._h is None:
            raise BundleError("call reset(...) first")
        return self._h

    def vector(self, names: Iterable[str]) -> np.ndarray:
        """A set of true event names -> a bool vector in ``events`` order."""
        v = np.zeros(len(self.events), dtype=bool)
        for e in names:
            i = self._index.get(e)
            if i is None:
                raise BundleError(f"unknown event {e!r}; the bundle reads {list(self.events)}")
            v[i] = True
        return v

    def act(self, obs: np.ndarray, h: np.ndarray | None = None) -> np.ndarray:
        """The policy's actions ``[..., N, A]`` in [-1, 1] for observations ``[..., N, F]``
        (one team, or ``[M, N, F]`` teams) and hidden states ``h`` (default: the robots' own,
        :attr:`hidden`; when ``obs`` has more rows than there are robots, the bundle's robots
        are its first rows and the other robots' h is 0; their actions are still returned)."""
        if self.policy is None:
            raise BundleError("this bundle holds no policy",
                              hint="export one with `clare export MODEL --policy POLICY_DIR`")
        obs = np.asarray(obs, np.float32)
        if h is None:
            h = self.hidden
            if obs.ndim == 2 and obs.shape[0] > h.shape[0]:
                pad = self._pad
                if pad is None or pad.shape[0] != obs.shape[0]:
                    pad = self._pad = np.zeros((obs.shape[0], h.shape[1]), np.float32)
                pad[: h.shape[0]] = h
                h = pad
        return self.policy.run(obs, np.asarray(h, np.float32))[0]

    def step(self, events: Any, obs: np.ndarray | None = None) -> Step:
        """Advance every robot by one event vector: a bool array ``[n]`` (one robot) or
        ``[B, n]``, or a set of event names (one robot). With ``obs`` (the team's observations
        ``[N, F]``, the bundle's robots first) and a policy in the bundle, ``action`` holds the
        bundle's robots' actions ``[B, A]`` (for one robot ``[A]``) from the new hidden state."""
        out = self._step(events)
        if obs is None:
            return out
        h = self._h
        rows = getattr(self.policy, "act_rows", None)
        if rows is not None and type(obs) is np.ndarray and obs.dtype == np.float32 \
                and obs.ndim == 2 and obs.shape[0] >= h.shape[0]:
            action = rows(obs, h)  # only the bundle's robots' rows (the numpy policy)
        else:
            action = self.act(obs)[: h.shape[0]]
        return Step(out.state, out.description, action[0] if self._single else action,
                    out.index, out.task, out.logits)

    def _step(self, events: Any) -> Step:
        if self._hot is not None and type(events) is np.ndarray and events.shape == self._n1 \
                and self._hot.one.current(self._h):
            return self._step_one(events)
        if self._h is None:
            raise BundleError("call reset(...) before step(events)")
        if not isinstance(events, np.ndarray):
            events = self.vector(events) if isinstance(events, set | frozenset | list | tuple) \
                and all(isinstance(e, str) for e in events) else np.asarray(events)
        if self._hot is not None and events.shape == self._n1 and events.dtype != object:
            if not self._hot.one.current(self._h):
                self._hot = self.engine.one_robot(self._h, self._ctx, self._nt)
            return self._step_one(events)
        if events.ndim == 1:
            events = events.reshape(1, -1)
        if events.shape != (self._h.shape[0], len(self.events)):
            raise BundleError(f"events of shape {events.shape}; the bundle steps "
                              f"{self._h.shape[0]} robot(s) on {len(self.events)} events "
                              f"{list(self.events)}")
        self._h, logits = self.engine.step(self._h, events.astype(np.float32), self._ctx)
        if self._step_snap:
            self._h, logits = self.snap_steps(self._h, logits, self._task)
        return self._result(logits)

    def _step_one(self, events: np.ndarray) -> Step:
        """The numpy engine's hot path for one robot (same arithmetic as its batch-of-one step,
        checked by the same parity tests)."""
        hot = self._hot
        j, s, t = hot(events)
        one = hot.one
        logits = one.logits[j]
        if self._step_snap and self.in_task[self._task[0], s]:
            _, hc, logits = self._canonical(int(self._task[0]), s)
            one.load(hc[None], self._ctx)  # the canonical state becomes the current one
            j = one.cur
            s = int(logits[self._nt :].argmax())
            t = int(logits[: self._nt].argmax())
            logits = logits[None]
        self._h = one.h[j]
        return Step(self.states[s], self._desc0[s], None, s, self.tasks[t], logits)

    def _result(self, logits: np.ndarray) -> Step:
        nt = self._nt
        if self._single:
            s = int(logits[0, nt:].argmax())
            name = self.states[s]
            return Step(name, self._desc[int(self._task[0])][s], None, s,
                        self.tasks[int(logits[0, :nt].argmax())], logits)
        s = logits[:, nt:].argmax(-1)
        t = logits[:, :nt].argmax(-1)
        return Step(self._state_names[s], self._desc_table[self._task, s], None, s,
                    self._task_names[t], logits)
