"""Run an exported tracker bundle (``clare export``) on a robot: numpy and onnxruntime only.

Importing this package imports neither torch nor sentence-transformers (a test runs it in a
process where importing torch fails). See docs/export.md.
"""

from clare.runtime.bundle import Bundle, Step
from clare.runtime.manifest import FORMAT, BundleError, is_bundle

__all__ = ["FORMAT", "Bundle", "BundleError", "Step", "is_bundle"]
