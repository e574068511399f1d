"""Export a distilled model as a bundle that runs without torch (``clare export``, docs/export.md).

:mod:`clare.export.graphs` writes the ONNX graphs, :mod:`clare.export.parity` checks them against
the torch model, :mod:`clare.export.bundle` writes the bundle; :mod:`clare.runtime` runs it.
"""

from clare.export.bundle import ExportError, export
from clare.export.parity import ParityConfig, ParityResult

__all__ = ["ExportError", "ParityConfig", "ParityResult", "export"]
