"""A distilled model on disk: ``model.safetensors`` (weights) + ``model.json`` (metadata).

``model.json`` (format ``clare.tracker/1``) names everything the weights were built from and
measured on: clare/torch versions, the encoder (id, dimension), the family (events, states, tasks,
each automaton's content hash, task sentence, state descriptions and IR), the model sizes, every
hyper-parameter and the seed, the dataset summary (coverage), the validation metrics and history.
``checkpoint/`` next to them holds the resumable training state (:mod:`clare.distill.train`).
No pickle anywhere.

:func:`read_model` is the one way to read a model directory: it checks the metadata against the
schema below (:func:`validate_metadata`) and every tensor for name, shape, dtype and finiteness
(:func:`validate_weights`) before anything runs, so a truncated, corrupted, empty or NaN-filled
model is one clear :class:`~clare.errors.SerializationError` (exit 1), never a traceback from
safetensors or torch. :func:`save_model` writes both files atomically (temp file + rename,
:mod:`clare.outputs`), metadata last, so a crash leaves the old model or the new one.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from clare.automata.automaton import Automaton
from clare.automata.canonical import content_hash
from clare.errors import SerializationError

FORMAT = "clare.tracker/1"
WEIGHTS = "model.safetensors"
METADATA = "model.json"

#: largest metadata file read (bytes); a model.json is tens of kilobytes.
MAX_METADATA_BYTES = 64 << 20
#: bounds on the sizes a metadata file may declare (far above any model clare trains).
MAX_SIZES = {"n_events": 4096, "dim": 1 << 14, "n_tasks": 1 << 14, "n_states": 1 << 16,
             "decoder_hidden": 1 << 14}
FLOAT_DTYPES = (torch.float32, torch.float16, torch.bfloat16, torch.float64)


def automaton_ir(a: Automaton) -> dict[str, Any] | None:
    """The IR as ``clare.automaton/1`` JSON (so a model directory is self-contained)."""
    from clare.automata.io_json import to_dict

    return to_dict(a)


def describe_family(automata: list[Automaton], sources: list[str | None]) -> list[dict]:
    out = []
    for a, src in zip(automata, sources, strict=True):
        out.append({
            "name": a.name,
            "hash": content_hash(a),
            "source": src,
            "task": a.task,
            "initial": a.states[a.initial].name,
            "states": [{"name": s.name, "description": s.description, "accepting": s.accepting}
                       for s in a.states],
            "ir": automaton_ir(a),
        })
    return out


def save_model(directory: Path, state: dict[str, torch.Tensor], meta: dict[str, Any]) -> None:
    """Write weights and metadata, each atomically (weights first, metadata last)."""
    from clare.outputs import write_text, write_with

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    meta = {"format": FORMAT, **meta}
    tensors = {k: v.contiguous() for k, v in state.items()}
    write_with(directory / WEIGHTS,
               lambda tmp: save_file(tensors, str(tmp), metadata={"format": FORMAT}),
               what="model weights")
    write_text(directory / METADATA, json.dumps(meta, indent=1, default=float) + "\n",
               what="model metadata")


@dataclass(frozen=True)
class LoadedModel:
    """A model directory as :func:`read_model` checked it: weights, metadata, sizes."""

    state: dict[str, torch.Tensor]
    meta: dict[str, Any]
    config: Any  # clare.distill.model.ModelConfig


def _bad(where: Path, what: str) -> SerializationError:
    return SerializationError(
        f"{where}: {what}",
        hint="the model directory is damaged or not clare's: re-create it with "
             "`clare distill TASK_FILES... -o MODEL_DIR`")


def _is_int(x: object) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _str_list(x: object) -> bool:
    return isinstance(x, list) and all(isinstance(s, str) and s for s in x)


def validate_metadata(meta: object, where: Path) -> Any:
    """Check ``meta`` against the ``clare.tracker/1`` schema; the :class:`ModelConfig` it
    declares. Required: ``format``; ``model`` (positive integer sizes, each within
    :data:`MAX_SIZES`, and every other field of :class:`ModelConfig` of its default's type, so a
    field added there is checked without a change here); ``family`` (``events``, ``states``,
    ``tasks``: lists of distinct names whose lengths match the sizes); ``encoder`` (``id``, ``dim``
    equal to the model's). Optional, checked when present: ``automata`` (one entry per task, each
    with a ``name`` and a list of ``states`` with ``name`` and ``description``), ``train.loss``."""
    from clare.distill.model import ModelConfig

    if not isinstance(meta, dict):
        raise _bad(where, "the metadata is not a JSON object")
    if meta.get("format") != FORMAT:
        raise _bad(where, f"format {meta.get('format')!r}, expected {FORMAT}")
    model = meta.get("model")
    if not isinstance(model, dict):
        raise _bad(where, "no \"model\" object (the model's sizes)")
    fields = {f.name: f for f in dataclasses.fields(ModelConfig)}
    unknown = sorted(set(model) - set(fields))
    if unknown:
        raise _bad(where, f"unknown model fields {unknown}")
    values: dict[str, Any] = {}
    for name, f in fields.items():
        has_default = f.default is not dataclasses.MISSING
        if name not in model and has_default:
            continue
        value = model.get(name)
        kind = type(f.default) if has_default else int
        if kind is bool:
            if not isinstance(value, bool):
                raise _bad(where, f"model.{name} must be true or false, got {value!r}")
        elif kind is int:
            most = MAX_SIZES.get(name, 1 << 16)
            if not _is_int(value) or not 1 <= value <= most:
                raise _bad(where, f"model.{name} must be an integer in 1..{most}, "
                                  f"got {value!r}")
        elif kind is float:
            if not isinstance(value, int | float) or isinstance(value, bool) or \
                    not math.isfinite(value):
                raise _bad(where, f"model.{name} must be a finite number, got {value!r}")
        elif not isinstance(value, kind):
            raise _bad(where, f"model.{name} must be a {kind.__name__}, got {value!r}")
        values[name] = value
    config = ModelConfig(**values)
    sizes = {k: getattr(config, k) for k in ("n_events", "n_states", "n_tasks")}
    family = meta.get("family")
    if not isinstance(family, dict):
        raise _bad(where, "no \"family\" object (events, states, tasks)")
    for key, size in (("events", "n_events"), ("states", "n_states"), ("tasks", "n_tasks")):
        names = family.get(key)
        if not _str_list(names):
            raise _bad(where, f"family.{key} must be a list of names")
        if len(set(names)) != len(names):
            raise _bad(where, f"family.{key} has a name twice")
        if len(names) != sizes[size]:
            raise _bad(where, f"family.{key} has {len(names)} names, model.{size} is "
                              f"{sizes[size]}")
    encoder = meta.get("encoder")
    if not isinstance(encoder, dict) or not isinstance(encoder.get("id"), str) \
            or not encoder["id"]:
        raise _bad(where, "no \"encoder\" object with an \"id\"")
    if encoder.get("dim") != config.dim or not _is_int(encoder.get("dim")):
        raise _bad(where, f"encoder.dim {encoder.get('dim')!r} is not model.dim {config.dim}")
    automata = meta.get("automata", [])
    if not isinstance(automata, list) or (automata and len(automata) != config.n_tasks):
        raise _bad(where, f"\"automata\" must list one entry per task ({config.n_tasks})")
    for i, info in enumerate(automata):
        ok = isinstance(info, dict) and isinstance(info.get("name"), str) and \
            isinstance(info.get("states"), list) and all(
                isinstance(st, dict) and isinstance(st.get("name"), str)
                and isinstance(st.get("description"), str) for st in info["states"]) and \
            isinstance(info.get("task", ""), str | None) and \
            isinstance(info.get("ir"), dict | None)
        if not ok:
            raise _bad(where, f"automata[{i}] needs a name and states with names and "
                              "descriptions")
    train = meta.get("train", {})
    if not isinstance(train, dict) or train.get("loss", "bce") not in ("bce", "ce"):
        raise _bad(where, "train.loss must be \"bce\" or \"ce\"")
    return config


def expected_shapes(config: Any) -> dict[str, tuple[int, ...]]:
    """Tensor name -> shape of a :class:`TrackerNet` of ``config`` (built on the meta device:
    no memory is allocated, however large the declared sizes)."""
    from clare.distill.model import TrackerNet

    with torch.device("meta"):
        net = TrackerNet(config)
    return {k: tuple(v.shape) for k, v in net.state_dict().items()}


def validate_weights(state: dict[str, torch.Tensor], config: Any, where: Path) -> None:
    """Every tensor the model needs, no other, each of the right shape, floating and finite."""
    want = expected_shapes(config)
    missing, extra = sorted(set(want) - set(state)), sorted(set(state) - set(want))
    if missing or extra:
        raise _bad(where, "the weights do not match the metadata"
                   + (f": missing {missing}" if missing else "")
                   + (f"; unexpected {extra}" if extra else ""))
    for name, shape in want.items():
        t = state[name]
        if tuple(t.shape) != shape:
            raise _bad(where, f"tensor {name} has shape {list(t.shape)}, the metadata "
                              f"implies {list(shape)}")
        if t.dtype not in FLOAT_DTYPES:
            raise _bad(where, f"tensor {name} has dtype {t.dtype}, not a float type")
        if not bool(torch.isfinite(t).all()):
            raise _bad(where, f"tensor {name} holds NaN or infinite values")


def read_model(directory: str | Path) -> LoadedModel:
    """The one way to read a model directory (module docstring): SerializationError for
    anything that is not a complete, consistent, finite clare model."""
    directory = Path(directory)
    meta_path, weights = directory / METADATA, directory / WEIGHTS
    if not meta_path.is_file() or not weights.is_file():
        raise SerializationError(
            f"{directory} is not a distilled model (no {METADATA} / {WEIGHTS})",
            hint="create one with `clare distill TASK_FILES... -o MODEL_DIR`",
        )
    try:
        if meta_path.stat().st_size > MAX_METADATA_BYTES:
            raise _bad(meta_path, f"larger than {MAX_METADATA_BYTES} bytes")
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except OSError as err:
        raise _bad(meta_path, f"cannot read it ({err.strerror or err})") from None
    except RecursionError:
        raise _bad(meta_path, "nested too deeply to be model metadata") from None
    except ValueError as err:  # JSONDecodeError, UnicodeDecodeError
        raise _bad(meta_path, f"not JSON ({err})") from None
    config = validate_metadata(meta, meta_path)
    try:
        state = load_file(str(weights))
    except (OSError, ValueError, SafetensorError, RuntimeError) as err:
        detail = getattr(err, "strerror", None) or \
            (str(err).splitlines() or [type(err).__name__])[0][:200]
        raise _bad(weights, f"not a readable safetensors file ({detail})") from None
    validate_weights(state, config, weights)
    return LoadedModel(state, meta, config)


def load_model(directory: str | Path) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """Weights and metadata of a model directory, checked by :func:`read_model`."""
    m = read_model(directory)
    return m.state, m.meta


def finite(x: torch.Tensor) -> bool:
    """Whether every value of ``x`` is finite (the check every model output passes)."""
    return bool(torch.isfinite(x).all())

