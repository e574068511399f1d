"""The initializers (weights) of an ONNX file, read with numpy alone.

The numpy engine of :mod:`clare.runtime` runs the very weights of the exported ``.onnx`` files, so
that ONNX stays the one format of a bundle; this reads them without the ``onnx`` package (its
protobuf classes), which a robot's computer then need not install. It decodes just enough of the
protobuf wire format (https://protobuf.dev/programming-guides/encoding/) for
``ModelProto.graph`` (field 7) -> ``GraphProto.initializer`` (field 5) -> ``TensorProto``
``dims`` (1), ``data_type`` (2), ``float_data`` (4), ``int64_data`` (7), ``name`` (8),
``raw_data`` (9). Anything it does not understand is an error, never a guess.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from clare.errors import SerializationError

#: ONNX TensorProto.DataType codes this reader accepts.
_DTYPES = {1: np.dtype("<f4"), 7: np.dtype("<i8")}


def _varint(buf: bytes, i: int) -> tuple[int, int]:
    shift = value = 0
    while True:
        if i >= len(buf):
            raise SerializationError("truncated ONNX protobuf (varint)")
        b = buf[i]
        i += 1
        value |= (b & 0x7F) << shift
        if not b & 0x80:
            return value, i
        shift += 7
        if shift > 63:
            raise SerializationError("malformed ONNX protobuf (varint too long)")


def _fields(buf: bytes) -> Iterator[tuple[int, int, int | bytes]]:
    """(field number, wire type, value) of one protobuf message; bytes for wire type 2."""
    i = 0
    while i < len(buf):
        key, i = _varint(buf, i)
        field, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(buf, i)
            yield field, wire, value
        elif wire == 2:
            size, i = _varint(buf, i)
            if i + size > len(buf):
                raise SerializationError("truncated ONNX protobuf (length-delimited field)")
            yield field, wire, buf[i : i + size]
            i += size
        elif wire == 1:
            yield field, wire, int.from_bytes(buf[i : i + 8], "little")
            i += 8
        elif wire == 5:
            yield field, wire, int.from_bytes(buf[i : i + 4], "little")
            i += 4
        else:
            raise SerializationError(f"malformed ONNX protobuf (wire type {wire})")


def _tensor(buf: bytes) -> tuple[str, np.ndarray]:
    dims: list[int] = []
    dtype = name = None
    raw: bytes | None = None
    floats: list[bytes] = []
    ints: list[int] = []
    for field, wire, value in _fields(buf):
        if field == 1:
            if wire == 2:  # packed
                j = 0
                while j < len(value):
                    v, j = _varint(value, j)
                    dims.append(v)
            else:
                dims.append(int(value))
        elif field == 2:
            dtype = int(value)
        elif field == 4:
            floats.append(value if wire == 2 else int(value).to_bytes(4, "little"))
        elif field == 7:
            if wire == 2:
                j = 0
                while j < len(value):
                    v, j = _varint(value, j)
                    ints.append(v - (1 << 64) if v >= 1 << 63 else v)
            else:
                ints.append(int(value))
        elif field == 8:
            name = bytes(value).decode()
        elif field == 9:
            raw = bytes(value)
    if name is None or dtype not in _DTYPES:
        raise SerializationError(f"ONNX initializer {name!r}: unsupported data type {dtype}")
    dt = _DTYPES[dtype]
    if raw is not None:
        arr = np.frombuffer(raw, dtype=dt)
    elif dtype == 1:
        arr = np.frombuffer(b"".join(floats), dtype=dt)
    else:
        arr = np.asarray(ints, dtype=dt)
    size = int(np.prod(dims)) if dims else 1
    if arr.size != size:
        raise SerializationError(f"ONNX initializer {name!r}: {arr.size} values for shape {dims}")
    return name, arr.reshape(dims).astype(dt.newbyteorder("="), copy=True)


def initializers(data: bytes) -> dict[str, np.ndarray]:
    """Every initializer of a serialised ONNX ``ModelProto``, by name."""
    graphs = [v for f, w, v in _fields(data) if f == 7 and w == 2]
    if len(graphs) != 1:
        raise SerializationError("not an ONNX model (no graph)")
    out = {}
    for f, w, v in _fields(graphs[0]):
        if f == 5 and w == 2:
            name, arr = _tensor(v)
            out[name] = arr
    return out
