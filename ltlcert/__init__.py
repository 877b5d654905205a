"""ltlcert: motion planning with LTL goals whose results can be checked.

Layers, each importing only the ones before it (see ``docs/design.md`` §1):
``ltl`` → ``automata`` → ``mdp`` → ``envs`` → ``rl`` → ``abstraction`` → ``certify``.
"""

from ltlcert.errors import LtlcertError

__version__ = "0.1.0"
__all__ = ["LtlcertError", "__version__"]
