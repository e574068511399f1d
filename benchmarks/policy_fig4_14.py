"""Thesis figure 4.14 on this machine: learned policies on four flags, per colour, side by side.

Evaluates trained policy directories (``clare train-policy``) on each of the four colours with
the same episodes and seeds, and writes a JSON of every rate plus the grouped bar chart
(full-task success and each stage's rate per colour and method)::

    python benchmarks/policy_fig4_14.py --tracker runs/ff-model \\
        --policy declare=runs/ff-policy [--policy vanilla=runs/ff-vanilla] \\
        [--policy shaped=runs/ff-shaped] [--dfa declare] --episodes 500 \\
        --json docs/policy_fig4_14.json --plot docs/img/policy_fig4_14.png

``--dfa NAME`` also runs policy NAME with the exact DFA in place of the tracker (its h is then
the canonical hidden state of the robot's DFA state). A ``--policy`` directory that holds no
policy yet is trained first when ``--train-frames N`` is given (``clare train-policy`` with the
same PPO and network and N frames: NAME ``vanilla`` or ``shaped`` trains that single-stage
baseline, any other name the tracker-conditioned sub-task policy); otherwise the script only
loads the directories.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COLOURS = ("red", "green", "blue", "purple")
STAGES = ("correct_flag_found", "flag_on_switch", "team_at_goals")


def train_missing(dirs: dict[str, str], tracker_dir: str, frames: int, seed: int) -> None:
    """Train every directory of ``dirs`` that holds no policy (module docstring)."""
    from clare.cli import main as clare_main

    tasks = [str(ROOT / "examples" / "tasks" / f"four_flags_{c}.clare") for c in COLOURS]
    for name, d in dirs.items():
        if (Path(d) / "policy.json").is_file():
            continue
        argv = ["train-policy", "four_flags", "--task", *tasks, "--tracker", tracker_dir,
                "-o", d, "--frames", str(frames), "--seed", str(seed)]
        if name in ("vanilla", "shaped"):
            argv += ["--baseline", name]
        print(f"training {name} into {d}: clare {' '.join(argv)}", flush=True)
        if clare_main(argv) != 0:
            raise SystemExit(f"training {name} failed")


def evaluate(policy_dir: str, tracker, episodes: int, batch: int, use_dfa: bool,
             seed: int) -> dict:
    from clare.dsl import load_task
    from clare.policy.learned import LearnedPolicy, LearnedSkills
    from clare.policy.runner import SimConfig, simulate

    policy = LearnedPolicy.load(policy_dir)

    def controller(sc, automaton, layer):
        return LearnedSkills(policy, sc, automaton, layer)

    out = {}
    for c in COLOURS:
        a = load_task(ROOT / "examples" / "tasks" / f"four_flags_{c}.clare")
        t0 = time.perf_counter()
        res = simulate(a, SimConfig("four_flags", robots=3, episodes=episodes, batch=batch,
                                    seed=seed),
                       tracker=None if use_dfa else tracker, controller=controller).to_json()
        out[c] = {"success_rate": res["success_rate"], "milestones": res["milestones"],
                  "length_success_median": res["length_success_median"],
                  "flag_drops_mean": res["counters"].get("flag_drops", {}).get("mean"),
                  "tracker_dfa_agreement": res.get("tracker_dfa_agreement"),
                  "elapsed_s": round(time.perf_counter() - t0, 1)}
        print(f"  {c:<7} success {res['success_rate']:.3f}  " + "  ".join(
            f"{k} {res['milestones'][k]:.3f}" for k in STAGES), flush=True)
    return out


def plot(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    names = list(results)
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.4), sharey=True)
    x = np.arange(len(COLOURS))
    width = 0.8 / max(len(names), 1)
    metrics = (("full task", None),) + tuple((s.replace("_", " "), s) for s in STAGES)
    for ax, (title, key) in zip(axes, metrics, strict=True):
        for k, n in enumerate(names):
            vals = [results[n][c]["success_rate"] if key is None
                    else results[n][c]["milestones"][key] for c in COLOURS]
            ax.bar(x + (k - (len(names) - 1) / 2) * width, vals, width, label=n)
        ax.set_xticks(x, COLOURS)
        ax.set_title(title)
        ax.set_ylim(0, 1)
    axes[0].set_ylabel("success rate")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tracker", default=None, help="the distilled tracker (not with --merge)")
    p.add_argument("--policy", action="append", default=[], metavar="NAME=DIR")
    p.add_argument("--dfa", action="append", default=[], metavar="NAME")
    p.add_argument("--dfa-only", action="store_true",
                   help="run only the --dfa evaluations (e.g. in a second process)")
    p.add_argument("--episodes", type=int, default=500)
    p.add_argument("--batch", type=int, default=250)
    p.add_argument("--seed", type=int, default=1000)
    p.add_argument("--json", default="docs/policy_fig4_14.json")
    p.add_argument("--plot", default="docs/img/policy_fig4_14.png")
    p.add_argument("--train-frames", type=int, default=None, metavar="N",
                   help="train the --policy directories that hold no policy, N frames each")
    p.add_argument("--train-seed", type=int, default=0)
    p.add_argument("--merge", nargs="+", default=None, metavar="JSON",
                   help="only merge the results of earlier runs (e.g. one process per "
                        "policy) into --json and --plot")
    args = p.parse_args(argv)
    if args.merge:
        merged: dict = {"results": {}, "training": {}, "command": " ".join(sys.argv),
                        "merged_from": {}}
        for j in args.merge:
            part = json.loads(Path(j).read_text())
            merged["results"].update(part["results"])
            merged["training"].update(part["training"])
            merged["merged_from"][j] = {"command": part["command"],
                                        "episodes_per_colour": part["episodes_per_colour"],
                                        "seed": part["seed"]}
        Path(args.json).write_text(json.dumps(merged, indent=1) + "\n")
        plot(merged["results"], Path(args.plot))
        print(f"wrote {args.json} and {args.plot}")
        return 0
    if not args.policy:
        p.error("--policy NAME=DIR is required (or --merge)")
    if not args.tracker:
        p.error("--tracker is required (or --merge)")
    from clare.policy.tracking import load_tracker

    tracker = load_tracker(args.tracker)
    dirs = dict(item.split("=", 1) for item in args.policy)
    if args.train_frames:
        train_missing(dirs, args.tracker, args.train_frames, args.train_seed)
    results: dict[str, dict] = {}
    for name, d in ({} if args.dfa_only else dirs).items():
        print(f"{name} ({d}), tracker:", flush=True)
        results[name] = evaluate(d, tracker, args.episodes, args.batch, False, args.seed)
    for name in args.dfa:
        print(f"{name} ({dirs[name]}), exact DFA:", flush=True)
        results[f"{name} (DFA)"] = evaluate(dirs[name], tracker, args.episodes, args.batch,
                                            True, args.seed)
    meta = {n: json.loads((Path(d) / "policy.json").read_text()) for n, d in dirs.items()}
    out = {"episodes_per_colour": args.episodes, "seed": args.seed, "results": results,
           "training": {n: {"frames": m["frames"], "wall_s": m["wall_s"],
                            "iterations": m["iteration"], "mode": m["env"]["mode"],
                            "sparse": m["reward"]["sparse"]} for n, m in meta.items()},
           "command": " ".join(sys.argv)}
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    plot(results, Path(args.plot))
    print(f"wrote {args.json} and {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
