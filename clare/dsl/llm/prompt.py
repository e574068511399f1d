"""The prompt: what the LLM is given to write a task file (thesis 4.1.1 and 4.1.2).

The thesis lists the inputs: an environment description (objects and constraints), the task
instruction, the event alphabet, and the robots' capabilities. clare adds the language reference
and one or two worked examples, and asks for one task file with a description of every state
(and, on request, paraphrases of the task and of each state for distillation).

The language reference is *generated* from the sources of the language, not kept by hand: the
commented grammar ``clare/dsl/grammar.lark`` and the language sections of ``docs/dsl.md`` (see
:func:`dsl_reference`). The few-shot examples are task files from ``examples/tasks/``; by default
those whose events are disjoint from the environment's, so an example never gives away the answer.

Layout: one system message (role, rules, reference, examples: what depends on clare's version) and
one user message (environment, instruction, expectations, paraphrase request: what depends on the
question). Replays fall back to the user turns when the system message changed (see
:func:`clare.dsl.llm.backends.loose_hash`).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path

from clare import bundled
from clare.dsl.llm.backends import Message
from clare.dsl.llm.environment import Environment
from clare.dsl.llm.expectations import ACCEPT, REJECT, Expectation, format_word

#: The language reference and the few-shot examples, as the package ships them.
DSL_DOC = bundled.DSL_DOC
EXAMPLES_DIR = bundled.EXAMPLES / "tasks"

#: Sections of docs/dsl.md that describe the language. A ``##`` section is kept when its title
#: has one of these words, and so are its ``###`` subsections unless their title has a skip word
#: (the command line, the Python API, limits, extraction, canonical form and the grammar summary
#: are not the model's business; diagnostics reach it one by one, with their hints, in repairs).
_DOC_SECTION_WORDS = ("language", "syntax", "section", "guard", "transition", "semantic",
                      "paraphrase", "file", "example", "state", "event")
_DOC_SECTION_SKIP = ("diagnostic", "command", "cli", "limit", "api", "printer", "error code",
                     "implementation", "json", "hoa", "extraction", "canonical", "produce",
                     "grammar", "benchmark")
#: Most characters of docs/dsl.md put into the prompt.
MAX_DOC_CHARS = 16_000
#: Most few-shot examples chosen automatically.
DEFAULT_EXAMPLES = 2

#: The answer must look like this; extraction takes the first fenced block.
FENCE = "```python"


@cache
def grammar_text() -> str:
    return resources.files("clare.dsl").joinpath("grammar.lark").read_text(encoding="utf-8")


def doc_sections(text: str) -> str:
    """The language sections of a markdown document (see ``_DOC_SECTION_WORDS``)."""
    keep = []
    parent_kept = False
    in_fence = False
    chunks: list[list[str]] = [[]]
    for line in text.splitlines():
        if line.lstrip().startswith(("```", "~~~")):
            in_fence = not in_fence
        if not in_fence and re.match(r"#{2,3} ", line):
            chunks.append([])
        chunks[-1].append(line)
    for chunk in chunks[1:]:  # chunks[0]: the title and its introduction
        title = chunk[0].lower()
        skip = any(w in title for w in _DOC_SECTION_SKIP)
        if title.startswith("## "):
            parent_kept = not skip and any(w in title for w in _DOC_SECTION_WORDS)
            if parent_kept:
                keep.append("\n".join(chunk).strip())
        elif parent_kept and not skip:
            keep.append("\n".join(chunk).strip())
    out = "\n\n".join(keep)
    if len(out) > MAX_DOC_CHARS:
        out = out[:MAX_DOC_CHARS].rsplit("\n", 1)[0] + "\n[... the rest of docs/dsl.md omitted]"
    return out


def dsl_reference(doc_path: Path | None = None) -> str:
    """The language reference of the prompt: the grammar and the language part of docs/dsl.md."""
    path = DSL_DOC if doc_path is None else doc_path
    parts = ["The grammar (lark; its comments explain it):", "```", grammar_text().strip(), "```"]
    if path.is_file():
        sections = doc_sections(path.read_text(encoding="utf-8"))
        if sections:
            parts += ["", "From the language documentation (docs/dsl.md):", "", sections]
    return "\n".join(parts)


# -- few-shot examples ------------------------------------------------------------------------


@dataclass(frozen=True)
class Example:
    name: str
    text: str


def _declared_events(text: str) -> set[str]:
    m = re.search(r"(?ms)^EVENTS\s*=\s*\[(.*?)\]", text)
    return set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", m.group(1))) if m else set()


def default_examples(env: Environment, directory: Path = EXAMPLES_DIR,
                     n: int = DEFAULT_EXAMPLES) -> tuple[Example, ...]:
    """Up to ``n`` tasks from ``directory`` sharing no event with ``env`` (so none is the answer),
    those showing ``advance_case`` and paraphrases first, then by name."""
    if not directory.is_dir():
        return ()
    env_events = set(env.event_names)
    ranked = []
    for path in sorted(directory.glob("*.clare")):
        text = path.read_text(encoding="utf-8")
        if _declared_events(text) & env_events:
            continue
        score = ("advance_case" in text) + ("STATE_PARAPHRASES" in text)
        ranked.append((-score, path.name, Example(path.stem, text)))
    ranked.sort(key=lambda t: (t[0], t[1]))
    chosen = [e for _, _, e in ranked[:n]]
    return tuple(chosen)


def load_examples(paths: Sequence[str | Path]) -> tuple[Example, ...]:
    return tuple(Example(Path(p).stem, Path(p).read_text(encoding="utf-8")) for p in paths)


# -- the messages -----------------------------------------------------------------------------

RULES = """\
Rules:
1. Answer with exactly one task file inside one {fence} code block.
   The file is parsed, never run: write only the assignments the language has (TASK, EVENTS,
   STATES, INITIAL, ACCEPTING, DELTA and, when asked, TASK_PARAPHRASES and STATE_PARAPHRASES).
   No imports, no function definitions, no calls other than has, not_has, all_of, any_of,
   advance_if and advance_case.
2. EVENTS is the environment's event list, with exactly those names, in that order. Guards may
   only use these events.
3. Every state is a sub-task the robots can execute. Its description is one short imperative
   sentence that names an action (a capability's word) and the object it acts on.
4. TASK is the instruction, word for word.
5. INITIAL is the first sub-task; ACCEPTING lists the states in which the task is done.
6. Read the constraints: if something can be undone in the world (an object lost, dropped or
   reset), the automaton must go back to the state that fixes it.
7. Every state has exactly one transition in DELTA; a state with nothing left to do stays put
   (`"goal": "goal"`)."""

SYSTEM_HEAD = """\
You translate instructions for a team of robots into task files of the clare task language.
A task file defines a deterministic finite automaton A = (Q, Sigma, delta, q0, F): each state is
a sub-task with a natural-language description; the alphabet is a set of boolean events the robots
observe at every step; transitions are built only from the library's guards has(e), not_has(e),
all_of(...), any_of(...) and combinators advance_if(guard, yes, no) and
advance_case((guard, state), ..., default=state), where the first case whose guard holds wins."""


def system_message(examples: Sequence[Example], reference: str | None = None) -> Message:
    parts = [SYSTEM_HEAD, "", RULES.format(fence=FENCE), "",
             reference if reference is not None else dsl_reference()]
    if examples:
        parts += ["", "Examples of complete task files (from other environments):"]
        for ex in examples:
            parts += ["", f"{ex.name}.clare:", FENCE, ex.text.strip(), "```"]
    return Message("system", "\n".join(parts))


def describe_environment(env: Environment) -> str:
    lines = [f"Environment: {env.title or env.name} ({env.name})", env.description]
    if env.robots:
        lines += ["", f"Robots: {env.robots}"]
    lines += ["", "Objects:"]
    for o in env.objects:
        also = f" (also called: {', '.join(o.aliases)})" if o.aliases else ""
        lines.append(f"- {o.name}{also}: {o.description}")
    lines += ["", "Events (the alphabet, in this order; each is true in a step when it holds):"]
    for e in env.events:
        lines.append(f"- {e.name}: {e.meaning}")
    lines += ["", "Capabilities (what the robots can do):"]
    every = set(env.object_names)
    for c in env.capabilities:
        on = "any object" if set(c.objects) == every else ", ".join(c.objects)
        lines.append(f"- {c.name}: {c.description} Acts on: {on}. Words: {', '.join(c.keywords)}.")
    if env.constraints:
        lines += ["", "Constraints:"]
        lines += [f"- {c}" for c in env.constraints]
    return "\n".join(lines)


def describe_expectation(x: Expectation) -> str:
    word = format_word(x.word)
    steps = f"after the steps {word}" if word else "before any step"
    if x.target == ACCEPT:
        end = "be in an accepting state"
    elif x.target == REJECT:
        end = "be in a state that is not accepting"
    else:
        end = f"be in the state named {x.target!r}"
    return f"- `{x.source}`: {steps}, the automaton must {end}."


def user_message(instruction: str, env: Environment, expectations: Sequence[Expectation] = (),
                 task_paraphrases: int = 0, state_paraphrases: int = 0) -> Message:
    parts = [describe_environment(env), "", f"Instruction: {instruction}"]
    if expectations:
        parts += ["", "The automaton must satisfy these checks (a word is a sequence of steps "
                      "separated by ';', the events true in a step separated by ',', '-' for a "
                      "step in which no event holds):"]
        parts += [describe_expectation(x) for x in expectations]
    if task_paraphrases or state_paraphrases:
        parts.append("")
        if task_paraphrases:
            parts.append(f"Add TASK_PARAPHRASES: {task_paraphrases} different ways a person "
                         "could give this instruction (terse, chatty, addressed to the team).")
        if state_paraphrases:
            parts.append(f"Add STATE_PARAPHRASES: for every state, {state_paraphrases} different "
                         "ways of saying its sub-task.")
    parts += ["", f"Write the task file, in one {FENCE} block."]
    return Message("user", "\n".join(parts))


def translate_messages(instruction: str, env: Environment, *,
                       examples: Sequence[Example] | None = None,
                       expectations: Sequence[Expectation] = (),
                       task_paraphrases: int = 0, state_paraphrases: int = 0,
                       reference: str | None = None) -> list[Message]:
    """The first conversation of a translation: a system and a user message."""
    chosen = default_examples(env) if examples is None else tuple(examples)
    return [system_message(chosen, reference),
            user_message(instruction, env, expectations, task_paraphrases, state_paraphrases)]


def repair_message(problems: Sequence[str]) -> Message:
    """The next user turn after a failed attempt: each problem on its own line."""
    lines = [f"Your task file has {len(problems)} problem(s):"]
    lines += [f"- {p}" for p in problems]
    lines += ["", "Line and column numbers refer to your last answer. "
              f"Answer with the complete corrected task file, in one {FENCE} block."]
    return Message("user", "\n".join(lines))
