"""``clare verify BUNDLE``: the checks of ``clare verify MODEL_DIR``, on the exported artefact.

:class:`BundleSUL` is a :class:`clare.verify.sul.BatchedSUL` over a :class:`clare.runtime.Bundle`
engine (numpy or onnxruntime), bound to one automaton of the bundle's family, so the exhaustive,
statistical and robustness checks (and L* extraction) run on the graphs a robot runs, not on the
torch model they came from. Counterexamples are confirmed through ``Bundle.reset``/``Bundle.step``
(batch 1), a code path apart from the batched one. Before any check, the automata are rebuilt from
the IR in the manifest and their content hashes compared with the manifest's.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from clare.automata.automaton import Automaton
from clare.errors import UsageError, VerificationError
from clare.verify.sul import Start


class BundleSUL:
    """One task of a bundle as a system under test (labels: states, then ``<task NAME>``)."""

    def __init__(self, bundle: Any, automaton: Automaton, step_snap: bool = False) -> None:
        if automaton.name not in bundle.tasks:
            raise VerificationError(f"the bundle knows the tasks {list(bundle.tasks)}, not "
                                    f"{automaton.name!r}")
        self.bundle = bundle
        self.automaton = automaton
        self.engine = bundle.engine
        self.events = bundle.events
        self.labels = tuple(bundle.states) + tuple(f"<task {t}>" for t in bundle.tasks)
        self.task_index = bundle.tasks.index(automaton.name)
        self.task_text = automaton.task
        self.descriptions = {s.name: s.description for s in automaton.states}
        self.ctx = self.engine.context(bundle.embed([self.task_text]))
        self._nt = len(bundle.tasks)
        #: steps snap as ``Bundle.step`` after ``reset(step_snap=True)`` (closure check)
        self.step_snap = step_snap
        self._canon_rows = np.flatnonzero(bundle.in_task[self.task_index])

    def _sentence(self, start: Start) -> str:
        text = start.sentence or self.descriptions.get(start.state)
        if text is None:
            raise VerificationError(f"no sentence to initialise state {start.state!r} from")
        return text

    def initial(self, batch: int, start: Start | None = None) -> tuple[np.ndarray, np.ndarray]:
        d = self.bundle.engine_dim
        h0 = np.zeros((batch, d), np.float32)
        if start is not None:
            h0[:] = self.bundle.embed([self._sentence(start)])[0]
        return self.engine.start(h0, self.ctx)

    def step(self, h: tuple[np.ndarray, np.ndarray], events: np.ndarray):
        h, logits = self.engine.step(h[0], np.asarray(events, dtype=np.float32), self.ctx)
        if not self.step_snap:
            return h, logits
        return self.bundle.snap_steps(h, logits, np.full(len(h), self.task_index))

    def canonical_states(self) -> tuple[tuple[str, ...], tuple[np.ndarray, np.ndarray]]:
        """The task's states and their canonical (h, logits), what a snapped step lands on."""
        h, logits = self.bundle.canonical_table(self.task_index)
        return (tuple(self.bundle.states[q] for q in self._canon_rows),
                (h[self._canon_rows], logits[self._canon_rows]))

    def canonical_index(self, h: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        _, (canon, _) = self.canonical_states()
        same = (h[0][:, None, :] == canon[None]).all(-1)
        return np.where(same.any(1), same.argmax(1), -1)

    def output(self, h: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        logits = h[1]
        return self._combine(logits[:, self._nt :].argmax(-1), logits[:, : self._nt].argmax(-1))

    def _combine(self, state: np.ndarray, task: np.ndarray) -> np.ndarray:
        state, task = np.asarray(state, np.int64), np.asarray(task, np.int64)
        return np.where(task == self.task_index, state, len(self.bundle.states) + task)

    def take(self, h: tuple[np.ndarray, np.ndarray], idx: np.ndarray):
        idx = np.asarray(idx, dtype=np.int64)
        return h[0][idx], h[1][idx]

    def concat(self, hs):
        return (np.concatenate([x[0] for x in hs]), np.concatenate([x[1] for x in hs]))

    def run_alone(self, word: np.ndarray, start: Start | None) -> list[int]:
        """The word through ``Bundle.reset``/``Bundle.step`` (one robot)."""
        init = None if start is None else self._sentence(start)
        out = [self.bundle.reset(self.task_text, init=init, snap=False,  # starts checked raw
                                 step_snap=self.step_snap)]
        for v in word:
            out.append(self.bundle.step(np.asarray(v, dtype=bool)))
        return [int(self._combine(np.asarray([s.index]), np.asarray(
            [self.bundle.tasks.index(s.task)]))[0]) for s in out]


def automata(bundle: Any) -> list[Automaton]:
    """The family's automata from the manifest's IR, each checked against its recorded hash."""
    from clare.automata.canonical import content_hash
    from clare.automata.io_json import from_dict

    out = []
    for info in bundle.automata:
        if info.get("ir") is None:
            raise VerificationError(f"the bundle stores no IR for {info['name']!r}")
        a = from_dict(info["ir"])
        if content_hash(a) != info["hash"]:
            raise VerificationError(f"automaton {info['name']!r}: its IR hashes to "
                                    f"{content_hash(a)}, the manifest says {info['hash']}")
        out.append(a)
    return out


def verify_bundle(bundle: Any, config: Any, sentences: dict[str, list[str]] | None = None,
                  tasks: list[str] | None = None, stepping: str | None = None) -> dict[str, Any]:
    """The suite on each automaton of the bundle (or only ``tasks``): a certificate bundle whose
    ``model`` is the bundle's content hash. ``stepping``: ``"snap"`` or ``"raw"``
    (:mod:`clare.distill.stepping`; default its STEP_MODE), as ``Bundle.step`` runs."""
    from clare.distill.stepping import STEP_MODE
    from clare.verify import certificate
    from clare.verify.pair import Pair
    from clare.verify.suite import run

    stepping = stepping or STEP_MODE

    family = automata(bundle)
    if tasks:
        unknown = sorted(set(tasks) - {a.name for a in family})
        if unknown:
            raise UsageError(f"no task named {unknown} in this bundle",
                             hint=f"its tasks are {[a.name for a in family]}")
        family = [a for a in family if a.name in set(tasks)]
    from clare import progress
    from clare.verify.suite import methods

    certs = []
    with progress.bar(len(family) * len(methods(config)), "verify", unit="check") as bar:
        for a in family:
            verdicts = run(Pair(a, BundleSUL(bundle, a, step_snap=stepping == "snap")), config,
                           sentences, on_check=lambda _m: bar.update(1))
            certs.append(_certificate(bundle, a, verdicts, stepping))
    return certificate.bundle(certs)


def _certificate(bundle: Any, a: Any, verdicts: list, stepping: str) -> dict[str, Any]:
    from clare.verify import certificate

    return certificate.certificate(
        a, verdicts, model=bundle.hash, encoder=bundle.manifest["encoder"].get("id"),
        task=a.task, extra={"bundle": str(bundle.root), "engine": bundle.engine.name,
                            "exported_from": bundle.manifest["model"]["hash"],
                            "stepping": stepping})


class _LazyEncoder:
    """The manifest's encoder, loaded only if a sentence is not cached (needs clare.distill)."""

    def __init__(self, encoder_id: str) -> None:
        self.id = encoder_id
        self._enc = None

    def encode(self, texts: list[str]) -> np.ndarray:
        if self._enc is None:
            from clare.distill.encoders import get_encoder

            self._enc = get_encoder(self.id)
        return np.asarray(self._enc.encode(texts), dtype=np.float32)


def run_command(args: argparse.Namespace, config: Any,
                sentences: dict[str, list[str]] | None = None) -> int:
    """``clare verify BUNDLE`` with the options of ``clare verify``: every engine of the
    runtime, one certificate (``BUNDLE/certificate.json`` unless ``--certificate``);
    ``sentences``: the ``--init-sentences`` starts (state -> sentences)."""
    from clare.runtime import Bundle
    from clare.verify import certificate

    if args.extract:
        raise UsageError("--extract is not offered for bundles", hint="extract from MODEL_DIR")
    root = Path(args.model_dir)
    docs = []
    for engine in ("numpy", "onnx"):
        bundle = Bundle.load(root, engine=engine, threads=args.threads,
                             encoder=_LazyEncoder(_encoder_id(root)))
        docs.extend(verify_bundle(bundle, config, sentences, args.task,
                                  getattr(args, "stepping", None))["certificates"])
    cert = certificate.bundle(docs)
    out = Path(args.certificate) if args.certificate else root / "certificate.json"
    certificate.write(cert, out)
    if args.json:
        sys.stdout.write(json.dumps(cert, indent=2) + "\n")
    else:
        for c in docs:
            print(f"[{c['extra']['engine']} engine]")
            print(certificate.summary({"certificates": [c]}))
        print(f"certificate: {out}")
    return 0 if cert["passed"] else 1


def _encoder_id(root: Path) -> str:
    return json.loads((root / "manifest.json").read_text())["encoder"].get("id", "")
