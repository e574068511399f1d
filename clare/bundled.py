"""The data files clare ships inside the package: the DSL reference and the bundled examples.

In a source checkout ``clare/_data`` links to ``docs/dsl.md`` and ``examples/``; a wheel carries
copies (``tool.setuptools.package-data``), so an installed clare reads the same files without the
checkout. Everything clare reads at run time is found through here, never relative to the
repository.
"""

from __future__ import annotations

from pathlib import Path

_ROOT = Path(__file__).resolve().parent / "_data"


def data_path(*parts: str) -> Path:
    """The bundled file or folder ``parts`` (``data_path("examples", "tasks")``)."""
    return _ROOT.joinpath(*parts)


#: docs/dsl.md, the language reference the LLM prompt quotes.
DSL_DOC = data_path("dsl.md")
#: examples/: tasks, environments, paraphrase sets and recorded transcripts.
EXAMPLES = data_path("examples")
