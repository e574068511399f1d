"""The sentence engine's LLM route (thesis 3.2): sentences per label through an LLM backend.

Each request fills the thesis's randomised prompt slots from a seeded generator: a *tone*
(terse, chatty, military, ...), the *role* of the person giving the order (a squad leader, an
operator, ...) and a *detail* (an unrelated instruction appended, a location, none), so that
successive answers differ in style, not only in wording. Answers are read as JSON data (never
evaluated; size-checked like :mod:`clare.dsl.llm.paraphrasing`), and exact and near duplicates
(Jaccard >= 0.8 on content words, :class:`clare.distill.sentences.Dedupe`) and the canonical
sentence itself are dropped. A sentence that uses a held-out lexicon entry of the engine's split
is dropped too (``cut``), so LLM sentences can join training without leaking held-out names.
Every exchange goes to the transcript (:mod:`clare.dsl.llm.transcript`).
"""

from __future__ import annotations

import json
import random
import time
from collections.abc import Sequence
from dataclasses import dataclass

from clare.distill.sentences import Dedupe, Label, Sentence, Split, _h
from clare.dsl.llm.backends import Backend, BackendError, Message, prompt_hash
from clare.dsl.llm.paraphrasing import MAX_ANSWER_CHARS, MAX_PARAPHRASE_CHARS, _clean, _json_text
from clare.dsl.llm.transcript import FORMAT as TRANSCRIPT_FORMAT
from clare.dsl.llm.transcript import NullTranscript, Transcript
from clare.errors import UsageError

TONES = ("terse and clipped", "chatty and informal", "formal military", "urgent",
         "polite and verbose", "technical", "non-native, slightly ungrammatical", "laconic radio")
SPEAKERS = ("a squad leader", "a mission controller", "a robot operator", "a game referee",
            "a drill instructor", "a logistics coordinator", "a safety officer", "a new trainee")
DETAILS = ("address the team by a role name first", "append one unrelated instruction "
           "(sensors, radio, battery, spacing)", "use unusual names for every object",
           "vary the verbs and add an adverb", "mention a place on the map", "no extra detail")

SYSTEM = """\
You write orders given to a team of robots. Each order must mean exactly the given (sub-)task:
the same objects, the same order of steps, nothing added that changes what has to be done.
Vary the wording freely: names for the objects, verbs, adverbs, word order, register.

Answer with one JSON object in one ```json block, and nothing else:
{"sentences": ["...", ...]}"""


@dataclass(frozen=True)
class Slots:
    """One request's randomised prompt slots."""

    tone: str
    speaker: str
    detail: str

    def key(self) -> str:
        return f"tone={TONES.index(self.tone)};role={SPEAKERS.index(self.speaker)};" \
               f"detail={DETAILS.index(self.detail)}"


def draw_slots(rng: random.Random) -> Slots:
    return Slots(rng.choice(TONES), rng.choice(SPEAKERS), rng.choice(DETAILS))


def request(label: Label, k: int, slots: Slots) -> list[Message]:
    what = "the whole task" if label.state is None else "one sub-task of a task"
    user = (f"Write {k} different orders for {what}: {label.text}\n"
            f"Tone: {slots.tone}. You are {slots.speaker}. Detail: {slots.detail}.")
    return [Message("system", SYSTEM), Message("user", user)]


def read(answer: str) -> list[str]:
    """The sentences of one answer (empty when it is not the JSON asked for)."""
    if len(answer) > MAX_ANSWER_CHARS:
        return []
    try:
        data = json.loads(_json_text(answer))
    except ValueError:
        return []
    items = data.get("sentences") if isinstance(data, dict) else None
    if not isinstance(items, list):
        return []
    return [_clean(x) for x in items if isinstance(x, str) and _clean(x)
            and len(x) <= MAX_PARAPHRASE_CHARS]


@dataclass(frozen=True)
class LLMResult:
    sentences: tuple[Sentence, ...]
    requests: int
    dropped: dict[str, int]
    short: dict[str, int]


def generate(labels: Sequence[Label], backend: Backend, n: int, *, seed: int = 0,
             per_request: int = 10, max_requests: int = 4, cut: Split | None = None,
             transcript: Transcript | NullTranscript | None = None) -> LLMResult:
    """Up to ``n`` sentences per label, asking ``per_request`` at a time, at most
    ``max_requests`` requests per label (module docstring)."""
    if n < 0 or per_request < 1 or max_requests < 1:
        raise UsageError("n must be >= 0, per_request and max_requests >= 1")
    log = transcript if transcript is not None else NullTranscript()
    name = f"llm:{getattr(backend, 'name', 'backend')}"
    log.write({"type": "session", "format": TRANSCRIPT_FORMAT, "command": "sentences",
               "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "n": n,
               "seed": seed, "backend": backend.describe()})
    out: list[Sentence] = []
    dropped = {"duplicate": 0, "heldout_term": 0}
    short: dict[str, int] = {}
    total = 0
    for label in labels:
        rng = random.Random(_h("llm", seed, label.key, label.text))
        seen = Dedupe(jaccard=0.8)
        seen.add(label.text)
        mine: list[Sentence] = []
        for attempt in range(max_requests):
            if len(mine) >= n:
                break
            slots = draw_slots(rng)
            messages = request(label, min(per_request, n - len(mine)), slots)
            total += 1
            try:
                completion = backend.complete(messages)
            except BackendError as err:
                log.write({"type": "error", "label": label.key, "attempt": attempt + 1,
                           "kind": err.kind, "message": err.message})
                raise
            kept = []
            for text in read(completion.text):
                if len(mine) >= n:
                    break
                if cut is not None and cut.heldout_terms(text):
                    dropped["heldout_term"] += 1
                    continue
                if not seen.add(text):
                    dropped["duplicate"] += 1
                    continue
                mine.append(Sentence(text, label.task, label.state, "train", name, seed,
                                     slots.key()))
                kept.append(text)
            log.write({"type": "exchange", "label": label.key, "attempt": attempt + 1,
                       "prompt_hash": prompt_hash(messages), "slots": slots.key(),
                       "messages": [m.to_dict() for m in messages], "answer": completion.text,
                       "model": completion.model, "kept": kept})
        if len(mine) < n:
            short[label.key] = n - len(mine)
        out += mine
    log.write({"type": "result", "ok": not short, "requests": total, "sentences": len(out),
               "dropped": dropped, "short": short})
    return LLMResult(tuple(out), total, dropped, short)
