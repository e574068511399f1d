"""A bundle's ``manifest.json`` (format ``clare.bundle/1``): what it holds, and proof that it is
what was exported.

The manifest names every file of the bundle with its sha256, and carries its own content hash
(sha256 of the canonical JSON of everything else, ``content_hash``). :func:`read` recomputes both
and refuses a bundle whose files or manifest were altered. This detects damage and edits (a
file copied half-way, a weight file from another export, a hand-edited label), not a forger who
recomputes the hashes: signing is out of scope.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from clare.errors import SerializationError

FORMAT = "clare.bundle/1"
MANIFEST = "manifest.json"


class BundleError(SerializationError):
    """A bundle cannot be used: missing, altered, or from an unknown format."""


def sha256_bytes(data: bytes) -> str:
    return "sha256:" + hashlib.sha256(data).hexdigest()


def content_hash(manifest: dict[str, Any]) -> str:
    """sha256 of the manifest's canonical JSON (sorted keys, no spaces), ``content_hash`` left
    out; the bundle's identity, which certificates of the bundle name."""
    body = {k: v for k, v in manifest.items() if k != "content_hash"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return sha256_bytes(text.encode())


def is_bundle(path: str | Path) -> bool:
    """Whether ``path`` is a directory with a bundle manifest."""
    return (Path(path) / MANIFEST).is_file()


def read(root: str | Path) -> tuple[dict[str, Any], dict[str, bytes]]:
    """The manifest and the bytes of every file it lists, each checked against its hash."""
    root = Path(root)
    path = root / MANIFEST
    if not path.is_file():
        raise BundleError(f"{root} is not an exported bundle (no {MANIFEST})",
                          hint="create one with `clare export MODEL_DIR -o BUNDLE`")
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise BundleError(f"{path}: cannot read the manifest ({err})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        got = manifest.get("format") if isinstance(manifest, dict) else None
        raise BundleError(f"{path}: format {got!r}, expected {FORMAT}")
    if manifest.get("content_hash") != content_hash(manifest):
        raise BundleError(f"{path}: the manifest was altered after export (its content hash "
                          "does not match)", hint="export the model again with `clare export`")
    files: dict[str, bytes] = {}
    for name, digest in manifest.get("files", {}).items():
        p = root / name
        if ".." in Path(name).parts or Path(name).is_absolute():
            raise BundleError(f"{path}: file name {name!r} leaves the bundle")
        if not p.is_file():
            raise BundleError(f"{root}: {name} is missing", hint="copy the whole bundle directory")
        data = p.read_bytes()
        if sha256_bytes(data) != digest:
            raise BundleError(f"{root}: {name} was altered after export (sha256 "
                              f"{sha256_bytes(data)[:19]}..., the manifest says {digest[:19]}...)",
                              hint="export the model again with `clare export`")
        files[name] = data
    return manifest, files
