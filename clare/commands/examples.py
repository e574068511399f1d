"""``clare examples DIR``: copy the bundled examples (tasks, environments, paraphrase sets,
recorded transcripts) into ``DIR``, so that an installed clare can run the README's tour.

``clare examples out && clare check out/tasks/four_flags_red.clare``. Files already in ``DIR``
are never overwritten (``--force`` overwrites); ``--list`` only prints what is bundled.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from clare.errors import UsageError

HELP = "copy the bundled example tasks, environments and transcripts into a directory"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("directory", nargs="?", metavar="DIR",
                        help="where to copy them (created; e.g. examples)")
    parser.add_argument("--force", action="store_true", help="overwrite files that exist")
    parser.add_argument("--list", action="store_true", help="print the bundled files and stop")


def bundled_files() -> list[Path]:
    """Every bundled example file, relative to the examples folder, sorted."""
    from clare.bundled import EXAMPLES

    return sorted(p.relative_to(EXAMPLES) for p in EXAMPLES.rglob("*")
                  if p.is_file() and "__pycache__" not in p.parts)


def run(args: argparse.Namespace) -> int:
    from clare.bundled import EXAMPLES

    files = bundled_files()
    if args.list:
        for rel in files:
            print(rel.as_posix())
        return 0
    if not args.directory:
        raise UsageError("clare examples needs a DIR (or --list)",
                         hint="clare examples examples")
    target = Path(args.directory)
    if target.exists() and not target.is_dir():
        raise UsageError(f"{target} exists and is not a directory")
    clashes = [rel for rel in files if (target / rel).exists()]
    if clashes and not args.force:
        raise UsageError(f"{len(clashes)} of the files are already in {target} "
                         f"(first: {(target / clashes[0]).as_posix()})",
                         hint="nothing was copied; --force overwrites them")
    for rel in files:
        (target / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(EXAMPLES / rel, target / rel)
    print(f"copied {len(files)} files to {target}/ (tasks/, envs/, paraphrases/, transcripts/)")
    return 0
