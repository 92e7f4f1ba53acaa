"""How the solver's allocation-free kernels are compiled (see `kernel` for why)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from numba import njit

F = TypeVar("F", bound=Callable)


def no_refcount(func: F) -> F:
    """`njit(cache=True)` without numba's runtime (`_nrt=False`, a private option): no increfs
    and decrefs of array arguments and views. The kernel may not allocate, nor call one that does."""
    return njit(cache=True, _nrt=False)(func)  # type: ignore[call-overload]
