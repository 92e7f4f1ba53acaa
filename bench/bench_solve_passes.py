"""The solve passes of `retarget run`, this checkout against a baseline ref in the same process.

    .venv/bin/python bench/bench_solve_passes.py --baseline-ref REF [CLIP ...] [--repeat 5]

Runs `retarget_clip` once on each CLIP (default: the bundled sample and, when ../shared is
there, lafan_names_metres_momask_template.bvh) and records every IK problem the run solves (the
main solve, the re-solves of the coherence passes: `IKProblem.solve`; the step limit:
`IKProblem.solve_step_limited`). The baseline's package (`git archive REF`, as
bench_batch_short.py unpacks it) is imported a second time under another name, so the same
problems are solved by both solvers in one process, alternately (this, baseline, this, ...):
on a shared machine whose speed drifts, the ratio of each pair holds where timings of separate
processes do not. Prints, per clip and kind of pass, the median CPU seconds of each, the median
(min, max) of the pair ratios, and whether the two results are equal bit for bit.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import shutil
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_batch_short import REPO, SHARED_BVH, checkout, median  # noqa: E402

sys.path.insert(0, str(REPO))
import retarget.pipeline as pipeline  # noqa: E402
from retarget.ik import IKProblem  # noqa: E402
from retarget.warmup import warm_up_solver  # noqa: E402

BASELINE_PACKAGE = "retarget_baseline"


def record_problems(clip: str | None) -> list[tuple[str, IKProblem, tuple]]:
    """(kind, problem, extra args) of every solve of one `retarget_clip` run."""
    seen: list[tuple[str, IKProblem, tuple]] = []
    solve, limited = IKProblem.solve, IKProblem.solve_step_limited

    def solve_and_record(self):
        seen.append(("solve", self, ()))
        return solve(self)

    def limited_and_record(self, solved, allowed):
        seen.append(("solve_step_limited", self, (solved, allowed)))
        return limited(self, solved, allowed)

    IKProblem.solve, IKProblem.solve_step_limited = solve_and_record, limited_and_record  # type: ignore[method-assign]
    try:
        pipeline.retarget_clip(clip, pipeline.RunOptions())
    finally:
        IKProblem.solve, IKProblem.solve_step_limited = solve, limited  # type: ignore[method-assign]
    return seen


def import_baseline(ref: str):
    """The baseline's `retarget.ik`, imported as `retarget_baseline.ik` (it imports its own
    modules relatively). The copy stays beside the unpacked ref, with its numba cache."""
    root = checkout(ref)
    into = root / "as-baseline"
    if not (into / BASELINE_PACKAGE).exists():
        shutil.copytree(root / "retarget", into / BASELINE_PACKAGE, ignore=shutil.ignore_patterns("__pycache__"))
    sys.path.insert(0, str(into))
    return importlib.import_module(BASELINE_PACKAGE + ".ik")


def as_baseline(ik, problem: IKProblem):
    """The same problem as the baseline's `IKProblem` (its own Effector and SolverOptions)."""
    effectors = tuple(
        ik.Effector(**{f.name: getattr(e, f.name) for f in dataclasses.fields(e)}) for e in problem.effectors
    )
    options = {f.name: getattr(problem.options, f.name) for f in dataclasses.fields(problem.options)}
    for name in ("order", "bounce", "priority_mode"):
        options[name] = options[name].value
    fields = {f.name: getattr(problem, f.name) for f in dataclasses.fields(problem)}
    return ik.IKProblem(**dict(fields, effectors=effectors, options=ik.SolverOptions(**options)))


def run(problems: list, kind: str) -> tuple[float, list]:
    started = time.process_time()
    results = [getattr(p, kind)(*extra) for p, extra in problems]
    return time.process_time() - started, results


def equal(a, b) -> bool:
    if isinstance(a, tuple) and not hasattr(a, "_fields"):  # (IKResult, count) of the step limit
        return all(equal(x, y) for x, y in zip(a, b))
    if hasattr(a, "_fields"):
        return all(np.array_equal(x, y) for x, y in zip(a, b))
    return a == b


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("clips", nargs="*", help="clips (default: the bundled sample and a shared lafan clip)")
    parser.add_argument("--baseline-ref", required=True, help="git ref to compare against (e.g. main)")
    parser.add_argument("--repeat", type=int, default=5, help="pairs of runs per clip and kind")
    args = parser.parse_args()
    clips: list[str | None] = list(args.clips) or [None]
    lafan = SHARED_BVH / "lafan_names_metres_momask_template.bvh"
    if not args.clips and lafan.exists():
        clips.append(str(lafan))
    warm_up_solver(None)
    ik = import_baseline(args.baseline_ref)
    print(f"{'clip, passes':72s}{'this s':>9s}{args.baseline_ref + ' s':>12s}  ratio median (min, max)  equal")
    for clip in clips:
        recorded = record_problems(clip)
        for kind in ("solve", "solve_step_limited"):
            ours = [(p, extra) for k, p, extra in recorded if k == kind]
            if not ours:
                continue
            theirs = [(as_baseline(ik, p), extra) for p, extra in ours]
            _, first_ours = run(ours, kind)  # the baseline compiles its kernels here
            _, first_theirs = run(theirs, kind)
            same = all(equal(a, b) for a, b in zip(first_ours, first_theirs))
            pairs = [(run(ours, kind)[0], run(theirs, kind)[0]) for _ in range(args.repeat)]
            ratios = [a / b for a, b in pairs]
            frames = sum(p.num_frames for p, _ in ours)
            label = f"{Path(clip).stem if clip else 'bundled sample'}: {kind} x{len(ours)} ({frames} frames)"
            print(
                f"{label:72s}{median([a for a, _ in pairs]):9.3f}{median([b for _, b in pairs]):12.3f}"
                f"  {median(ratios):.3f} ({min(ratios):.3f}, {max(ratios):.3f})  {same}"
            )


if __name__ == "__main__":
    main()
