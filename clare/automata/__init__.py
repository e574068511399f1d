"""The automaton IR and its algorithms (no torch, no external binaries).

- :mod:`~clare.automata.automaton`: the immutable IR (:class:`Automaton`, :class:`State`,
  :class:`Edge`), lowered to alphabet classes and an explicit table.
- :mod:`~clare.automata.guards`: the guard AST.
- :mod:`~clare.automata.table`: the explicit table form (:class:`Table`) for algorithms.
- :mod:`~clare.automata.minimize`: minimisation under an observation, by
  :mod:`~clare.automata.hopcroft` (plain Hopcroft, the reference) on small tables and
  :mod:`~clare.automata.minimize_fast` (the same partition vectorised) on large ones.
- :mod:`~clare.automata.canonical`: canonical form and content hash.
- :mod:`~clare.automata.equivalence`: equivalence / inclusion with shortest counterexamples.
- :mod:`~clare.automata.family`: a family of automata over shared events and states.
- :mod:`~clare.automata.io_json`, :mod:`~clare.automata.dot`, :mod:`~clare.automata.hoa`: IO.
"""

from clare.automata.automaton import Alphabet, Automaton, Edge, State

__all__ = ["Alphabet", "Automaton", "Edge", "State"]
