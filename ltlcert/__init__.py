"""ltlcert: motion planning with LTL goals whose results can be checked.

Layers, each importing only the ones before it (see ``docs/design.md`` §1):
``ltl`` → ``automata`` → ``mdp`` → ``envs`` → ``rl`` → ``abstraction`` → ``certify`` →
``verify`` → ``reproduce``.

The names below are the Python API (``docs/api.md``). They are imported on first use, so
``import ltlcert`` loads neither numpy nor torch. Importing ltlcert also registers the
gymnasium environment ``ltlcert/Car-v0`` as soon as gymnasium is loaded, so that
``gymnasium.make("ltlcert:ltlcert/Car-v0")`` works in any install.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from ltlcert import _gym_plugin
from ltlcert.errors import LtlcertError

__version__ = "0.1.0"

#: Public name → the module that defines it.
_API = {
    "parse": "ltlcert.ltl.parser",
    "to_string": "ltlcert.ltl.printer",
    "translate": "ltlcert.automata.translate",
    "annotate": "ltlcert.automata.annotate",
    "to_hoa": "ltlcert.automata.hoa",
    "from_hoa": "ltlcert.automata.hoa",
    "FiniteMDP": "ltlcert.mdp.model",
    "read_drn": "ltlcert.mdp.drn",
    "write_drn": "ltlcert.mdp.drn",
    "pmax": "ltlcert.mdp.checking",
    "solve_discounted": "ltlcert.mdp.solve",
    "load_config": "ltlcert.config",
    "build_task": "ltlcert.config",
    "ProductEnv": "ltlcert.envs.product_env",
    "Workspace": "ltlcert.envs.workspace",
    "initial_states": "ltlcert.envs.workspace",
    "train": "ltlcert.rl.train",
    "load_agent": "ltlcert.rl.train",
    "evaluate": "ltlcert.rl.evaluate",
    "abstract_car": "ltlcert.abstraction.grid",
    "certify_controller": "ltlcert.verify.refine",
}

__all__ = ["LtlcertError", "__version__", *_API]

if TYPE_CHECKING:   # for type checkers and IDEs; at run time the names load lazily
    from ltlcert.abstraction.grid import abstract_car
    from ltlcert.automata.annotate import annotate
    from ltlcert.automata.hoa import from_hoa, to_hoa
    from ltlcert.automata.translate import translate
    from ltlcert.config import build_task, load_config
    from ltlcert.envs.product_env import ProductEnv
    from ltlcert.envs.workspace import Workspace, initial_states
    from ltlcert.ltl.parser import parse
    from ltlcert.ltl.printer import to_string
    from ltlcert.mdp.checking import pmax
    from ltlcert.mdp.drn import read_drn, write_drn
    from ltlcert.mdp.model import FiniteMDP
    from ltlcert.mdp.solve import solve_discounted
    from ltlcert.rl.evaluate import evaluate
    from ltlcert.rl.train import load_agent, train
    from ltlcert.verify.refine import certify_controller


def __getattr__(name: str) -> Any:
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'ltlcert' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))


_gym_plugin.install()
