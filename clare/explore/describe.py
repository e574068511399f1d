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
from dataclasses import asdict, dataclass, replace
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
    "{verb} {pos}, {count} {colour} {noun}, {word} area, {pct}, {conf_short}.",
    "We need {count} {colour} {noun} found. Try {pos}, a {word} region ({pct}). {conf}",
    "{count} {colour} {noun}, {pos}. {word} area, {pct}. {conf}",
    "Can you {verb} {pos}? There should be {count} {colour} {noun} in a {word} area of {pct}. "
    "{conf}",
    "Reports say {pos} holds {count} {colour} {noun}; the zone is {word} ({pct}), and "
    "{conf_short}.",
    "Make your way {pos} and look for {count} {colour} {noun} over a {word} area, {pct}. {conf}",
    "Target: {colour} {noun}, {count} of them. Where: {pos}, {word}, {pct}. {conf}",
    "Expect {count} {colour} {noun} {pos}, {conf_short}; it is a {word} area, {pct}.",
    "{verb} the area {pos} ({word}, {pct}) for {count} {colour} {noun}. {conf}",
    "Last seen {pos}: {count} {colour} {noun}, in a {word} stretch of {pct}. {conf}",
    "Start {pos}. {count} {colour} {noun} are in a {word} zone there, {pct}; {conf_short}.",
    "Objective is {count} {colour} {noun} {pos}, {word} region, {pct}. {conf}",
)

_COLOUR_WORDS: dict[str, tuple[str, ...]] = {
    "red": ("red", "crimson", "scarlet", "ruby-red", "bright red", "cherry-red", "reddish",
            "brick-red", "blood-red", "rose-red", "tomato-red", "fire-engine red", "cherry",
            "vermilion", "maroon", "carmine", "red-coloured", "wine-red"),
    "blue": ("blue", "navy", "azure", "sky-blue", "cobalt", "deep blue", "bluish", "royal blue",
             "ocean-blue", "steel-blue", "indigo", "baby blue", "navy-blue",
             "cornflower-blue", "blue-coloured", "light blue", "dark blue"),
    "green": ("green", "emerald", "lime-green", "olive-green", "jade", "bright green",
              "greenish", "forest-green", "grass-green", "mint-green", "leaf-green", "sea-green",
              "olive", "green-coloured", "dark green", "light green", "moss-green"),
    "yellow": ("yellow", "golden", "lemon-yellow", "canary-yellow", "mustard", "bright yellow",
               "yellowish", "sunflower-yellow", "butter-yellow", "amber", "gold",
               "banana-yellow", "lemon", "yellow-coloured", "pale yellow",
               "dark yellow", "saffron"),
    "purple": ("purple", "violet", "lilac", "plum", "lavender", "deep purple", "purplish", "mauve",
               "amethyst", "grape-coloured", "magenta", "orchid", "purple-coloured",
               "dark purple", "light purple", "aubergine", "heather", "mulberry"),
}
_COUNT_WORDS: dict[int, tuple[str, ...]] = {
    1: ("one", "1", "a single", "exactly one", "a lone", "just one", "only one", "one single",
        "a solitary", "1 single", "one lone", "precisely one"),
    2: ("two", "2", "a pair of", "exactly two", "a couple of", "two separate", "a duo of",
        "two distinct", "twin", "2 separate", "both of the two", "precisely two"),
    3: ("three", "3", "a trio of", "exactly three", "three separate", "a set of three",
        "three distinct", "a triple of", "3 separate", "precisely three", "a group of three",
        "three individual"),
    4: ("four", "4", "exactly four", "a group of four", "four separate", "a set of four",
        "four distinct", "a quad of", "4 separate", "precisely four", "a foursome of",
        "four individual"),
    5: ("five", "5", "exactly five", "a group of five", "five separate", "a set of five",
        "five distinct", "a quintet of", "5 separate", "precisely five", "a handful of five",
        "five individual"),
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
            "The source is not trustworthy.", "Honestly, I am doubtful.", "It is unconfirmed.",
            "The report is weak.", "Chances are slim.", "I doubt it, but check anyway.",
            "This could well be wrong.", "Not very likely, but possible.",
            "I have little faith in this.", "The lead is thin.", "I am guessing here."),
    "moderate": ("I am moderately confident.", "I am fairly sure of this.",
                 "Confidence is moderate.", "This is probably right.",
                 "The intel is reasonably reliable.", "I am somewhat confident.",
                 "It is a decent lead, not a certainty.", "My confidence is medium.",
                 "This is a fair bet.", "I am reasonably sure.", "The lead is plausible.",
                 "I would say it is more likely than not.", "Confidence is middling.",
                 "The report is partly reliable.", "I am neither sure nor unsure.",
                 "It is likely, not certain.", "Probably, but verify it.", "The odds are decent.",
                 "It is a reasonable guess.", "I am pretty sure, not certain.",
                 "There is a good chance.", "Somewhat reliable intel.",
                 "The report is probably accurate.", "I am quite sure, not fully.",
                 "Likely true, with some doubt."),
    "high": ("I am highly confident.", "I am certain of this.", "Confidence is high.",
             "This intel is solid.", "You can trust this completely.", "I am absolutely sure.",
             "There is no doubt about it.", "My confidence is very high.", "This is confirmed.",
             "I am completely sure.", "The information is reliable.",
             "I would bet everything on it.", "We know this for a fact.", "The report is verified.",
             "I have total confidence in this.", "This is certain.", "This is guaranteed.",
             "The sighting is confirmed.", "There is no question about it.", "Completely certain.",
             "I am entirely confident."),
}
#: Confidence as a clause inside a sentence ({conf_short}).
_CONF_SHORT: dict[str, tuple[str, ...]] = {
    "low": ("I am not confident", "this is only a rough idea", "I doubt it",
            "the source is shaky", "it is unreliable", "it may be a false alarm",
            "take it with caution", "not very reliable", "I have my doubts",
            "it is a long shot"),
    "moderate": ("I am fairly sure", "confidence is moderate", "it is probably right",
                 "I am reasonably confident", "the intel is decent",
                 "more likely than not", "a fair bet", "somewhat confident",
                 "I am moderately sure", "the odds are decent"),
    "high": ("I am completely certain", "confidence is high", "it is verified",
             "there is no doubt about it", "I am absolutely sure", "the intel is solid",
             "we know it for a fact", "it is guaranteed", "I am fully confident",
             "the sighting is confirmed"),
}
#: Addresses put before a sentence ("Recon team, ...").
ROLES: tuple[str, ...] = ("Team", "Robots", "Search team", "Scouts", "Listen up", "Crew",
                          "Search party", "Rover two", "Squad", "Field team", "Charlie unit",
                          "Attention all robots", "Delta group", "Rover one", "Patrol",
                          "Hey robots", "Fleet", "Swarm", "Ground team", "Units two and three")
#: Unrelated clauses appended after a sentence.
CLAUSES: tuple[str, ...] = ("Move carefully.", "Time is short.", "Do not collide with each other.",
                            "Mind the walls.", "Keep the formation loose.",
                            "Send updates every minute.", "Over.", "Thanks.",
                            "Go as quickly as you can.", "Stay clear of the doorway.",
                            "Check your sensors first.", "Good luck.", "Out.",
                            "Log everything you see.", "Keep your speed down.",
                            "Ignore the grey furniture.", "Conserve power where you can.",
                            "Stay out of each other's way.", "Then wait for orders.",
                            "Let me know what you find.")

VERBS: tuple[str, ...] = ("search", "explore", "scout", "sweep", "comb", "check", "inspect",
                          "survey", "scour", "patrol", "scan", "examine", "look over",
                          "go through", "canvass", "investigate")
#: Target nouns (singular, plural).
NOUNS: tuple[tuple[str, str], ...] = (("target", "targets"), ("object", "objects"),
                                      ("item", "items"), ("beacon", "beacons"),
                                      ("marker", "markers"), ("box", "boxes"),
                                      ("crate", "crates"), ("token", "tokens"),
                                      ("package", "packages"), ("cube", "cubes"),
                                      ("block", "blocks"), ("thing", "things"),
                                      ("canister", "canisters"), ("sample", "samples"))
#: Percent phrasings ({p}: percent of the map; {c}: cells of 100).
PERCENTS: tuple[str, ...] = ("about {p}% of the map", "roughly {p} percent of the area",
                             "around {p}% of the environment", "close to {p} per cent of the "
                             "field", "{c} of the 100 grid cells", "approximately {p}% of the "
                             "arena", "some {p}% of the whole map", "{p}% of the map",
                             "about {c} cells", "{p} percent of the space", "nearly {p}% of "
                             "the room", "{c} cells out of 100", "around {p} per cent of the "
                             "grid", "roughly {c} grid squares", "{p}% of the total area")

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
               "where the {vg} and {hg} edges meet", "in the extreme {vc}-{hc} corner",
               "in the {vg} {hg}-hand corner", "at the {vc}-{hc} corner of the map",
               "in the {vu}-{hu} corner", "in the {vc}{hc} corner", "deep in the {vc}-{hc} corner",
               "in the {vg} {hg} corner, against both walls"),
    "quadrant": ("in the {vc}-{hc}", "in the {vu}-{hu} quadrant", "in the {vg}-{hg} area, away "
                 "from the walls", "in the {vc}-{hc} part of the map, short of the corner",
                 "{vc}-{hc} of the centre", "in the {vc}-{hc} quadrant, not at the edges",
                 "inside the {vu}-{hu} quarter, off the walls", "in the {vu} {hu} quadrant",
                 "somewhere {vc}-{hc}, between the centre and the corner",
                 "in the {vc}{hc} quarter", "in the {vg}-{hg} quadrant, inset from the walls",
                 "in the {vu}-{hu} part of the map, not near the walls"),
    "edge": ("along the middle of the {eg} edge", "at the centre of the {ea} edge",
             "on the {ea} boundary, halfway along", "against the {eg} wall, midway along",
             "at the midpoint of the {ea} border", "in the {ec}, right by the wall, centred",
             "hugging the {eg} edge at its middle", "in the middle of the {eg} edge",
             "on the {ec} side, centred", "at the {ea} wall's midpoint",
             "halfway along the {eg} side", "centred on the {ea} edge"),
    "inner": ("just {ec} of the centre", "slightly {er} of the map", "in the {ec}-central part",
              "a little off-centre towards the {ec}", "near the middle, nudged {ec}",
              "a step {ec} of the map's centre", "close to the centre, on its {ea} side",
              "a bit {ec} of the middle", "slightly off the centre to the {ec}", "just {er}",
              "near the centre, a little {ec}", "somewhat {ec} of the centre"),
    "centre": ("in the centre of the map", "in the middle of the map", "at the heart of the map",
               "right in the middle", "around the central area", "dead centre",
               "in the very middle of the environment", "in the centre",
               "at the centre of the environment", "in the central part of the map",
               "smack in the middle", "around the middle of the area", "at the map's centre"),
    "edge_side": ("along the {eg} edge, {sr}", "near the {ea} edge, towards the {sc}",
                  "by the {ea} wall, on its {sc} half", "hugging the {ea} edge, {sc} of its "
                  "midpoint", "on the {eg} border, off to the {sc}",
                  "against the {eg} wall, {sr}", "at the {ea} boundary, leaning {sc}",
                  "on the {eg} edge, towards the {sc}", "along the {ea} wall, {sc} side",
                  "by the {eg} side, nearer the {sc}", "at the {eg} edge, {sc} of centre",
                  "close to the {ea} border, {sr}"),
    "axes": ("{vp} and {hp}", "{hp}, {vp}", "{vp}, {hp}", "at a spot {vp} and {hp}",
             "somewhere {vp} and {hp}", "{hp} and {vp}", "in a place {hp}, {vp}"),
}
#: Two-axis phrases of each bin (0-4) of the vertical and horizontal axes ("axes" form).
_AXIS_PHRASES: dict[str, tuple[tuple[str, ...], ...]] = {
    "v": (("at the very top", "right at the top edge", "flush with the northern edge",
           "along the top row", "at the northern edge"),
          ("in the upper part", "towards the top", "in the northern band",
           "in the top half, off the edge", "a little below the top"),
          ("halfway down", "at mid-height", "level with the centre", "at middle height",
           "vertically centred"),
          ("in the lower part", "towards the bottom", "in the southern band",
           "in the bottom half, off the edge", "a little above the bottom"),
          ("at the very bottom", "right at the bottom edge", "flush with the southern edge",
           "along the bottom row", "at the southern edge")),
    "h": (("at the far left", "right against the left edge", "at the western extreme",
           "along the left column", "at the western edge"),
          ("left of centre", "towards the left", "in the western band",
           "in the left half, off the wall", "a little right of the left wall"),
          ("halfway across", "at mid-width", "centred left to right", "horizontally centred",
           "midway across"),
          ("right of centre", "towards the right", "in the eastern band",
           "in the right half, off the wall", "a little left of the right wall"),
          ("at the far right", "right against the right edge", "at the eastern extreme",
           "along the right column", "at the eastern edge")),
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
    lists.update({f"confshort:{q}": w for q, w in _CONF_SHORT.items()})
    lists.update(role=ROLES, clause=CLAUSES)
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


def validation_split(cut: ExploreSplit, fraction: float = 0.3) -> ExploreSplit:
    """Cut the *training* part of ``cut`` again (salted apart): its ``train`` part is what a
    model trains on, its ``heldout`` part the validation lexicon, held out from that training
    part by template and lexicon like the test split, and sharing nothing with the test split
    (whose lists ``cut.heldout`` stay as they are). Settings are chosen on it, never on the test
    split."""
    return cut_lists(cut.train, cut.seed, fraction, salt="explore-validation")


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
    if "{conf_short}" in template:
        fills["conf_short"] = pick(f"confshort:{label.confidence}")
    # the confidence phrasings go in after the singular rewrite (it is not theirs to change)
    conf = {"conf": fills["conf"], "conf_short": fills.get("conf_short", "")}
    text = template.format(**{**fills, "conf": "\x01", "conf_short": "\x02"})
    if label.count == 1:
        for a, b in (("; they are", "; it is"), (", they are", ", it is"),
                     (" are hidden", " is hidden"), (" are ", " is "), (" lie ", " lies ")):
            text = text.replace(a, b)
        text = re.sub(r"\b([Yy]ou) is\b", r"\1 are", text)
    text = text.replace("\x01", conf["conf"]).replace("\x02", conf["conf_short"])
    role = pick("role") if rng.random() < 0.5 else ""
    clause = pick("clause") if rng.random() < 0.4 else ""
    if role:
        keep = re.match(r"I\b", text) is not None
        text = f"{role}, {text if keep else text[:1].lower() + text[1:]}"
    if clause:
        text = f"{text} {clause}"
    text = re.sub(r"\b([Aa]) (?=[aeiou])", r"\1n ", text)
    text = re.sub(r"\s+", " ", text).strip()
    text = re.sub(r"(^|[.!?] )([a-z])", lambda m: m.group(1) + m.group(2).upper(), text)
    return text, f"t{TEMPLATES.index(template)}/{form}", tuple(used)


def generate(n: int, split: str = "train", seed: int = 0, cut: ExploreSplit | None = None,
             max_tries: int = 20, name: str | None = None) -> list[ExploreSentence]:
    """``n`` sentence-label pairs from the ``split`` part of ``cut`` (fresh labels each, from a
    seed stream of their own per split), deterministic in (n, split, seed, cut, name).
    ``name``: the records' ``split`` field (default ``split``; ``"val"`` for the validation
    part of a :func:`validation_split`, whose labels then come from a stream of their own)."""
    if n < 0:
        raise DistillError("the number of sentences cannot be negative")
    cut = cut or make_split(seed)
    lex = cut.part(split)
    name = name or split
    rng = random.Random(_h("explore-generate", seed, cut.seed, split) if name == split
                        else _h("explore-generate", seed, cut.seed, split, name))
    seen = Dedupe()
    out: list[ExploreSentence] = []
    tries = 0
    while len(out) < n and tries < max_tries * max(n, 1):
        tries += 1
        lab = sample_label(rng)
        text, template, used = describe(lab, rng, lex)
        if seen.add(text):
            out.append(ExploreSentence(text, TASK, lab.key, name, GENERATOR, seed, template,
                                       lab.to_dict(), used))
    return out


def rephrase(records: Iterable[ExploreSentence], split: str = "heldout", seed: int = 0,
             cut: ExploreSplit | None = None) -> list[ExploreSentence]:
    """The same labels described again from the ``split`` part of ``cut`` (deterministic in
    the records, split, seed and cut): a paired probe of unseen phrasing, where only the words
    change and every label (so every episode it sets up) stays as it was."""
    cut = cut or make_split(seed)
    lex = cut.part(split)
    rng = random.Random(_h("explore-rephrase", seed, cut.seed, split))
    out = []
    for r in records:
        text, template, used = describe(r.explore_label, rng, lex)
        out.append(replace(r, text=text, split=split, template=template, lexicon=used))
    return out


def generate_dataset(n: int, n_heldout: int, seed: int = 0, heldout: float = 0.3,
                     n_val: int = 0, val: float = 0.3) -> list[ExploreSentence]:
    """``n`` training and ``n_heldout`` held-out (test) pairs (module docstring); with ``n_val``
    also that many ``"val"`` pairs from a :func:`validation_split` of the training lists, the
    training pairs then drawn from its training part only."""
    cut = make_split(seed, heldout)
    test = generate(n_heldout, "heldout", seed, cut)
    if not n_val:
        return generate(n, "train", seed, cut) + test
    vcut = validation_split(cut, val)
    return (generate(n, "train", seed, vcut) + generate(n_val, "heldout", seed, vcut, name="val")
            + test)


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
           "position_form", "rephrase", "validation_split", "write_jsonl"]
