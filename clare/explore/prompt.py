"""The LLM route of the exploration data engine: the thesis's prompt template (3.2).

:func:`fill_prompt` substitutes a label and a seeded *tone* into the template of thesis 3.2
(target count, colour, size in percent, size label, confidence); :func:`generate` sends one
prompt per label through a :class:`~clare.dsl.llm.backends.Backend` (``--backend
openai|replay``, the same backends as ``clare sentences``) and keeps the plain-text answer.

The thesis sends the rendered grid image with the prompt. clare's chat :class:`Message` carries
text only, so the map goes into the prompt as a 10x10 character grid (``#`` the region, ``.``
the rest, north up) and the PNG (:func:`clare.explore.render.render_label`) is written beside
the transcript for a person to check; a multimodal message is future work.

Answers are cleaned (:func:`clare.dsl.llm.paraphrasing._clean`), size-checked and de-duplicated
(the engine's :class:`~clare.distill.sentences.Dedupe`); every exchange goes to the transcript.
LLM pairs join training (``split`` = ``"train"``): the held-out split stays offline-generated,
so no held-out template or lexicon entry can leak into training through them.
"""

from __future__ import annotations

import random
import time
from collections.abc import Sequence
from dataclasses import dataclass

from clare.distill.sentences import Dedupe, _h
from clare.dsl.llm.backends import Backend, BackendError, Message, prompt_hash
from clare.dsl.llm.paraphrasing import MAX_PARAPHRASE_CHARS, _clean
from clare.dsl.llm.transcript import FORMAT as TRANSCRIPT_FORMAT
from clare.dsl.llm.transcript import NullTranscript, Transcript
from clare.errors import UsageError
from clare.explore.describe import TASK, ExploreSentence
from clare.explore.labels import ExploreLabel

#: Tones sampled into the template's {tone_style} slot.
TONES: tuple[str, ...] = ("neutral", "urgent", "casual", "formal military", "friendly",
                          "terse", "enthusiastic", "calm and reassuring")

#: The prompt template of thesis 3.2 (its boldface slots in braces).
TEMPLATE = """\
You are leading a team of autonomous robots tasked with exploring and finding {n_target} targets.
The image below represents a simplified map of the environment. It highlights a {c_target} \
region of interest | this region does not show the targets directly but suggests where they \
are likely located and their color.
- The region covers ~{size}% of the map, i.e. it is {size_label}.
Your mission:
- Describe the location of the region in relation to the environment (e.g. top-left, \
south-east, center).
- Estimate its size (you already know it is {size_label}).
- Mention the number of targets.
- Mention the color of the targets.
Please respond in a {tone_style} tone. Do not use any formatting such as bold or italics. Write \
plain-text sentences only. Be brief.
Provide an assessment of your confidence in the region as a likely location for the targets. \
You are {q_lvl}ly confident.

The map (north up; '#' the region of interest, '.' the rest):
{ascii_map}"""


def ascii_map(label: ExploreLabel) -> str:
    return "\n".join("".join("#" if v else "." for v in row) for row in label.grid.tolist())


def fill_prompt(label: ExploreLabel, tone: str) -> str:
    """The thesis template with the label's values and ``tone`` substituted."""
    q = "moderate" if label.confidence == "moderate" else label.confidence
    return TEMPLATE.format(n_target=label.count, c_target=label.colour, size=label.percent,
                           size_label=label.size, tone_style=tone, q_lvl=q,
                           ascii_map=ascii_map(label))


def read_answer(text: str) -> str | None:
    """The mission statement in an answer (None when empty or too long)."""
    out = _clean(" ".join(text.split()))
    if not out or len(out) > MAX_PARAPHRASE_CHARS:
        return None
    return out


@dataclass(frozen=True)
class LLMResult:
    sentences: tuple[ExploreSentence, ...]
    requests: int
    dropped: dict[str, int]


def generate(labels: Sequence[ExploreLabel], backend: Backend, *, seed: int = 0,
             transcript: Transcript | NullTranscript | None = None) -> LLMResult:
    """One request per label; the kept answers as training pairs (module docstring)."""
    if not labels:
        raise UsageError("no labels to describe")
    log = transcript if transcript is not None else NullTranscript()
    name = f"llm:{getattr(backend, 'name', 'backend')}"
    log.write({"type": "session", "format": TRANSCRIPT_FORMAT, "command": "sentences --explore",
               "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
               "n": len(labels), "seed": seed, "backend": backend.describe()})
    seen = Dedupe(jaccard=0.8)
    out: list[ExploreSentence] = []
    dropped = {"duplicate": 0, "unreadable": 0}
    for i, lab in enumerate(labels):
        tone = random.Random(_h("explore-llm", seed, i, lab.key)).choice(TONES)
        messages = [Message("user", fill_prompt(lab, tone))]
        try:
            completion = backend.complete(messages)
        except BackendError as err:
            log.write({"type": "error", "label": lab.key, "kind": err.kind,
                       "message": err.message})
            raise
        text = read_answer(completion.text)
        kept = None
        if text is None:
            dropped["unreadable"] += 1
        elif not seen.add(text):
            dropped["duplicate"] += 1
        else:
            kept = text
            out.append(ExploreSentence(text, TASK, lab.key, "train", name, seed,
                                       f"tone={TONES.index(tone)}", lab.to_dict(), ()))
        log.write({"type": "exchange", "label": lab.key, "prompt_hash": prompt_hash(messages),
                   "messages": [m.to_dict() for m in messages], "answer": completion.text,
                   "model": completion.model, "kept": kept})
    log.write({"type": "result", "ok": True, "requests": len(labels), "sentences": len(out),
               "dropped": dropped})
    return LLMResult(tuple(out), len(labels), dropped)
