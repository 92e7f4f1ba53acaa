"""Python's garbage collector in the `retarget` command's own process (`main.entry`).

Before its first clip a run imports numpy, scipy, numba and MuJoCo and loads the solver's
kernels: about 190,000 container objects that live until the process ends, and almost no
garbage (a whole `retarget run` of the bundled sample collects about 1,200 objects). Every full
collection walks all of them, about 80 ms of CPU each: a few run while the imports and the
warm-up make them, and the interpreter runs a few more as it exits, 0.3-0.5 s of a 2.9 s run in
all (bench/README.md, "Start-up and exit"). So in its own process the command imports with the
collector off, then freezes (`gc.freeze`) what the imports left, and after the solver's warm-up
what that left: frozen objects are left out of every later collection (reference counting still
frees them; the interpreter still flushes and closes everything at exit). Garbage made later is
collected as always.

When another program calls `main` in its own process (the tests, scripts), nothing here touches
its collector: freezing there would keep that program's pending garbage for good.
"""

from __future__ import annotations

import gc

_own_process = False


def own_process() -> None:
    """The process is the command's own (`main.entry`): the collector is off until the
    command's modules are imported (`imports_done`)."""
    global _own_process
    _own_process = True
    gc.disable()


def imports_done() -> None:
    """The command's modules are imported (`main.main`, after parsing): freeze what they left
    and collect again from here."""
    if _own_process:
        gc.freeze()
        gc.enable()


def warmed_up() -> None:
    """The solver's kernels are loaded (`run`, `cleanup`): freeze what the warm-up left (numba's
    dispatchers, types and code libraries, about 50,000 objects), with the clip and the model
    read before it."""
    if _own_process:
        gc.freeze()
