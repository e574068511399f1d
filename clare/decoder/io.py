"""D_phi on disk: ``NAME.safetensors`` (weights) and ``NAME.json`` (metadata), never pickle.

The metadata names the format, the encoder (id and dimension), the layout and training config,
the training data's digest, the held-out scores and the loss history, and clare's version.
"""

from __future__ import annotations

import json
from pathlib import Path

from clare.decoder.model import DecoderConfig, DPhi
from clare.errors import SerializationError

FORMAT = "clare-decoder/1"


def paths(path: str | Path) -> tuple[Path, Path]:
    """(weights, metadata) of a model path given with or without a suffix."""
    p = Path(path)
    stem = p.with_suffix("") if p.suffix in (".safetensors", ".json") else p
    return stem.with_name(stem.name + ".safetensors"), stem.with_name(stem.name + ".json")


def digest(path: str | Path) -> str:
    """sha256 of the decoder's weights file (what a model that reads this decoder records)."""
    import hashlib

    return hashlib.sha256(paths(path)[0].read_bytes()).hexdigest()


def save(model: DPhi, path: str | Path, meta: dict) -> tuple[Path, Path]:
    """Write weights and metadata (atomically each); their paths."""
    from safetensors.torch import save_file

    from clare import __version__

    wpath, mpath = paths(path)
    wpath.parent.mkdir(parents=True, exist_ok=True)
    full = {"format": FORMAT, "clare": __version__, "dim": model.dim,
            "hidden": list(model.hidden), **meta}
    tmp = wpath.with_name(wpath.name + ".tmp")
    save_file({k: v.detach().contiguous() for k, v in model.state_dict().items()}, str(tmp),
              metadata={"format": FORMAT})
    tmp.replace(wpath)
    tmpj = mpath.with_name(mpath.name + ".tmp")
    tmpj.write_text(json.dumps(full, indent=1) + "\n", encoding="utf-8")
    tmpj.replace(mpath)
    return wpath, mpath


def load(path: str | Path) -> tuple[DPhi, dict]:
    """(model, metadata); SerializationError naming the file when it cannot be read."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    wpath, mpath = paths(path)
    for p in (wpath, mpath):
        if not p.is_file():
            raise SerializationError(f"{p}: no such decoder file",
                                     hint="write one with `clare decoder train`")
    try:
        meta = json.loads(mpath.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise SerializationError(f"{mpath}: not decoder metadata: {err}") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise SerializationError(f"{mpath}: not a {FORMAT} file")
    try:
        conf = meta.get("config", {})
        model = DPhi(int(meta["dim"]), tuple(int(h) for h in meta["hidden"]),
                     float(conf.get("dropout", 0.0)), bool(conf.get("per_head", False)))
        model.load_state_dict(load_file(str(wpath)))
    except (KeyError, TypeError, ValueError, RuntimeError, SafetensorError, OSError) as err:
        raise SerializationError(f"{wpath}: cannot load the decoder: "
                                 f"{str(err).splitlines()[0]}") from None
    model.eval()
    if "config" in meta:
        try:
            DecoderConfig.from_dict(meta["config"])
        except (TypeError, ValueError) as err:
            raise SerializationError(f"{mpath}: bad decoder config: {err}") from None
    return model, meta
