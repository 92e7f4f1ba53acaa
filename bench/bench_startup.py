"""`retarget run` as a whole process, here and at a baseline ref, in turn: where its CPU goes.

    .venv/bin/python bench/bench_startup.py [--baseline-ref main] [--runs 7] [CLIP] [--run-args '-o X.bvh']

Runs the `retarget` command in this checkout and in the baseline (unpacked with `git archive`,
as bench_batch_short.py does; its numba cache is kept there), one warm-up run each and then A B
A B ..., each a fresh interpreter writing `-o X.npz` (default: the bundled sample). Each run's
CPU (user + system) and peak memory come from the kernel's accounting of the finished process
(os.wait4); inside it the process's own CPU clock (getrusage) marks the phases: interpreter
start, imports, parsing and reading the clip, the model and the maps, the solver's warm-up
(numba's cache load), the pipeline's stages, the output write, and the exit (what the whole
process took after `main` returned: module teardown, collections, freeing). Prints the medians
of each phase and of the whole process, and the median, minimum and maximum of the pair ratios
(this / baseline): on a shared machine the ratios of pairs hold when the machine's speed drifts
between runs, the absolute times do not.

Both checkouts run with the environment as it is: with PYTHONDONTWRITEBYTECODE=1 every process
compiles the package's own sources again (about 0.13 s of the imports; by default Python writes
them to __pycache__ once).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_batch_short import REPO, checkout, env_for, median  # noqa: E402

#: The child: what the console script runs (`retarget_cli.main.entry`: `collector.own_process()`
#: then `main()`; a checkout without `entry`: `main()`), with the phases marked on its CPU clock.
PROBE = r"""
import json, os, resource, sys
def cpu():
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime
marks = {"start": cpu()}
import retarget_cli.main as cli  # as the console script does, before it calls `entry`
if hasattr(cli, "entry"):  # (not `import collector`: a checkout without it would find this one's)
    cli.collector.own_process()
import retarget_cli.run_cmd as run_cmd
import retarget.deliver as deliver
marks["imports"] = cpu()
def marked(module, name):
    inner = getattr(module, name)
    def wrapper(*args, **kwargs):
        marks[name + "<"] = cpu()
        try:
            return inner(*args, **kwargs)
        finally:
            marks[name + ">"] = cpu()
    setattr(module, name, wrapper)
marked(run_cmd, "warm_up_solver")
marked(deliver, "retarget_clip")
marked(deliver, "write_outputs")
code = cli.main(sys.argv[1:])
marks["end"] = cpu()
os.write(2, ("PHASES " + json.dumps(marks) + "\n").encode())
sys.exit(code)
"""

PHASES = (
    "interpreter start",
    "imports",
    "parse, clip, model, maps",
    "warm-up (numba cache load)",
    "pipeline stages",
    "output write (NPZ)",
    "exit",
    "whole process",
)


def one_run(root: Path, argv: list[str]) -> dict[str, float]:
    """CPU seconds of each phase of one `retarget` process run from `root`, and its peak MiB."""
    process = subprocess.Popen(
        [sys.executable, "-c", PROBE, *argv],
        env=env_for(root),
        cwd=root,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    assert process.stderr is not None
    stderr = process.stderr.read().decode()
    _, status, usage = os.wait4(process.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"retarget failed in {root}: {stderr[-2000:]}")
    m = json.loads(next(line for line in stderr.splitlines() if line.startswith("PHASES "))[7:])
    total = usage.ru_utime + usage.ru_stime
    figures = (
        m["start"],
        m["imports"] - m["start"],
        m["warm_up_solver<"] - m["imports"],
        m["warm_up_solver>"] - m["warm_up_solver<"],
        m["retarget_clip>"] - m["warm_up_solver>"],
        m["write_outputs>"] - m["write_outputs<"],
        total - m["end"],
        total,
    )
    return dict(zip(PHASES, figures)) | {"peak MiB": usage.ru_maxrss / 1024.0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("clip", nargs="?", default="", help="clip file (default: the bundled sample)")
    parser.add_argument("--baseline-ref", default="main")
    parser.add_argument("--runs", type=int, default=7, help="counted runs of each checkout")
    parser.add_argument("--run-args", default="", help="more words for `retarget run` (split as a shell does)")
    args = parser.parse_args()
    roots = {"this": REPO, args.baseline_ref: checkout(args.baseline_ref)}
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in roots}
    with tempfile.TemporaryDirectory() as tmp:
        argv = ["run"] + ([str(Path(args.clip).resolve())] if args.clip else []) + shlex.split(args.run_args)
        argv += ["-o", str(Path(tmp) / "out.npz")]
        for root in roots.values():
            one_run(root, argv)  # warm-up: numba loads (or compiles) its kernels, the OS caches the files
        for _ in range(args.runs):
            for name, root in roots.items():
                runs[name].append(one_run(root, argv))
    this, base = runs["this"], runs[args.baseline_ref]
    print(f"CPU seconds, median of {args.runs} runs each, in turn")
    print(f"{'phase':28s} {'this':>7s} {args.baseline_ref:>12s}")
    for phase in (*PHASES, "peak MiB"):
        print(f"{phase:28s} {median([r[phase] for r in this]):7.3f} {median([r[phase] for r in base]):12.3f}")
    ratios = sorted(a["whole process"] / b["whole process"] for a, b in zip(this, base))
    print(
        f"whole process, ratio of pairs this/{args.baseline_ref}: median {median(ratios):.3f} "
        f"(min {ratios[0]:.3f}, max {ratios[-1]:.3f})"
    )


if __name__ == "__main__":
    main()
