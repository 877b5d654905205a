"""Registers ``ltlcert/Car-v0`` with gymnasium as soon as gymnasium is imported, so that
``gymnasium.make("ltlcert/Car-v0")`` and ``gymnasium.make_vec(...)`` work without
``import ltlcert``.

Gymnasium ≥ 1.0 loads no plugins: it dropped the ``gymnasium.envs`` entry-point group of
0.26–0.29 (``load_plugin_envs``). So the wheel installs ``ltlcert-gymnasium.pth`` into
site-packages, which imports this module when the interpreter starts. It imports neither
gymnasium nor numpy: it puts a finder on ``sys.meta_path`` that waits for
``gymnasium.envs.registration`` to be loaded and registers the ids right after it (the
entry points are strings, so nothing of ltlcert is imported until an env is made). It must
never break the interpreter's start, so any failure is silent (the worst case: ids not
registered, as without the plugin). An editable install (``pip install -e``) gets no
``.pth`` from setuptools: there ``import ltlcert`` (which calls :func:`install`) registers
the ids, so ``gymnasium.make("ltlcert:ltlcert/Car-v0")`` works in every install.
"""

from __future__ import annotations

import sys
from importlib.machinery import PathFinder

__all__ = ["ENV_ID", "register_envs", "install"]

ENV_ID = "ltlcert/Car-v0"
_ENTRY = "ltlcert.envs.gym:LtlcertCarEnv"
_VECTOR_ENTRY = "ltlcert.envs.gym:LtlcertCarVectorEnv"
_TARGET = "gymnasium.envs.registration"


def register_envs(registration) -> None:
    """Register the ids with ``gymnasium.envs.registration`` (idempotent)."""
    if ENV_ID not in registration.registry:
        registration.register(id=ENV_ID, entry_point=_ENTRY, vector_entry_point=_VECTOR_ENTRY)


class _AfterRegistration:
    """A meta-path finder that runs :func:`register_envs` once gymnasium's registration
    module has been executed, then removes itself."""

    def find_spec(self, name, path=None, target=None):
        if name != _TARGET:
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        spec = PathFinder.find_spec(name, path)
        loader = getattr(spec, "loader", None)
        if loader is None or not hasattr(loader, "exec_module"):
            return spec
        run = loader.exec_module

        def exec_module(module):
            run(module)
            try:
                register_envs(module)
            except Exception:   # noqa: BLE001 — never break `import gymnasium`
                pass

        loader.exec_module = exec_module
        return spec


def install() -> None:
    """Register now if gymnasium is loaded, else when it is."""
    try:
        if _TARGET in sys.modules:
            register_envs(sys.modules[_TARGET])
        elif not any(isinstance(f, _AfterRegistration) for f in sys.meta_path):
            sys.meta_path.insert(0, _AfterRegistration())
    except Exception:   # noqa: BLE001 — runs at interpreter start
        pass


install()
