"""A learned policy on disk: ``policy.safetensors`` (weights) + ``policy.json`` (metadata).

``policy.json`` (format ``clare.policy/1``) names what the weights were trained on and with: the
scenario, robots, every task (name, content hash, sentence, state names), the network, reward,
environment and training configurations, the seed, frames and wall time so far, and the tracker
it was conditioned on (directory and the content hashes of its family). The weights file also
holds the table of canonical hidden states ``htab.<task>`` (so the policy runs with the exact
DFA without the tracker). ``train_state.safetensors`` next to them holds the optimiser's state
and the RNG states (resuming). No pickle anywhere.

Every read checks what it can: a missing, corrupted or truncated file, a wrong format, or weights
that do not fit the configuration give a SerializationError naming the file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch

from clare.errors import SerializationError

FORMAT = "clare.policy/1"
WEIGHTS = "policy.safetensors"
METADATA = "policy.json"
TRAIN_STATE = "train_state.safetensors"


def _write_tensors(path: Path, tensors: dict[str, torch.Tensor]) -> None:
    from safetensors.torch import save_file

    tmp = path.with_name(path.name + ".tmp")
    save_file({k: v.detach().contiguous().cpu() for k, v in tensors.items()}, str(tmp),
              metadata={"format": FORMAT})
    tmp.replace(path)


def _read_tensors(path: Path) -> dict[str, torch.Tensor]:
    from safetensors.torch import load_file

    if not path.is_file():
        raise SerializationError(f"{path}: missing", hint="train one with `clare train-policy`")
    try:
        return load_file(str(path))
    except Exception as err:  # safetensors raises several types for a damaged file
        raise SerializationError(f"{path}: not a readable safetensors file ({err})",
                                 hint="the checkpoint is corrupted; retrain or restore it") \
            from None


def save_policy(directory: Path, weights: dict[str, torch.Tensor], meta: dict[str, Any],
                train_state: dict[str, torch.Tensor] | None = None) -> None:
    """Write weights, metadata (and the training state) atomically, each file replaced whole."""
    directory.mkdir(parents=True, exist_ok=True)
    _write_tensors(directory / WEIGHTS, weights)
    if train_state is not None:
        _write_tensors(directory / TRAIN_STATE, train_state)
    tmp = directory / (METADATA + ".tmp")
    tmp.write_text(json.dumps({"format": FORMAT, **meta}, indent=1, default=float) + "\n")
    tmp.replace(directory / METADATA)


def read_meta(directory: str | Path) -> dict[str, Any]:
    path = Path(directory) / METADATA
    if not Path(directory).is_dir():
        raise SerializationError(f"{directory}: no policy directory",
                                 hint="train one with `clare train-policy`")
    if not path.is_file():
        raise SerializationError(f"{path}: missing", hint="train one with `clare train-policy`")
    try:
        meta = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise SerializationError(f"{path}: not valid JSON ({err})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        got = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
        raise SerializationError(f"{path}: format {got!r}, expected {FORMAT!r}")
    return meta


def load_policy(directory: str | Path) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """(weights, metadata) of a policy directory (SerializationError naming the bad file)."""
    meta = read_meta(directory)
    return _read_tensors(Path(directory) / WEIGHTS), meta


def load_train_state(directory: str | Path) -> dict[str, torch.Tensor]:
    return _read_tensors(Path(directory) / TRAIN_STATE)


def load_into(module: torch.nn.Module, weights: dict[str, torch.Tensor], prefix: str,
              path: Path) -> None:
    """Load ``prefix.*`` weights into ``module`` exactly (every key, every shape) or raise a
    SerializationError naming ``path``."""
    state = {k[len(prefix) + 1:]: v for k, v in weights.items() if k.startswith(prefix + ".")}
    want = module.state_dict()
    missing = sorted(set(want) - set(state))
    extra = sorted(set(state) - set(want))
    bad = sorted(k for k in set(want) & set(state) if want[k].shape != state[k].shape)
    if missing or extra or bad:
        detail = "; ".join(x for x in (
            f"missing {missing[:3]}" if missing else "",
            f"unexpected {extra[:3]}" if extra else "",
            "shape mismatch " + ", ".join(
                f"{k} {tuple(state[k].shape)} vs {tuple(want[k].shape)}" for k in bad[:3])
            if bad else "") if x)
        raise SerializationError(f"{path}: {prefix} weights do not match its configuration "
                                 f"({detail})",
                                 hint="the weights and policy.json come from different runs")
    module.load_state_dict(state, strict=True)
