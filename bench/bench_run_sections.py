"""Where the time of one `retarget run` goes, section by section, this checkout beside a baseline.

    .venv/bin/python bench/bench_run_sections.py [CLIP] [--baseline-ref REF] [--repeat 3]

In one process per checkout (the baseline unpacked with `git archive`, as bench_batch_short.py
does): the imports of `retarget.pipeline`, the solver warm-up (numba cache load), then
`retarget_clip` on CLIP (default: the bundled sample) --repeat times, with the functions the
pipeline calls wrapped to sum their CPU time (`time.process_time`, so figures hold on a shared
machine better than wall time) and the solver's own passes separated (the main solve, the
re-solves of `ease_pelvis_conflicts` and `resolve_outliers`, the step limit); with the run as
`pipeline.STAGES`, each stage and the final report (and the report's parts). A section nested
in another is counted in both. Figures are the median over the repeats, in seconds of CPU.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_batch_short import REPO, checkout, env_for, median  # noqa: E402

PROBE = r"""
import json, sys, time
c0 = time.process_time()
import retarget.pipeline as P
import retarget.coherence as C
from retarget.warmup import warm_up_solver
c1 = time.process_time()
warm_up_solver(None)
c2 = time.process_time()
spent = {}
def wrap(module, name, label):
    fn = getattr(module, name, None)
    if fn is None:
        return
    def timed(*a, **k):
        c = time.process_time()
        try:
            return fn(*a, **k)
        finally:
            spent[label] = spent.get(label, 0.0) + time.process_time() - c
    setattr(module, name, timed)
for name in ["load_clip", "load_target", "scale_source", "forward_kinematics", "transfer_rotations", "tree_fk",
             "detect_feet_contacts", "plan_support", "effector_targets", "place_bases", "source_steps",
             "summarise", "geometry_figures", "centre_of_mass", "support_margins", "keep_balance"]:
    wrap(P, name, name)
wrap(P, "solve", "solve: main")
wrap(P, "ease_pelvis_conflicts", "solve: ease_pelvis_conflicts")
wrap(P, "resolve_outliers", "solve: resolve_outliers")
wrap(P, "limit_joint_steps", "solve: limit_joint_steps")
wrap(P, "resolve_source_map", "resolve_source_map")
report = getattr(P, "report", None)  # the stages' report module (the run's last step)
if report is not None and hasattr(report, "report"):
    for name in ["geometry_figures", "centre_of_mass", "support_margins", "summarise", "tree_fk"]:
        wrap(report, name, "report: " + name)
    wrap(report, "report", "stage: report")
if getattr(P, "STAGES", None) is not None:  # the run as a list of stages: time each stage
    def timed_stage(stage):
        label = "stage: " + stage.__name__
        def timed(run, state):
            c = time.process_time()
            try:
                return stage(run, state)
            finally:
                spent[label] = spent.get(label, 0.0) + time.process_time() - c
        return timed
    P.run_stages.__defaults__ = (tuple(timed_stage(s) for s in P.STAGES),)
clip = sys.argv[1] or None
runs = []
for _ in range(int(sys.argv[2])):
    spent.clear()
    c = time.process_time()
    out = P.retarget_clip(clip, P.RunOptions())
    runs.append(dict(spent, total=time.process_time() - c))
print(json.dumps({"import": c1 - c0, "warm_up": c2 - c1, "frames": int(out.result.qpos.shape[0]), "runs": runs}))
"""


def probe(root: Path, clip: str, repeat: int) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", PROBE, clip, str(repeat)], capture_output=True, text=True, env=env_for(root), cwd=root
    )
    if done.returncode != 0:
        raise SystemExit(f"probe failed in {root}: {done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("clip", nargs="?", default="", help="clip file (default: the bundled sample)")
    parser.add_argument("--baseline-ref", default=None, help="git ref to run beside this checkout (e.g. main)")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    clip = str(Path(args.clip).resolve()) if args.clip else ""
    roots = {"this": REPO}
    if args.baseline_ref:
        roots[args.baseline_ref] = checkout(args.baseline_ref)
    results = {name: probe(root, clip, args.repeat) for name, root in roots.items()}
    names = list(results)
    frames = results[names[0]]["frames"]
    print(f"{args.clip or 'bundled sample'}: {frames} frames; CPU seconds, median of {args.repeat} runs")
    print(f"{'':34s}" + "".join(f"{n:>12s}" for n in names) + ("   ratio" if len(names) == 2 else ""))
    labels = sorted(
        {k for r in results.values() for run in r["runs"] for k in run if k != "total"},
        key=lambda k: -median([run.get(k, 0.0) for run in results[names[-1]]["runs"]]),
    )
    rows = [
        ("imports (retarget.pipeline)", {n: results[n]["import"] for n in names}),
        ("solver warm-up (cache load)", {n: results[n]["warm_up"] for n in names}),
        ("retarget_clip (whole)", {n: median([run["total"] for run in results[n]["runs"]]) for n in names}),
    ]
    rows += [
        (label, {n: median([run.get(label, 0.0) for run in results[n]["runs"]]) for n in names}) for label in labels
    ]
    for label, values in rows:
        line = f"{label:34s}" + "".join(f"{values[n]:12.3f}" for n in names)
        if len(names) == 2 and values[names[1]] > 0:
            line += f"   {values[names[0]] / values[names[1]]:.2f}"
        print(line)
    whole = {n: median([run["total"] for run in results[n]["runs"]]) for n in names}
    print("frames/s (retarget_clip CPU)       " + "".join(f"{frames / whole[n]:12.0f}" for n in names))


if __name__ == "__main__":
    main()
