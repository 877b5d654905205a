"""One thread for torch and for numpy's BLAS, set by the process itself.

On a shared machine the thread pools of torch and OpenBLAS spin against other processes
(13× slower measured on 2 busy cores); certification is vectorised over sets anyway.
``OPENBLAS_NUM_THREADS`` only acts before numpy is imported, so the BLAS libraries already
loaded (numpy's and scipy's bundled OpenBLAS) are told through their own
``*openblas_set_num_threads*`` entry points.
"""

from __future__ import annotations

import ctypes

__all__ = ["single_thread", "blas_threads"]

_SETTERS = ("openblas_set_num_threads", "openblas_set_num_threads64_",
            "scipy_openblas_set_num_threads", "scipy_openblas_set_num_threads64_")
_GETTERS = tuple(s.replace("set", "get") for s in _SETTERS)


def _loaded_blas() -> list[ctypes.CDLL]:
    libs = []
    try:
        with open("/proc/self/maps", encoding="utf-8") as f:
            paths = {line.split()[-1] for line in f if "openblas" in line.lower()}
    except OSError:
        return libs
    for path in sorted(paths):
        try:
            libs.append(ctypes.CDLL(path))
        except OSError:
            continue
    return libs


def blas_threads() -> list[int]:
    """The thread count of every OpenBLAS loaded in this process."""
    out = []
    for lib in _loaded_blas():
        for name in _GETTERS:
            fn = getattr(lib, name, None)
            if fn is not None:
                out.append(int(fn()))
                break
    return out


def single_thread() -> None:
    """torch and every loaded OpenBLAS on one thread."""
    import numpy  # noqa: F401  (loads numpy's BLAS, so that it is found below)
    import torch

    torch.set_num_threads(1)
    for lib in _loaded_blas():
        for name in _SETTERS:
            fn = getattr(lib, name, None)
            if fn is not None:
                fn(ctypes.c_int(1))
                break
