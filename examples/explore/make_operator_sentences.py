"""Write examples/explore/operator_sentences.jsonl from a hand-labelled table (written before
any D_phi training of issue 13): each ROI a rectangle rows r0-r1, columns c0-c1 (row 0 north)."""
import json
import sys

from clare.explore.labels import ExploreLabel

# (sentence, (r0, r1, c0, c1), colour, count, confidence)
HAND = [
    ("Recon team, sweep the upper-left corner, two crimson targets, I'm fairly sure.",
     (0, 2, 0, 2), "red", 2, "moderate"),
    ("Alpha squad, head to the bottom right corner. We're looking for three navy crates. "
     "High confidence.", (7, 9, 7, 9), "blue", 3, "high"),
    ("All units: a single emerald beacon, somewhere right in the middle of the map, small area. "
     "Not sure about this one.", (4, 5, 4, 6), "green", 1, "low"),
    ("Drone two, check the north-east corner, about 9% of the map. Four golden markers. "
     "Confirmed.", (0, 2, 7, 9), "yellow", 4, "high"),
    ("Scout the middle of the west wall, there should be one violet box there. Just a guess.",
     (4, 5, 0, 1), "purple", 1, "low"),
    ("Bravo, 5 scarlet items along the top edge, over towards the left. I'm reasonably sure.",
     (0, 1, 1, 3), "red", 5, "moderate"),
    ("Robots, the south-west quadrant, a large region, holds two lime objects. We're certain.",
     (5, 8, 1, 4), "green", 2, "high"),
    ("Search the bottom-left corner for 3 yellow tokens, tiny spot, maybe 4 percent. "
     "I really don't know.", (8, 9, 0, 1), "yellow", 3, "low"),
    ("Team, there are a pair of lilac crates just north of the centre. Moderately confident. "
     "Watch your battery.", (2, 3, 4, 5), "purple", 2, "moderate"),
    ("Unit one, go east, halfway down the right edge, and find four sapphire markers. "
     "Positive ID on this.", (4, 5, 8, 9), "blue", 4, "high"),
    ("Five red targets in the upper right quadrant, a medium-sized patch. Low confidence, "
     "double-check everything.", (1, 3, 5, 7), "red", 5, "low"),
    ("Everyone, check the bottom edge in the middle: one canary-yellow item. I'd say it's "
     "likely.", (8, 9, 4, 5), "yellow", 1, "moderate"),
    ("Sweep the north-west quadrant, roughly a sixth of the map, three forest-green beacons. "
     "Definitely there.", (1, 4, 1, 4), "green", 3, "high"),
    ("Look in the far top-right corner for a lone cobalt box. This is a rough guess. Stay clear "
     "of the charging dock.", (0, 1, 8, 9), "blue", 1, "low"),
    ("Operator to all robots: two amethyst tokens, south of centre, small zone. I'm fairly "
     "confident.", (6, 7, 4, 6), "purple", 2, "moderate"),
    ("Scan the east side, a bit above the middle, for three ruby markers. I'm sure of it.",
     (2, 4, 8, 9), "red", 3, "high"),
    ("Drones, there's a huge area covering the whole lower-right region, 20% of the map; four "
     "jade objects. Unverified.", (5, 8, 5, 9), "green", 4, "low"),
    ("Go to the top middle of the map, near the north wall. One mustard crate. Probably there.",
     (0, 1, 4, 5), "yellow", 1, "moderate"),
    ("Patrol the south-east, just short of the corner, for five indigo beacons. No doubt.",
     (5, 7, 5, 7), "blue", 5, "high"),
    ("Recon, check the west side towards the bottom: a couple of mauve items. Could be wrong.",
     (6, 8, 0, 1), "purple", 2, "low"),
    ("Three crimson objects dead centre, a medium area of about 12 percent. Moderate "
     "confidence.", (4, 6, 3, 6), "red", 3, "moderate"),
    ("Search the upper-left quadrant away from the walls for four emerald markers. Verified by "
     "two sources.", (2, 3, 2, 3), "green", 4, "high"),
    ("Team, the very bottom row on the right-hand side, two amber tokens. Honestly no idea.",
     (9, 9, 6, 8), "yellow", 2, "low"),
    ("Head north, top edge, right of the middle, and look for one navy crate. Fairly likely. "
     "Then return to base.", (0, 1, 6, 7), "blue", 1, "moderate"),
    ("Five plum boxes in the south-west corner, a small patch. Absolutely certain.",
     (7, 9, 0, 1), "purple", 5, "high"),
    ("Check just left of the centre for three scarlet beacons, tiny region. Weak intel.",
     (4, 5, 3, 3), "red", 3, "low"),
    ("Squad B, the north-east quadrant, medium sized, about 9 percent: two jade objects. "
     "I think so, yes.", (2, 4, 6, 8), "green", 2, "moderate"),
    ("All robots: four lemon-yellow items along the left edge near the top. Solid intel.",
     (0, 2, 0, 1), "yellow", 4, "high"),
    ("Sweep the eastern half's lower part, a large area, for one sky-blue marker. It's only a "
     "hunch. Keep radio silence.", (5, 8, 6, 9), "blue", 1, "low"),
    ("Recon, go to the centre-right, slightly east of the middle: 3 violet crates. "
     "Likely correct.", (4, 5, 6, 7), "purple", 3, "moderate"),
    ("Bottom-left quadrant, short of the corner, five cherry-red tokens. 100% sure.",
     (6, 7, 2, 3), "red", 5, "high"),
    ("Scout the top-left area, huge zone of nearly a fifth of the map, two olive-green beacons. "
     "Don't count on it.", (0, 3, 0, 4), "green", 2, "low"),
    ("A single gold item is along the southern wall, left of centre. Fairly confident.",
     (8, 9, 2, 3), "yellow", 1, "moderate"),
    ("Team, the north-west corner, exactly 4 cells, four royal blue objects. We have eyes on "
     "them.", (0, 1, 0, 1), "blue", 4, "high"),
    ("There may be two lavender markers in the middle of the east side. Low confidence. "
     "Mind the obstacles.", (4, 5, 7, 9), "purple", 2, "low"),
    ("Look slightly south of the map's centre for 5 tomato-red items, a small area. "
     "Moderately sure.", (5, 6, 4, 6), "red", 5, "moderate"),
    ("Explore the lower-right quadrant, away from the edges, one emerald crate. I'm positive.",
     (6, 7, 6, 7), "green", 1, "high"),
    ("Unit three: the top edge, far right, three golden tokens, tiny area. Might be nothing.",
     (0, 0, 7, 9), "yellow", 3, "low"),
    ("Check the south side of the map, centred, a big region, four navy beacons. Probably "
     "right. Report when finished.", (6, 9, 3, 6), "blue", 4, "moderate"),
    ("Two violet objects in the upper-right corner, very small patch. Completely sure.",
     (0, 1, 8, 9), "purple", 2, "high"),
]


def main(out: str) -> None:
    lines = []
    for text, (r0, r1, c0, c1), colour, count, conf in HAND:
        grid = [[int(r0 <= r <= r1 and c0 <= c <= c1) for c in range(10)] for r in range(10)]
        lab = ExploreLabel.make(grid, colour, count, conf)
        lines.append(json.dumps({"text": text, "task": "explore", "state": lab.key,
                                 "split": "heldout", "generator": "hand", "seed": 0,
                                 "template": "hand", "label": lab.to_dict(),
                                 "box": [r0, r1, c0, c1]}, ensure_ascii=False))
    with open(out, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    print(len(lines))


main(sys.argv[1])
