"""The offline generator of exploration sentences (thesis 3.2), held out by template and lexicon.

Each sentence describes an :class:`~clare.explore.labels.ExploreLabel` in words: where the ROI is
(its centroid's position bins, :attr:`ExploreLabel.position`, in every common form: corner,
compass direction or quadrant, edge, the centre, just off the centre, along an edge to one side,
or as two axis phrases), its size (percent of the map and a size word), the target colour, the
count and the confidence. A sentence is a *template* (:data:`TEMPLATES`) whose slots are filled
from *lexicon lists* (:data:`LEXICON`: verbs, nouns, colour words, count words, size words,
percent phrasings, confidence phrasings, position phrasings per form).

**Held out by template and lexicon.** :func:`make_split` cuts every template and lexicon list in
two by a seeded SHA-256 hash of its entries (the engine's :func:`clare.distill.sentences._h`),
at least one entry on each side, the first (canonical) entry in training. Training sentences use
only ``train`` entries, held-out sentences only ``heldout`` ones, so the two splits share no
template and no lexicon entry (each record lists the entries it used: ``lexicon``). Held-out
labels are drawn from a separate seed stream.

Records are the sentence engine's JSONL (:func:`clare.distill.sentences.dump_jsonl`; ``text``,
``task`` = ``"explore"``, ``state`` = the label's key, ``split``, ``generator``, ``seed``,
``template``) plus ``label`` (:meth:`ExploreLabel.to_dict`) and ``lexicon``; exact and
near-duplicate sentences are dropped by the engine's :class:`~clare.distill.sentences.Dedupe`.
"""

from __future__ import annotations

import json
import random
import re
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path

from clare.distill.sentences import Dedupe, Split, _h, cut_lists, dump_jsonl
from clare.errors import DistillError
from clare.explore.labels import (
    COLOURS,
    CONFIDENCES,
    COUNTS,
    SIZE_LABELS,
    ExploreLabel,
    sample_label,
)

GENERATOR = "explore-offline/1"
TASK = "explore"

#: Sentence templates. Slots: {verb} {pos} {count} {colour} {noun} {word} {pct} {conf}.
TEMPLATES: tuple[str, ...] = (
    "{verb} {pos} for {count} {colour} {noun}. The region is {word}, {pct}. {conf}",
    "{count} {colour} {noun} should be {pos}, in a {word} area of {pct}. {conf}",
    "Look {pos}: a {word} zone covering {pct} probably holds {count} {colour} {noun}. {conf}",
    "Team, {verb} the {word} region {pos} ({pct}) and find {count} {colour} {noun}. {conf}",
    "Our best guess is {pos}. Expect {count} {colour} {noun} in a {word} patch, {pct}. {conf}",
    "{conf} The {colour} {noun}, {count} in total, are {pos} within a {word} area ({pct}).",
    "Head {pos} and {verb} a {word} stretch of {pct}; you are after {count} {colour} {noun}. "
    "{conf}",
    "Mission: {count} {colour} {noun}. Location: {pos}. Size: {word}, {pct}. {conf}",
    "Intel puts {count} {colour} {noun} {pos}. It is a {word} area, {pct}. {conf}",
    "Please {verb} {pos}, a {word} region of {pct}, for {count} {colour} {noun}. {conf}",
    "{pos}, there is a {word} area ({pct}) where {count} {colour} {noun} may be. {conf}",
    "Robots, {count} {colour} {noun} are hidden {pos}. {verb} that {word} spot, {pct}. {conf}",
    "Go {pos}. The {word} search zone ({pct}) should contain {count} {colour} {noun}. {conf}",
    "Find {count} {colour} {noun}; they are likely {pos}, in a {word} region of {pct}. {conf}",
    "Your target area is {pos}: {word}, {pct}. {verb} it for {count} {colour} {noun}. {conf}",
    "Somewhere {pos}, in a {word} area of {pct}, lie {count} {colour} {noun}. {conf}",
    "Heads up: {count} {colour} {noun} were reported {pos}. {verb} the {word} area there, "
    "{pct}. {conf}",
    "Priority sweep {pos}. We expect {count} {colour} {noun} in a {word} region ({pct}). {conf}",
    "{verb} {pos}. Target: {count} {colour} {noun}. The zone is {word}, {pct}. {conf}",
    "The {word} area {pos}, {pct}, is where {count} {colour} {noun} should turn up. {conf}",
    "Everyone move {pos} and {verb} a {word} region of {pct} for {count} {colour} {noun}. {conf}",
    "New tasking: {count} {colour} {noun}, likely {pos}, spread over a {word} area of {pct}. "
    "{conf}",
    "{conf} {verb} {pos}: {count} {colour} {noun} in a {word} region, {pct}.",
    "I think {count} {colour} {noun} are {pos}; {verb} that {word} patch of {pct}. {conf}",
)

_COLOUR_WORDS: dict[str, tuple[str, ...]] = {
    "red": ("red", "crimson", "scarlet", "ruby-red", "bright red", "cherry-red", "reddish",
            "brick-red", "blood-red", "rose-red", "tomato-red", "fire-engine red"),
    "blue": ("blue", "navy", "azure", "sky-blue", "cobalt", "deep blue", "bluish", "royal blue",
             "ocean-blue", "steel-blue", "indigo", "baby blue"),
    "green": ("green", "emerald", "lime-green", "olive-green", "jade", "bright green",
              "greenish", "forest-green", "grass-green", "mint-green", "leaf-green", "sea-green"),
    "yellow": ("yellow", "golden", "lemon-yellow", "canary-yellow", "mustard", "bright yellow",
               "yellowish", "sunflower-yellow", "butter-yellow", "amber", "gold",
               "banana-yellow"),
    "purple": ("purple", "violet", "lilac", "plum", "lavender", "deep purple", "purplish", "mauve",
               "amethyst", "grape-coloured", "magenta", "orchid"),
}
_COUNT_WORDS: dict[int, tuple[str, ...]] = {
    1: ("one", "1", "a single", "exactly one", "a lone",  "just one", "only one", "one single"),
    2: ("two", "2", "a pair of", "exactly two", "a couple of", "two separate", "a duo of",
        "two distinct"),
    3: ("three", "3", "a trio of", "exactly three", "three separate", "a set of three",
        "three distinct", "a triple of"),
    4: ("four", "4", "exactly four", "a group of four", "four separate", "a set of four",
        "four distinct", "a quad of"),
    5: ("five", "5", "exactly five", "a group of five", "five separate", "a set of five",
        "five distinct", "a quintet of"),
}
_SIZE_WORDS: dict[str, tuple[str, ...]] = {
    "tiny": ("tiny", "very small", "minuscule", "pinpoint", "really tiny", "microscopic",
             "very little", "teeny"),
    "small": ("small", "little", "modest", "smallish", "compact", "limited",
              "smaller-than-average", "narrow"),
    "medium": ("medium-sized", "mid-sized", "moderate-sized", "average-sized", "medium",
               "middling", "medium-scale",
               "intermediate"),
    "large": ("large", "big", "sizeable", "substantial", "broad", "fairly big", "extensive",
              "larger-than-average"),
    "huge": ("huge", "very large", "enormous", "vast", "massive", "gigantic", "immense",
             "sprawling"),
}
_CONF_WORDS: dict[str, tuple[str, ...]] = {
    "low": ("I am not very confident about this.", "Treat this as a rough guess.",
            "Confidence is low.", "This intel is unreliable.", "I could easily be wrong.",
            "Take this with a grain of salt.", "I have serious doubts about this.",
            "My confidence here is low.", "This is only a hunch.", "Do not rely on this too much.",
            "The information is shaky.", "I am quite unsure.", "It is a long shot.",
            "The source is not trustworthy.", "Honestly, I am doubtful."),
    "moderate": ("I am moderately confident.", "I am fairly sure of this.",
                 "Confidence is moderate.", "This is probably right.",
                 "The intel is reasonably reliable.", "I am somewhat confident.",
                 "It is a decent lead, not a certainty.",
                 "My confidence is medium.", "This is a fair bet.", "I am reasonably sure.",
                 "The lead is plausible.", "I would say it is more likely than not.",
                 "Confidence is middling.", "The report is partly reliable.",
                 "I am neither sure nor unsure."),
    "high": ("I am highly confident.", "I am certain of this.", "Confidence is high.",
             "This intel is solid.", "You can trust this completely.",
             "I am absolutely sure.", "There is no doubt about it.",
             "My confidence is very high.", "This is confirmed.", "I am completely sure.",
             "The information is reliable.", "I would bet everything on it.",
             "We know this for a fact.", "The report is verified.",
             "I have total confidence in this."),
}
VERBS: tuple[str, ...] = ("search", "explore", "scout", "sweep", "comb", "check", "inspect",
                          "survey", "scour", "patrol")
#: Target nouns (singular, plural).
NOUNS: tuple[tuple[str, str], ...] = (("target", "targets"), ("object", "objects"),
                                      ("item", "items"), ("beacon", "beacons"),
                                      ("marker", "markers"), ("box", "boxes"),
                                      ("crate", "crates"), ("token", "tokens"))
#: Percent phrasings ({p}: percent of the map; {c}: cells of 100).
PERCENTS: tuple[str, ...] = ("about {p}% of the map", "roughly {p} percent of the area",
                             "around {p}% of the environment", "close to {p} per cent of the "
                             "field", "{c} of the 100 grid cells", "approximately {p}% of the "
                             "arena", "some {p}% of the whole map")

# -- position phrasings --------------------------------------------------------------------
# Direction words of each side (index 0 top/north, 1 bottom/south, 2 left/west, 3 right/east).
_GRID_SIDE = ("top", "bottom", "left", "right")
_COMPASS = ("north", "south", "west", "east")
_ADJ = ("northern", "southern", "western", "eastern")
_UL = ("upper", "lower", "left", "right")
_REL = ("above the middle", "below the middle", "left of centre", "right of centre")

#: Position forms -> phrasing patterns. Slots: {v*}/{h*} the vertical/horizontal side in grid
#: words, compass, adjectives, upper/lower; {e*} the edge's side, {s*} the other axis's side.
POSITIONS: dict[str, tuple[str, ...]] = {
    "corner": ("in the {vg}-{hg} corner", "in the {vc}-{hc} corner", "in the far {vc}-{hc}",
               "tucked into the {vg}-{hg} corner", "right in the {vu}-{hu} corner of the map",
               "where the {vg} and {hg} edges meet", "in the extreme {vc}-{hc} corner"),
    "quadrant": ("in the {vc}-{hc}", "in the {vu}-{hu} quadrant", "in the {vg}-{hg} area, away "
                 "from the walls", "in the {vc}-{hc} part of the map, short of the corner",
                 "{vc}-{hc} of the centre", "in the {vc}-{hc} quadrant, not at the edges",
                 "inside the {vu}-{hu} quarter, off the walls"),
    "edge": ("along the middle of the {eg} edge", "at the centre of the {ea} edge",
             "on the {ea} boundary, halfway along", "against the {eg} wall, midway along",
             "at the midpoint of the {ea} border", "in the {ec}, right by the wall, centred",
             "hugging the {eg} edge at its middle"),
    "inner": ("just {ec} of the centre", "slightly {er} of the map", "in the {ec}-central part",
              "a little off-centre towards the {ec}", "near the middle, nudged {ec}",
              "a step {ec} of the map's centre", "close to the centre, on its {ea} side"),
    "centre": ("in the centre of the map", "in the middle of the map", "at the heart of the map",
               "right in the middle", "around the central area", "dead centre",
               "in the very middle of the environment"),
    "edge_side": ("along the {eg} edge, {sr}", "near the {ea} edge, towards the {sc}",
                  "by the {ea} wall, on its {sc} half", "hugging the {ea} edge, {sc} of its "
                  "midpoint", "on the {eg} border, off to the {sc}",
                  "against the {eg} wall, {sr}", "at the {ea} boundary, leaning {sc}"),
    "axes": ("{vp} and {hp}", "{hp}, {vp}", "{vp}, {hp}", "at a spot {vp} and {hp}"),
}
#: Two-axis phrases of each bin (0-4) of the vertical and horizontal axes ("axes" form).
_AXIS_PHRASES: dict[str, tuple[tuple[str, ...], ...]] = {
    "v": (("at the very top", "right at the top edge", "flush with the northern edge"),
          ("in the upper part", "towards the top", "in the northern band"),
          ("halfway down", "at mid-height", "level with the centre"),
          ("in the lower part", "towards the bottom", "in the southern band"),
          ("at the very bottom", "right at the bottom edge", "flush with the southern edge")),
    "h": (("at the far left", "right against the left edge", "at the western extreme"),
          ("left of centre", "towards the left", "in the western band"),
          ("halfway across", "at mid-width", "centred left to right"),
          ("right of centre", "towards the right", "in the eastern band"),
          ("at the far right", "right against the right edge", "at the eastern extreme")),
}


def position_form(v: int, h: int) -> str:
    """The form of a position (v, h) bins (0-4): corner, quadrant, edge, inner, centre or
    edge_side (the axes form applies everywhere)."""
    ext = {0, 4}
    mid = {1, 3}
    if v in ext and h in ext:
        return "corner"
    if v in mid and h in mid:
        return "quadrant"
    if v == 2 and h == 2:
        return "centre"
    if (v == 2 and h in ext) or (h == 2 and v in ext):
        return "edge"
    if (v == 2 and h in mid) or (h == 2 and v in mid):
        return "inner"
    return "edge_side"


def _side(axis: str, b: int) -> int | None:
    """Side index of a bin: vertical 0-1 -> top, 3-4 -> bottom; horizontal -> left/right."""
    if b == 2:
        return None
    return (0 if b < 2 else 1) if axis == "v" else (2 if b < 2 else 3)


def position_slots(v: int, h: int) -> dict[str, str]:
    """The direction words a position's patterns use."""
    sv, sh = _side("v", v), _side("h", h)
    out: dict[str, str] = {}
    if sv is not None:
        out.update(vg=_GRID_SIDE[sv], vc=_COMPASS[sv], vu=_UL[sv])
    if sh is not None:
        out.update(hg=_GRID_SIDE[sh], hc=_COMPASS[sh], hu=_UL[sh])
    form = position_form(v, h)
    if form in ("edge", "inner"):
        e = sv if sv is not None else sh
        assert e is not None
        out.update(eg=_GRID_SIDE[e], ec=_COMPASS[e], ea=_ADJ[e], er=_REL[e])
    if form == "edge_side":
        e, s = (sv, sh) if v in (0, 4) else (sh, sv)
        assert e is not None and s is not None
        out.update(eg=_GRID_SIDE[e], ea=_ADJ[e], sc=_COMPASS[s], sr=_REL[s])
    return out


def _lists() -> dict[str, tuple[str, ...]]:
    lists: dict[str, tuple[str, ...]] = {"template": TEMPLATES, "verb": VERBS,
                                         "noun": tuple(s for s, _ in NOUNS), "percent": PERCENTS}
    lists.update({f"colour:{c}": w for c, w in _COLOUR_WORDS.items()})
    lists.update({f"count:{n}": w for n, w in _COUNT_WORDS.items()})
    lists.update({f"size:{s}": w for s, w in _SIZE_WORDS.items()})
    lists.update({f"confidence:{q}": w for q, w in _CONF_WORDS.items()})
    lists.update({f"position:{f}": p for f, p in POSITIONS.items()})
    for axis, bins in _AXIS_PHRASES.items():
        lists.update({f"axis:{axis}{b}": p for b, p in enumerate(bins)})
    return lists


#: Every template and lexicon list by name (what :func:`make_split` cuts).
LEXICON: dict[str, tuple[str, ...]] = _lists()


#: the explore lists' cut is the sentence engine's :class:`~clare.distill.sentences.Split`
ExploreSplit = Split


def make_split(seed: int = 0, heldout: float = 0.3) -> ExploreSplit:
    """Cut every list of :data:`LEXICON` (:func:`clare.distill.sentences.cut_lists`, salted
    apart from the task sentences' cut): about ``heldout`` of each held out, at least one entry
    each side, the first entry always in training."""
    short = [name for name, items in LEXICON.items() if len(items) < 2]
    if short:
        raise DistillError(f"lexicon list {short[0]!r} needs two entries to be split")
    return cut_lists(LEXICON, seed, heldout, salt="explore-split")


@dataclass(frozen=True)
class ExploreSentence:
    """One sentence-label pair: the engine's record fields plus the label and the lexicon
    entries used (``"list=entry"``)."""

    text: str
    task: str
    state: str
    split: str
    generator: str
    seed: int
    template: str
    label: dict
    lexicon: tuple[str, ...]

    def to_json(self) -> str:
        return json.dumps(asdict(self), ensure_ascii=False)

    @property
    def explore_label(self) -> ExploreLabel:
        return ExploreLabel.from_dict(self.label)


def _cap(s: str) -> str:
    return s[:1].upper() + s[1:]


def describe(label: ExploreLabel, rng: random.Random,
             lex: dict[str, tuple[str, ...]]) -> tuple[str, str, tuple[str, ...]]:
    """One sentence for ``label`` from the lists ``lex`` (one part of an
    :class:`ExploreSplit`): (text, template id, lexicon entries used)."""
    used: list[str] = []

    def pick(name: str) -> str:
        x = rng.choice(lex[name])
        used.append(f"{name}={x}")
        return x

    template = pick("template")
    v, h = label.position
    form = position_form(v, h) if rng.random() < 0.7 else "axes"
    pattern = pick(f"position:{form}")
    if form == "axes":
        pos = pattern.format(vp=pick(f"axis:v{v}"), hp=pick(f"axis:h{h}"))
    else:
        pos = pattern.format(**position_slots(v, h))
    noun = pick("noun")
    plural = dict(NOUNS)[noun]
    fills = {"verb": pick("verb"), "pos": pos, "count": pick(f"count:{label.count}"),
             "colour": pick(f"colour:{label.colour}"),
             "noun": noun if label.count == 1 else plural,
             "word": pick(f"size:{label.size}"),
             "pct": pick("percent").format(p=label.percent, c=label.cells),
             "conf": pick(f"confidence:{label.confidence}")}
    text = template.format(**fills)
    if label.count == 1:
        for a, b in (("; they are", "; it is"), (", they are", ", it is"),
                     (" are hidden", " is hidden"), (" are ", " is "), (" lie ", " lies ")):
            text = text.replace(a, b)
    text = re.sub(r"\b([Aa]) (?=[aeiou])", r"\1n ", text)
    text = re.sub(r"\s+", " ", text).strip()
    text = re.sub(r"(^|[.!?] )([a-z])", lambda m: m.group(1) + m.group(2).upper(), text)
    return text, f"t{TEMPLATES.index(template)}/{form}", tuple(used)


def generate(n: int, split: str = "train", seed: int = 0, cut: ExploreSplit | None = None,
             max_tries: int = 20) -> list[ExploreSentence]:
    """``n`` sentence-label pairs of ``split`` (fresh labels each, from a seed stream of their
    own per split), deterministic in (n, split, seed, cut)."""
    if n < 0:
        raise DistillError("the number of sentences cannot be negative")
    cut = cut or make_split(seed)
    lex = cut.part(split)
    rng = random.Random(_h("explore-generate", seed, cut.seed, split))
    seen = Dedupe()
    out: list[ExploreSentence] = []
    tries = 0
    while len(out) < n and tries < max_tries * max(n, 1):
        tries += 1
        lab = sample_label(rng)
        text, template, used = describe(lab, rng, lex)
        if seen.add(text):
            out.append(ExploreSentence(text, TASK, lab.key, split, GENERATOR, seed, template,
                                       lab.to_dict(), used))
    return out


def generate_dataset(n: int, n_heldout: int, seed: int = 0,
                     heldout: float = 0.3) -> list[ExploreSentence]:
    """``n`` training and ``n_heldout`` held-out pairs (module docstring)."""
    cut = make_split(seed, heldout)
    return generate(n, "train", seed, cut) + generate(n_heldout, "heldout", seed, cut)


def write_jsonl(records: Iterable[ExploreSentence], path: str | Path) -> int:
    """The engine's :func:`~clare.distill.sentences.dump_jsonl` (atomic); the count."""
    return dump_jsonl(records, path)  # type: ignore[arg-type]


def load_jsonl(path: str | Path) -> list[ExploreSentence]:
    """Read exploration pairs (DistillError with file:line on a bad record)."""
    p = Path(path)
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except OSError as err:
        raise DistillError(f"{p}: cannot read sentence file: {err.strerror or err}") from None
    out = []
    for i, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            d = json.loads(line)
            if not isinstance(d, dict):
                raise TypeError("not a JSON object")
            lab = ExploreLabel.from_dict(d["label"])
            out.append(ExploreSentence(str(d["text"]), str(d.get("task", TASK)),
                                       str(d.get("state", lab.key)),
                                       str(d.get("split", "heldout")),
                                       str(d.get("generator", "hand")), int(d.get("seed", 0)),
                                       str(d.get("template", "")), lab.to_dict(),
                                       tuple(d.get("lexicon", ()))))
        except DistillError as err:
            raise DistillError(f"{p}:{i}:1: {err.message}", hint=err.hint) from None
        except (ValueError, KeyError, TypeError) as err:
            raise DistillError(f"{p}:{i}:1: not an exploration record: {err}",
                               hint='one JSON object a line with "text" and "label" '
                                    '(written by clare sentences --explore)') from None
    if not out:
        raise DistillError(f"{p}: no exploration records")
    return out


__all__ = ["COLOURS", "CONFIDENCES", "COUNTS", "SIZE_LABELS", "ExploreSentence", "ExploreSplit",
           "describe", "generate", "generate_dataset", "load_jsonl", "make_split",
           "position_form", "write_jsonl"]
