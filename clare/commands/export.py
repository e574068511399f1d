"""``clare export MODEL_DIR [--policy POLICY_DIR] -o BUNDLE [--parity-steps N] [--force]``.

Writes the distilled tracker of ``MODEL_DIR`` as a bundle that runs without torch
(:mod:`clare.runtime`): its start step, event step and decode as ONNX graphs and a
``manifest.json`` (events, labels, tasks, the cached embeddings of every task and sub-task
sentence, automaton hashes and IR, the model's verification certificate, versions, file hashes).
Before writing, the graphs are checked against the torch model, both through onnxruntime and
through the runtime's numpy engine: every decoded state of ``--parity-steps`` random robot-steps
and of every word up to ``--parity-depth`` must be identical, and the outputs within
``--tolerance``. Exit 0 when written, 1 when parity fails or the certificate is stale, 2 on bad
usage. ``--policy POLICY_DIR`` adds the learned policy's actor as ``policy_actor.onnx``, checked
against the torch actor the same way (docs/export.md, *Policy*). ``--encoder`` adds the
model's sentence encoder (``encoder.onnx`` + ``tokenizer.json``), checked against
sentence-transformers, so that ``Bundle.reset(instruction)`` embeds a new instruction without
torch (docs/export.md, *New instructions*).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from clare.errors import UsageError

HELP = "export a distilled model as an ONNX bundle that runs without torch"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model_dir", metavar="MODEL_DIR", help="a distilled model directory")
    from clare.commands.options import add_out

    add_out(parser, "BUNDLE", "the bundle directory to write", required=True, dest="output")
    parser.add_argument("--parity-steps", type=int, default=100_000,
                        help="random robot-steps compared with the torch model (default 10^5;"
                        " 0 skips)")
    parser.add_argument("--parity-length", type=int, default=100,
                        help="length of the random walks (default 100)")
    parser.add_argument("--parity-depth", type=int, default=6,
                        help="every word up to this depth compared (default 6; 0 skips)")
    parser.add_argument("--tolerance", type=float, default=1e-5,
                        help="largest output difference allowed (default 1e-5)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random walks")
    parser.add_argument("--policy", metavar="POLICY_DIR",
                        help="also export the learned policy of `clare train-policy` (its "
                        "actor, parity checked against torch)")
    parser.add_argument("--encoder", action="store_true",
                        help="also export the model's sentence encoder (ONNX + tokenizer.json, "
                        "parity checked against sentence-transformers; ~90 MB for MiniLM), so "
                        "the robot can embed new instructions without torch")
    parser.add_argument("--no-certificate", action="store_true",
                        help="do not include MODEL_DIR/certificate.json")
    parser.add_argument("--force", action="store_true", help="replace BUNDLE if it exists")
    parser.add_argument("--json", action="store_true", help="print the manifest's parity and "
                        "files as JSON")


def run(args: argparse.Namespace) -> int:
    model_dir = Path(args.model_dir)
    if not model_dir.is_dir():
        raise UsageError(f"{model_dir}: no such model directory",
                         hint="create one with `clare distill TASK_FILES... -o MODEL_DIR`")
    if args.parity_steps < 0 or args.parity_depth < 0 or args.parity_length < 1 \
            or not args.tolerance > 0:
        raise UsageError("--parity-steps and --parity-depth must be >= 0, --parity-length >= 1,"
                         " --tolerance > 0")
    from clare.export import ParityConfig, export
    from clare.export.bundle import describe

    config = ParityConfig(steps=args.parity_steps, length=args.parity_length,
                          depth=args.parity_depth, seed=args.seed, tolerance=args.tolerance)
    if args.policy and not Path(args.policy).is_dir():
        raise UsageError(f"{args.policy}: no such policy directory",
                         hint="create one with `clare train-policy`")
    manifest = export(model_dir, args.output, config, force=args.force,
                      use_certificate=not args.no_certificate, policy_dir=args.policy,
                      encoder=args.encoder)
    out = Path(args.output)
    if args.json:
        doc = {k: manifest[k] for k in ("content_hash", "files", "parity", "certificate_status",
                                        "versions")}
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
        return 0
    size = sum((out / name).stat().st_size for name in manifest["files"]) + \
        (out / "manifest.json").stat().st_size
    print(f"bundle: {out} ({size / 1e6:.2f} MB, ONNX opset {manifest['onnx']['opset']}, "
          f"{len(manifest['embeddings'])} cached sentence embeddings)")
    print(f"certificate: {manifest['certificate_status']}")
    print("parity with the torch model:")
    for r in manifest["parity"]["results"]:
        print(describe(r))
    if manifest.get("policy"):
        print("policy parity with the torch actor:")
        for r in manifest["policy"]["parity"]:
            print(f"  {'ok  ' if r['passed'] else 'FAIL'} {r['engine']:<6} {r['samples']:>8} "
                  f"robot actions (teams of {r['robots']}), max |diff| action "
                  f"{r['max_abs_action']:.1e}, scale {r['max_abs_scale']:.1e}")
    print(f"bundle hash: {manifest['content_hash']}")
    return 0
