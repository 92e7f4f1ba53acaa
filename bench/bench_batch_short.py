"""`retarget batch` on a library of many short clips, and where each clip's time goes.

    .venv/bin/python bench/bench_batch_short.py [--baseline-ref main] [--workers 1,2] [--min-clips 100]

Cuts every shared BVH clip that maps (../shared/mocap/bvh; its joint names resolve to a map) into
pieces of 2-4 s (lengths drawn with a fixed seed; a second pass from a shifted start when one pass
gives fewer than --min-clips), written to a temporary folder. Then, for this checkout and, with
--baseline-ref, for that git ref (`git archive` into a temporary folder, run from there), side by
side, both on the same pieces:
- one `retarget run` of a piece first (numba compiles or loads its kernels, untimed);
- `retarget batch --force -o OUT PIECES --workers N` as a fresh process for each N: wall time,
  frames/s, clips/s (spawn, imports, numba cache load and every clip included);
- the per-clip overhead, one process per ref: start an interpreter (`python -c pass`), import
  the batch worker (`retarget.batch.job`), and then every piece through `job.process_clip` (what
  a worker runs), with the library's own steps timed by wrapping them where the job and the
  pipeline call them: clip read (`load_clip`), model compile (`compile_mjcf`, `load_model`),
  maps, solve (`retarget_motion`), validate/write (`write_outputs`, `_validate`). The first clip
  is run twice: the difference is the one-off numba cache load of a fresh worker.
Figures are medians per clip in milliseconds (sum over clips for the totals). On a shared
machine compare the columns of one run, not runs of different days.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SHARED_BVH = REPO.parent / "shared" / "mocap" / "bvh"
PIECE_S = (2.0, 4.0)
SEED = 15

#: Runs inside a process whose sys.path starts with the checkout under test: per-clip step times.
PROBE = r"""
import json, sys, time, statistics
from pathlib import Path
t0 = time.perf_counter()
import retarget.batch.job as job_module
import_s = time.perf_counter() - t0
import retarget.pipeline as pipeline
from retarget.pipeline import RunOptions
steps = {"read": ["load_clip"], "compile": ["compile_mjcf", "load_model"],
         "maps": ["resolve_source_map", "load_target_map"], "solve": ["retarget_motion"],
         "write": ["write_outputs", "_validate"]}
spent = {}
def timed(step, fn):
    def wrapper(*a, **k):
        t = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            spent[step] = spent.get(step, 0.0) + time.perf_counter() - t
    return wrapper
for module in (pipeline, job_module, sys.modules.get("retarget.batch.targets")):
    for step, names in steps.items():
        for name in names:
            if module is not None and callable(getattr(module, name, None)):
                setattr(module, name, timed(step, getattr(module, name)))
pieces, out = json.loads(sys.argv[1]), Path(sys.argv[2])
rows = []
for i, piece in enumerate([pieces[0]] + pieces):
    name = f"p{i}"
    job = job_module.ClipJob(name=name, source=piece, outputs=(str(out / (name + ".npz")),), out_dir=str(out),
                             staging=str(out / ("stage-" + name)), options=RunOptions())
    spent.clear()
    t = time.perf_counter()
    record = job_module.process_clip(job)
    total = time.perf_counter() - t
    job_module.discard(job)
    rows.append(dict(spent, total=total, frames=record.get("frames", 0), status=record["status"]))
first, rows = rows[0], rows[1:]
print(json.dumps({"import_s": import_s, "first_extra_s": first["total"] - rows[0]["total"], "rows": rows}))
"""


def bvh_motion(path: Path) -> tuple[str, float, list[str]] | None:
    """(header up to and excluding "Frames:", frame time [s], frame lines) of a BVH file."""
    text = path.read_text(errors="replace").replace("\r\n", "\n")
    head, sep, motion = text.partition("\nMOTION\n")
    if not sep:
        return None
    lines = [line for line in motion.split("\n") if line.strip()]
    if len(lines) < 3 or not lines[0].startswith("Frames:") or not lines[1].startswith("Frame Time:"):
        return None
    return head + "\nMOTION\n", float(lines[1].split(":")[1]), lines[2:]


def maps(path: Path) -> bool:
    from retarget.errors import RetargetError
    from retarget.io import load_clip
    from retarget.jointmap import resolve_source_map

    try:
        resolve_source_map(load_clip(path).motion, None)
    except RetargetError:
        return False
    return True


def cut_pieces(out: Path, min_clips: int) -> list[str]:
    """Pieces of PIECE_S seconds of every mapping shared clip, written into `out`."""
    rng = random.Random(SEED)
    clips = []
    for path in sorted(SHARED_BVH.glob("*.bvh")):
        parsed = bvh_motion(path)
        if parsed and parsed[1] > 0 and len(parsed[2]) * parsed[1] >= PIECE_S[0] and maps(path):
            clips.append((path, *parsed))
    pieces: list[str] = []
    for shift in (0.0, 0.5, 0.25, 0.75):
        for path, head, dt, lines in clips:
            start = int(shift * PIECE_S[0] / dt)
            while True:
                n = int(rng.uniform(*PIECE_S) / dt)
                if start + n > len(lines):
                    break
                piece = out / f"{path.stem}_{len(pieces):04d}.bvh"
                piece.write_text(
                    head + f"Frames: {n}\nFrame Time: {dt:.8f}\n" + "\n".join(lines[start : start + n]) + "\n"
                )
                pieces.append(str(piece))
                start += n
        if len(pieces) >= min_clips:
            break
    return pieces


def checkout(ref: str) -> Path:
    """`git archive ref` unpacked in a folder of the temp dir named by its commit, with the CLI
    package under its installed name. The folder is kept, so that numba's cache (beside the
    sources) spares a second run of the same ref the half minute of compiling."""
    sha = subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", ref], check=True, capture_output=True, text=True
    ).stdout.strip()
    into = Path(tempfile.gettempdir()) / f"retarget-bench-{sha[:12]}"
    if (into / "retarget_cli").exists():
        return into
    into.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "-C", str(REPO), "archive", ref], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    (into / "retarget_cli").symlink_to("cli")
    return into


def env_for(root: Path) -> dict:
    return dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))


def warm_up(root: Path, piece: str, out: Path) -> None:
    """One `retarget run` of a piece: numba compiles (or loads) the kernels before any timing."""
    cmd = [
        sys.executable,
        "-c",
        "import sys; from retarget_cli.main import main; sys.exit(main())",
        "run",
        piece,
        "-o",
        str(out),
    ]
    subprocess.run(cmd, capture_output=True, env=env_for(root), cwd=root, check=True)


def run_batch_cli(root: Path, pieces_dir: Path, out: Path, workers: int) -> dict:
    cmd = [
        sys.executable,
        "-c",
        "import sys; from retarget_cli.main import main; sys.exit(main())",
        "batch",
        str(pieces_dir),
        "-o",
        str(out),
        "--force",
        "--workers",
        str(workers),
        "--json",
    ]
    started = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, env=env_for(root), cwd=root)
    wall = time.perf_counter() - started
    if done.returncode not in (0, 1, 2) or not done.stdout.strip():
        raise SystemExit(f"batch failed ({done.returncode}): {done.stderr[-2000:]}")
    records = json.loads(done.stdout)["clips"]
    ok = [r for r in records if r.get("status") in ("ok", "failed_validation")]
    frames = sum(r.get("frames", 0) for r in ok)
    return {
        "wall_s": wall,
        "clips": len(records),
        "ok": len(ok),
        "frames": frames,
        "frames_per_s": frames / wall,
        "clips_per_s": len(records) / wall,
    }


def probe(root: Path, pieces: list[str], out: Path) -> dict:
    spawn = []
    for _ in range(3):
        t = time.perf_counter()
        subprocess.run([sys.executable, "-c", "pass"], check=True)
        spawn.append(time.perf_counter() - t)
    out.mkdir(parents=True)
    done = subprocess.run(
        [sys.executable, "-c", PROBE, json.dumps(pieces), str(out)],
        capture_output=True,
        text=True,
        env=env_for(root),
        cwd=root,
    )
    if done.returncode != 0:
        raise SystemExit(f"probe failed: {done.stderr[-2000:]}")
    result = json.loads(done.stdout.strip().splitlines()[-1])
    result["spawn_s"] = sorted(spawn)[1]
    return result


def median(values: list[float]) -> float:
    values = sorted(values)
    n = len(values)
    return 0.0 if not n else values[n // 2] if n % 2 else 0.5 * (values[n // 2 - 1] + values[n // 2])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline-ref", default=None, help="git ref to run side by side (e.g. main)")
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    parser.add_argument("--min-clips", type=int, default=100, help="cut at least this many pieces")
    args = parser.parse_args()
    if not SHARED_BVH.is_dir():
        raise SystemExit(f"{SHARED_BVH} not found (../shared beside the checkout)")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        pieces_dir = tmp / "pieces"
        pieces_dir.mkdir()
        pieces = cut_pieces(pieces_dir, args.min_clips)
        frames = sum(int(Path(p).read_text().split("Frames:")[1].split()[0]) for p in pieces)
        print(
            f"{len(pieces)} pieces of {PIECE_S[0]:g}-{PIECE_S[1]:g} s ({frames} frames) from {SHARED_BVH}; "
            f"{os.cpu_count()} cores"
        )
        roots = {"this": REPO}
        if args.baseline_ref:
            roots[args.baseline_ref] = checkout(args.baseline_ref)
        names = list(roots)
        for i, name in enumerate(names):
            warm_up(roots[name], pieces[0], tmp / f"warm-{i}.npz")
        batch = {name: {} for name in names}
        for workers in (int(w) for w in args.workers.split(",")):
            for name in names:  # interleaved, so a drift of the machine hits both columns
                batch[name][workers] = run_batch_cli(
                    roots[name], pieces_dir, tmp / f"out-{len(batch[name])}-{workers}", workers
                )
        probes = {name: probe(roots[name], pieces, tmp / f"probe-{i}") for i, name in enumerate(names)}
        header = f"{'':34s}" + "".join(f"{name:>14s}" for name in names)
        print(header)
        for workers in batch[names[0]]:
            for key, unit in (("frames_per_s", "frames/s"), ("clips_per_s", "clips/s"), ("wall_s", "wall s")):
                print(
                    f"batch {workers} worker(s) {unit:<16s}" + "".join(f"{batch[n][workers][key]:14.2f}" for n in names)
                )
        print("per-clip overhead (median ms per clip; one-offs per worker in brackets)")
        rows = [
            ("worker spawn (interpreter) [once]", lambda p: 1000 * p["spawn_s"]),
            ("imports (retarget.batch.job) [once]", lambda p: 1000 * p["import_s"]),
            ("numba cache load (first clip) [once]", lambda p: 1000 * p["first_extra_s"]),
        ]
        for step in ("read", "compile", "maps", "solve", "write"):
            rows.append((f"{step}", lambda p, s=step: 1000 * median([r.get(s, 0.0) for r in p["rows"]])))
        rows.append(
            (
                "rest of process_clip",
                lambda p: (
                    1000
                    * median(
                        [
                            r["total"] - sum(r.get(s, 0.0) for s in ("read", "compile", "maps", "solve", "write"))
                            for r in p["rows"]
                        ]
                    )
                ),
            )
        )
        rows.append(("whole clip", lambda p: 1000 * median([r["total"] for r in p["rows"]])))
        rows.append(
            (
                "in-process frames/s (sum)",
                lambda p: sum(r["frames"] for r in p["rows"]) / sum(r["total"] for r in p["rows"]),
            )
        )
        for label, value in rows:
            print(f"{label:<34s}" + "".join(f"{value(probes[n]):14.1f}" for n in names))


if __name__ == "__main__":
    main()
