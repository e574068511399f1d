"""clare's public Hypothesis strategies, at the path the README documents
(``from clare.verify import strategies as cst``): a re-export of
:mod:`clare.automata.strategies`, their one implementation (torch-free, beside the DFA)."""

from clare.automata.strategies import *  # noqa: F403
from clare.automata.strategies import __all__  # noqa: F401
