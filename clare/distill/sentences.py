"""The sentence-label data engine (thesis 3.2): many diverse sentences per label, offline.

A *label* is a task (its ``TASK`` sentence) or a sub-task (a state and its description). The
offline generator rewrites the label's canonical sentence: every phrase it recognises from a
per-concept synonym lexicon (objects: flag, base, goal, switch, area, formation, enemy; colours;
verbs: find, explore, carry, navigate, defend, stay; the adjectives tight and wide; connectives)
becomes a slot, refilled with a synonym; around the body go a role address ("Recon squad, ..."),
a frame ("Your mission is to ..."), an adverb after the first verb (sometimes ungrammatical, as
people and LLMs write: "locate swiftly to"), a word-order variant (a fronted purpose or
prepositional phrase, "First ... Then ...") and an unrelated clause ("Keep comms open.").

**Held out by lexicon and template, not by sentence.** Every lexicon list (each concept's
synonyms, the roles, adverbs, clauses) and every template list (addresses, frames, orders) is cut
in two by a seeded hash of its entries (:func:`make_split`): training sentences use only the
``train`` half, held-out sentences only the ``heldout`` half of every list a sentence draws from,
so a held-out sentence shares no object name, role, adverb, clause or template with any training
sentence. The canonical word of each concept stays in training (the task file's sentences are
training data).

Everything is deterministic per seed (string hashing by SHA-256, never Python's ``hash``), and
exact and near-duplicate sentences (the same content words in another order) are dropped per
label. The LLM route (``clare sentences --backend``) is :mod:`clare.dsl.llm.paraphrasing`.
JSONL out (:func:`dump_jsonl`), one :class:`Sentence` a line.
"""

from __future__ import annotations

import hashlib
import json
import random
import re
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from clare.automata.automaton import Automaton
from clare.errors import DistillError

GENERATOR = "offline/1"

#: Concepts -> phrases. The first entry is canonical (kept in training). Object phrases carry no
#: article except the base's (``back to base`` / ``back to the depot``).
LEXICON: dict[str, tuple[str, ...]] = {
    "flag": ("flag", "banner", "marker", "pennant", "token", "standard", "emblem", "target",
             "ensign", "streamer", "trophy", "guidon", "prize", "relic"),
    "base": ("base", "home", "the depot", "the hub", "the station", "the outpost", "HQ",
             "headquarters", "the post", "the garrison", "the command post", "the rally point",
             "the start area", "the nest", "the dock", "the camp", "the stronghold",
             "the safe zone", "the den", "the barracks"),
    "goal": ("goal", "objective", "endpoint", "checkpoint", "destination", "exit", "finish",
             "end zone", "extraction point", "landing zone", "final waypoint", "terminus",
             "arrival pad", "gateway", "home stretch"),
    "switch": ("switch", "button", "lever", "trigger", "pressure plate", "toggle", "actuator",
               "control panel", "floor pad", "activation plate", "keypad", "plunger",
               "release catch"),
    "area": ("environment", "area", "map", "field", "arena", "sector", "zone", "terrain", "grid",
             "battlefield", "region", "premises", "territory", "surroundings", "course"),
    "formation": ("formation", "ring", "circle", "perimeter", "pattern", "cordon", "screen",
                  "arrangement", "cluster", "shape", "orbit", "radius", "configuration",
                  "deployment", "layout"),
    "enemy": ("enemy", "intruder", "hostile", "opponent", "adversary", "attacker", "raider",
              "rival", "trespasser", "threat"),
    "tight": ("tight", "narrow", "compact", "small", "close", "snug", "dense", "packed",
              "short-range", "contracted", "constricted", "cramped", "minimal", "huddled"),
    "wide": ("wide", "broad", "large", "extended", "loose", "spread-out", "sparse", "long-range",
             "generous", "expanded", "open", "sprawling", "far-flung", "roomy"),
    "red": ("red", "crimson", "scarlet", "ruby", "vermilion", "cherry", "cardinal", "carmine",
            "garnet", "maroon"),
    "green": ("green", "emerald", "lime", "jade", "olive", "mint", "chartreuse", "pine",
              "sage", "verdant"),
    "blue": ("blue", "azure", "navy", "sapphire", "cobalt", "cerulean", "ultramarine", "denim",
             "cornflower", "sky-coloured"),
    "purple": ("purple", "violet", "magenta", "lavender", "lilac", "plum", "amethyst", "mauve",
               "orchid", "grape"),
    "yellow": ("yellow", "golden", "amber", "lemon", "canary", "mustard", "saffron"),
    "orange": ("orange", "tangerine", "apricot", "copper", "rust", "pumpkin"),
    "find": ("find", "locate", "look for", "seek out", "track down", "hunt for", "discover",
             "spot", "pinpoint", "acquire", "uncover", "detect", "identify", "trace",
             "get eyes on"),
    "explore": ("explore", "search", "scout", "sweep", "survey", "comb", "scour", "patrol",
                "roam", "reconnoitre", "canvass", "probe", "traverse", "investigate", "crawl"),
    "carry": ("carry", "bring", "take", "haul", "deliver", "transport", "ferry", "relay",
              "escort", "drag", "lug", "shuttle", "convey", "tow", "hand over"),
    "navigate": ("navigate", "go", "head", "move", "proceed", "travel", "drive", "make your way",
                 "relocate", "advance", "journey", "roll", "steer", "push on", "fly"),
    "defend": ("defend", "guard", "protect", "shield", "secure", "safeguard", "watch over",
               "hold", "cover", "keep watch on", "fortify", "preserve", "defend and circle",
               "stand sentry over"),
    "stay_idle": ("stay idle", "remain idle", "wait", "stand by", "keep position", "do nothing",
                  "power down", "rest", "remain stationary", "stay put", "park", "loiter",
                  "sit tight", "await orders", "hover in place", "stand down", "hibernate",
                  "pause", "hang back", "stay still"),
    "then": ("then", "after that", "and then", "next", "afterwards", "subsequently",
             "following that", "once done", "later", "thereafter"),
}

ROLES: tuple[str, ...] = (
    "team", "all units", "recon squad", "robots", "agents", "drones", "scouts", "alpha",
    "bravo group", "everyone", "operators", "crew", "fleet", "swarm", "platoon", "sentries",
    "rovers", "guard detail", "search party", "strike wing", "task force", "couriers",
    "unit one", "convoy", "pathfinders", "bots", "rover pack", "escorts", "response cell",
    "outriders",
)
ADVERBS: tuple[str, ...] = (
    "quickly", "swiftly", "carefully", "immediately", "promptly", "efficiently", "at once",
    "rapidly", "cautiously", "without delay", "steadily", "methodically", "quietly", "briskly",
    "urgently", "diligently", "smoothly", "right away", "as a priority", "calmly",
)
CLAUSES: tuple[str, ...] = (
    "Keep comms clear.", "Maintain radio silence.", "Report any anomalies.", "Conserve battery.",
    "Log your positions every minute.", "Mind the walls.", "Keep your speed moderate.",
    "Acknowledge when done.", "Over.", "Stay clear of the water.", "Watch your spacing.",
    "Keep cameras recording.", "Avoid collisions with teammates.", "Check in every thirty seconds.",
    "Keep your lights on.", "Do not cross the boundary.", "Prioritise safety.",
    "Keep the telemetry streaming.", "Stay off the grass.", "Send status updates regularly.",
    "Recharge later.", "Keep noise to a minimum.", "Sync clocks before moving.",
    "Keep the uplink alive.", "Keep altitude steady.", "Report your battery level.",
    "Ignore the spectators.", "Respect the painted lines.",
)
#: Orders that are no task of any robot family (the ``none`` label: a tracker must refuse them).
OFF_TOPIC: tuple[str, ...] = (
    "bake a chocolate cake", "water the plants", "write a poem about autumn",
    "sort the parcels by weight", "paint the fence white", "count the chairs in the hall",
    "play some music", "clean the windows", "translate the letter into French",
    "fold the laundry", "tune the piano", "summarise the news", "order a pizza",
    "brew a pot of coffee", "calculate the monthly budget", "knit a scarf",
    "read the weather forecast aloud", "vacuum the carpet", "feed the cat",
    "file the tax return", "rearrange the bookshelf", "wash the dishes",
    "book a table for two", "polish the shoes", "dance to the song", "mow the lawn",
    "decorate the tree", "print the invoices", "iron the shirts", "sing the anthem",
    "update the spreadsheet", "make a sandwich", "practise the violin",
    "answer the emails", "recite the alphabet", "stack the crates in the kitchen",
)

#: Address templates ({R}: role, capitalised where it opens the sentence; {B}: body).
ADDRESSES: tuple[str, ...] = (
    "{B}", "{R}, {b}", "{R}: {b}", "Attention {r}: {b}", "{B_} , {r}.", "{R} - {b}",
    "Orders for {r}: {b}", "{R}, listen up. {B}", "Message to {r}: {b}", "Okay {r}, {b}",
    "Hey {r}, {b}", "{R}, copy this: {b}", "Calling {r}. {B}", "To all {r}: {b}",
    "{R}, your orders: {b}", "Heads up {r}, {b}",
)
#: Frames around the body ({b}: body in lower case first letter; {B}: as written).
FRAMES: tuple[str, ...] = (
    "{B}", "Your mission is to {b}", "I need you to {b}", "Please {b}", "You must {b}",
    "New orders: {b}", "Priority task: {b}", "Kindly {b}", "{B_} now.",
    "{B_} as soon as possible.", "Your job: {b}", "The plan is to {b}", "Time to {b}",
    "Current assignment: {b}", "Be sure to {b}", "We need you to {b}", "Task: {b}",
    "Be ready to {b}", "Make sure you {b}", "Instruction: {b}",
)
#: Word-order variants of the body (applied when they match).
ORDERS: tuple[str, ...] = ("as_is", "front_purpose", "front_pp", "first_then", "split_then",
                           "front_once")

#: How an ambiguous sentence joins two tasks.
JOINS: tuple[str, ...] = ("either {a} or {b}", "{a}, or maybe {b}", "{a}; alternatively, {b}",
                          "{a} or {b}, whichever you prefer", "{a} or else {b}",
                          "{a} unless you would rather {b}")

#: Template lists (split like the lexicon) and free lexicon lists.
TEMPLATES: dict[str, tuple[str, ...]] = {"address": ADDRESSES, "frame": FRAMES, "order": ORDERS,
                                         "join": JOINS}
WORDS: dict[str, tuple[str, ...]] = {"role": ROLES, "adverb": ADVERBS, "clause": CLAUSES,
                                     "off_topic": OFF_TOPIC}
#: The task name of off-topic sentences, and the joiner of ambiguous ones ("a|b").
NONE = "none"

#: Concepts that are verbs (an adverb may follow the first of them).
VERBS = ("find", "explore", "carry", "navigate", "defend", "stay_idle")


@dataclass(frozen=True)
class Label:
    """One thing a sentence can mean: a task (``state`` None) or a sub-task of it."""

    task: str
    state: str | None
    text: str

    @property
    def key(self) -> str:
        return self.task if self.state is None else f"{self.task}.{self.state}"


@dataclass(frozen=True)
class Sentence:
    """One generated sentence and where it came from (one JSONL line)."""

    text: str
    task: str
    state: str | None
    split: str
    generator: str
    seed: int
    template: str = ""

    def to_json(self) -> str:
        return json.dumps(asdict(self), ensure_ascii=False)


@dataclass(frozen=True)
class Split:
    """Each lexicon and template list cut into a ``train`` and a ``heldout`` part."""

    train: dict[str, tuple[str, ...]]
    heldout: dict[str, tuple[str, ...]]
    seed: int

    def part(self, split: str) -> dict[str, tuple[str, ...]]:
        if split not in ("train", "heldout"):
            raise DistillError(f"split must be 'train' or 'heldout', got {split!r}")
        return self.train if split == "train" else self.heldout

    def heldout_terms(self, text: str) -> list[str]:
        """Held-out lexicon entries (objects, colours, verbs, roles) that occur in ``text`` (for
        the task sentences' lists of :func:`make_split`)."""
        low = " " + _words(text) + " "
        out = []
        for name, items in self.heldout.items():
            if name in TEMPLATES or name == "clause":
                continue
            out += [x for x in items if f" {_words(x)} " in low]
        return out


def _h(*parts: object) -> int:
    return int.from_bytes(hashlib.sha256("\x1f".join(map(str, parts)).encode()).digest()[:8],
                          "big")


def _words(text: str) -> str:
    return " ".join(re.findall(r"[a-z0-9]+", text.lower()))


def cut_lists(lists: dict[str, tuple[str, ...]], seed: int, heldout: float,
              salt: str = "split") -> Split:
    """Cut every list by a seeded hash (``salt``, ``seed``, list name, entry): about ``heldout``
    of each list is held out, at least one entry on each side, the canonical first entry always
    in training. The one cut of every label kind's lexicons and templates."""
    if not 0.0 < heldout < 1.0:
        raise DistillError(f"the held-out fraction must be in (0, 1), got {heldout}")
    train: dict[str, tuple[str, ...]] = {}
    held: dict[str, tuple[str, ...]] = {}
    for name, items in lists.items():
        rest = sorted(items[1:], key=lambda x: _h(salt, seed, name, x))
        k = min(max(1, round(heldout * len(items))), len(rest))
        held[name] = tuple(x for x in items if x in rest[:k])
        train[name] = tuple(x for x in items if x not in held[name])
    return Split(train, held, seed)


def make_split(seed: int = 0, heldout: float = 0.3) -> Split:
    """The task and sub-task sentences' cut (:func:`cut_lists` over the lexicons, words and
    templates)."""
    return cut_lists({**LEXICON, **WORDS, **TEMPLATES}, seed, heldout)


# -- rewriting a canonical sentence -----------------------------------------------------------

_DET = r"(?:the |a |your |our )"


def _patterns() -> list[tuple[str, re.Pattern[str]]]:
    pats = []
    for name, items in LEXICON.items():
        for phrase in items:
            words = re.escape(phrase.lower().removeprefix("the ")).replace(r"\ ", r"[\s-]+")
            det = _DET + "?" if name == "base" else ""
            pats.append((name, phrase, re.compile(rf"\b{det}{words}\b", re.I)))
    pats.sort(key=lambda t: -len(t[1]))
    return [(n, p) for n, _, p in pats]


_PATTERNS = _patterns()


def slots(text: str) -> tuple[str, list[str]]:
    """The canonical sentence with every recognised phrase replaced by ``{k}``, and the concept
    of each slot (``"Find the red flag."`` -> ``("{0} the {1} {2}.", ["find", "red", "flag"])``).
    """
    found: list[tuple[int, int, str]] = []
    taken = [False] * len(text)
    for name, pat in _PATTERNS:
        for m in pat.finditer(text):
            if any(taken[m.start():m.end()]):
                continue
            for i in range(m.start(), m.end()):
                taken[i] = True
            found.append((m.start(), m.end(), name))
    found.sort()
    out, names, pos = [], [], 0
    for start, end, name in found:
        out.append(text[pos:start].replace("{", "(").replace("}", ")"))
        out.append("{" + str(len(names)) + "}")
        names.append(name)
        pos = end
    out.append(text[pos:].replace("{", "(").replace("}", ")"))
    return "".join(out), names


def _cap(s: str) -> str:
    return s[:1].upper() + s[1:]


def _low(s: str) -> str:
    return s if s[:2].isupper() or s.startswith("HQ") else s[:1].lower() + s[1:]


def _strip_end(s: str) -> str:
    return s.rstrip(" .!")


def _order(body: str, how: str) -> str | None:
    """A word-order variant of ``body`` (None when it does not apply)."""
    b = _strip_end(body)
    if how == "as_is":
        return body
    if how == "front_purpose":
        m = re.match(r"^(.+?) (to (?:\w+ ){0,2}?(?:the|a|your) .+)$", b)
        if m and not m.group(1).lower().endswith(("back", "it", "next")):
            return f"{_cap(m.group(2))}, {_low(m.group(1))}."
        return None
    if how == "front_pp":
        m = re.match(r"^(.+?) ((?:in|at|from|with|within) (?:a|an|the) .+)$", b)
        if m:
            return f"{_cap(m.group(2))}, {_low(m.group(1))}."
        return None
    if how in ("first_then", "split_then"):
        m = re.match(r"^(.+?),? (?:and )?then (.+)$", b)
        if not m:
            return None
        if how == "first_then":
            return f"First {_low(m.group(1))}, then {_low(m.group(2))}."
        return f"{_cap(m.group(1))}. Then {_low(m.group(2))}."
    if how == "front_once":
        m = re.match(r"^(.+?),? (?:and )?then (.+)$", b)
        if m:
            return f"Once you {_low(m.group(1))}, {_low(m.group(2))}."
        return None
    raise DistillError(f"unknown order variant {how!r}")


def _fill(frame: str, body: str) -> str:
    b = _strip_end(body)
    return (frame.replace("{B_}", _cap(b)).replace("{B}", _cap(body))
            .replace("{b}", _low(body)))


def substitute(text: str, rng: random.Random, lex: dict[str, tuple[str, ...]],
               adverb: float = 0.35) -> str:
    """``text`` with every recognised phrase replaced by a synonym from ``lex`` (and maybe an
    adverb after the first verb); no address, frame or clause."""
    skeleton, names = slots(text)
    fills = [rng.choice(lex[name]) for name in names]
    verb_at = next((i for i, n in enumerate(names) if n in VERBS), None)
    if verb_at is not None and rng.random() < adverb:
        fills[verb_at] = f"{fills[verb_at]} {rng.choice(lex['adverb'])}"
    return skeleton.format(*fills)


def rewrite(text: str, rng: random.Random, lex: dict[str, tuple[str, ...]],
            adverb: float = 0.35, clause: float = 0.35) -> tuple[str, str]:
    """One variant of ``text`` drawn from the lists ``lex`` (one part of a :class:`Split`);
    (sentence, template id)."""
    body = substitute(text, rng, lex, adverb)
    frame = rng.choice(lex["frame"])
    how, ordered = "as_is", body
    # a fronted phrase only after a frame that takes a sentence ("We need you to at the post,
    # stand by" reads as no one writes)
    if frame.startswith("{B") or ": {b}" in frame:
        orders = list(lex["order"])
        rng.shuffle(orders)
        for o in orders:
            v = _order(body, o)
            if v is not None:
                how, ordered = o, v
                break
    framed = _fill(frame, ordered)
    address = rng.choice(lex["address"])
    role = rng.choice(lex["role"])
    out = (address.replace("{R}", _cap(role)).replace("{r}", role)
           .replace("{B_}", _cap(_strip_end(framed))).replace("{B}", _cap(framed))
           .replace("{b}", _low(framed)))
    if rng.random() < clause:
        out = _strip_end(out) + ". " + rng.choice(lex["clause"])
    out = re.sub(r"\s+", " ", out).replace(" ,", ",").strip()
    if out[-1] not in ".!?":
        out += "."
    template = f"a{ADDRESSES.index(address)}/f{FRAMES.index(frame)}/{how}"
    return _cap(out), template


# -- de-duplication ---------------------------------------------------------------------------

_STOP = frozenset("a an the to of and then it its your our you all is are be".split())


def near_key(text: str) -> frozenset[str]:
    """Near-duplicate key: the set of content words (order, case and punctuation ignored)."""
    return frozenset(w for w in _words(text).split() if w not in _STOP)


class Dedupe:
    """Drops exact and near duplicates (same content words, or Jaccard >= ``jaccard`` against
    a kept sentence when ``jaccard`` < 1; that check is quadratic, for small LLM batches)."""

    def __init__(self, jaccard: float = 1.0) -> None:
        self.keys: set[frozenset[str]] = set()
        self.kept: list[frozenset[str]] = []
        self.jaccard = jaccard

    def add(self, text: str) -> bool:
        k = near_key(text)
        if not k or k in self.keys:
            return False
        if self.jaccard < 1.0:
            for other in self.kept:
                if len(k & other) / len(k | other) >= self.jaccard:
                    return False
            self.kept.append(k)
        self.keys.add(k)
        return True


# -- labels and generation ----------------------------------------------------------------------


def labels(automata: Sequence[Automaton]) -> list[Label]:
    """Every task and every (task, state) of a family, with its canonical sentence."""
    out = []
    for a in automata:
        name = a.name or "task"
        out.append(Label(name, None, a.task or name))
        for s in a.states:
            out.append(Label(name, s.name, s.description or s.name.replace("_", " ")))
    return out


def generate(label: Label, n: int, split: str = "train", seed: int = 0,
             cut: Split | None = None, max_tries: int = 40) -> list[Sentence]:
    """Up to ``n`` distinct sentences for ``label`` from the ``split`` half of the lists,
    deterministic in (label, split, seed, cut)."""
    if n < 0:
        raise DistillError("the number of sentences cannot be negative")
    cut = cut or make_split(seed)
    lex = cut.part(split)
    rng = random.Random(_h("generate", seed, cut.seed, split, label.key, label.text))
    seen = Dedupe()
    out: list[Sentence] = []
    if split == "train":
        seen.add(label.text)
    tries = 0
    while len(out) < n and tries < max_tries * max(n, 1):
        tries += 1
        text, template = rewrite(label.text, rng, lex)
        if split == "heldout" and _words(text) == _words(label.text):
            continue
        if seen.add(text):
            out.append(Sentence(text, label.task, label.state, split, GENERATOR, seed, template))
    return out


def _frame_only(body: str, rng: random.Random, lex: dict[str, tuple[str, ...]]) -> tuple[str, str]:
    """``body`` in an address and a frame (and maybe a clause), no rewriting."""
    frame = rng.choice(lex["frame"])
    address = rng.choice(lex["address"])
    role = rng.choice(lex["role"])
    framed = _fill(frame, body)
    out = (address.replace("{R}", _cap(role)).replace("{r}", role)
           .replace("{B_}", _cap(_strip_end(framed))).replace("{B}", _cap(framed))
           .replace("{b}", _low(framed)))
    if rng.random() < 0.35:
        out = _strip_end(out) + ". " + rng.choice(lex["clause"])
    out = re.sub(r"\s+", " ", out).replace(" ,", ",").strip()
    if out[-1] not in ".!?":
        out += "."
    return _cap(out), f"a{ADDRESSES.index(address)}/f{FRAMES.index(frame)}/as_is"


def off_topic(n: int, split: str = "train", seed: int = 0, cut: Split | None = None,
              max_tries: int = 40) -> list[Sentence]:
    """Up to ``n`` orders that mean no task (label :data:`NONE`), from the ``split`` half of the
    off-topic list and the templates."""
    cut = cut or make_split(seed)
    lex = cut.part(split)
    rng = random.Random(_h("off_topic", seed, cut.seed, split))
    seen, out = Dedupe(), []
    for _ in range(max_tries * max(n, 1)):
        if len(out) >= n:
            break
        text, template = _frame_only(rng.choice(lex["off_topic"]) + ".", rng, lex)
        if seen.add(text):
            out.append(Sentence(text, NONE, None, split, GENERATOR, seed, template))
    return out


def ambiguous(automata: Sequence[Automaton], n: int, split: str = "train", seed: int = 0,
              cut: Split | None = None, max_tries: int = 40) -> list[Sentence]:
    """Up to ``n`` task sentences that name two tasks of the family equally ("Either A or B",
    task ``"a|b"``): a tracker must not pick one of them."""
    cut = cut or make_split(seed)
    lex = cut.part(split)
    tasks = [(a.name or "task", a.task or a.name or "task") for a in automata]
    if len(tasks) < 2:
        return []
    rng = random.Random(_h("ambiguous", seed, cut.seed, split, *[t for t, _ in tasks]))
    seen, out = Dedupe(), []
    for _ in range(max_tries * max(n, 1)):
        if len(out) >= n:
            break
        (ta, xa), (tb, xb) = rng.sample(tasks, 2)
        a = _strip_end(substitute(xa, rng, lex, 0.2))
        b = _low(_strip_end(substitute(xb, rng, lex, 0.2)))
        join = rng.choice(lex["join"])
        text, tid = _frame_only(join.format(a=_low(a), b=b) + ".", rng, lex)
        if seen.add(text):
            pair = "|".join(sorted((ta, tb)))
            out.append(Sentence(text, pair, None, split, GENERATOR, seed,
                                tid.replace("as_is", f"j{JOINS.index(join)}")))
    return out


def refusals(sentences: Iterable[Sentence]) -> list[tuple[str, tuple[str, ...]]]:
    """The training sentences a tracker must refuse, as (text, the tasks it names equally; ()
    for none): what :func:`clare.distill.dataset.build` takes as ``rejects``."""
    return [(s.text, () if s.task == NONE else tuple(s.task.split("|"))) for s in sentences
            if s.split == "train" and (s.task == NONE or "|" in s.task)]


def generate_family(automata: Sequence[Automaton], n: int, n_heldout: int = 0, seed: int = 0,
                    heldout: float = 0.3, progress: bool = False,
                    rejects: bool = True) -> list[Sentence]:
    """``n`` training and ``n_heldout`` held-out sentences per label of the family; with
    ``rejects``, a quarter as many off-topic (:func:`off_topic`) and ambiguous
    (:func:`ambiguous`) ones, which a tracker is trained to refuse."""
    cut = make_split(seed, heldout)
    out: list[Sentence] = []
    labs = labels(automata)
    it: Iterable[Label] = labs
    if progress:
        from tqdm import tqdm

        it = tqdm(labs, desc="sentences", unit="label")
    for lab in it:
        out += generate(lab, n, "train", seed, cut)
        out += generate(lab, n_heldout, "heldout", seed, cut)
    if rejects:
        k = max(1, n // 4) if n else 0
        out += off_topic(k, "train", seed, cut) + off_topic(n_heldout // 4, "heldout", seed, cut)
        out += ambiguous(automata, k, "train", seed, cut)
        out += ambiguous(automata, n_heldout // 4, "heldout", seed, cut)
    return out


# -- JSONL ------------------------------------------------------------------------------------


def dump_jsonl(sentences: Iterable[Sentence], path: str | Path) -> int:
    """Write one JSON object a line (atomically); the number written."""
    p = Path(path)
    rows = [s.to_json() for s in sentences]
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text("".join(r + "\n" for r in rows), encoding="utf-8")
    tmp.replace(p)
    return len(rows)


def load_jsonl(path: str | Path) -> list[Sentence]:
    """Read a file written by :func:`dump_jsonl` (or by hand: ``text``, ``task``, ``state``;
    ``split`` defaults to heldout, ``generator`` to ``hand``)."""
    p = Path(path)
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except OSError as err:
        raise DistillError(f"{p}: cannot read sentence file: {err}") from None
    out = []
    for i, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            d = json.loads(line)
            out.append(Sentence(str(d["text"]), str(d["task"]), d.get("state"),
                                str(d.get("split", "heldout")), str(d.get("generator", "hand")),
                                int(d.get("seed", 0)), str(d.get("template", ""))))
        except (ValueError, KeyError, TypeError) as err:
            raise DistillError(f"{p}:{i}:1: not a sentence record: {err}",
                               hint='one JSON object a line: {"text", "task", "state"}') from None
    return out
