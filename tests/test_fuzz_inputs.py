"""Fuzz of bad inputs through the CLI: seeded mutations of real files, each refused in one line.

Every case goes through `retarget_cli.main.main([...])` (a FIFO and a full disk through a child
process, which a hang or a kernel limit needs) and must give: exit code 2 (3 for a write the
system refuses), exactly one line on stderr that names the file, no traceback, nothing on
stdout, and no output file left behind. The generators mutate the bundled CMU sample and the
files of tests/data, cut to a few frames so that the whole module runs in seconds.
"""

from __future__ import annotations

import json
import os
import random
import re
import resource
import signal
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from retarget_cli.main import main

from retarget.resources import sample_path

DATA = Path(__file__).resolve().parent / "data"
SEED = 20261215
CASES_PER_GENERATOR = 3


# --- helpers ----------------------------------------------------------------------------------


def cut_bvh(text: str, frames: int) -> str:
    """The clip's first `frames` frames (the hierarchy unchanged)."""
    head, motion = re.split(r"^\s*MOTION\s*$", text, maxsplit=1, flags=re.M)
    lines = [line for line in motion.splitlines() if line.strip()]
    rows = lines[2 : 2 + frames]
    return f"{head.rstrip()}\nMOTION\nFrames: {len(rows)}\n{lines[1].strip()}\n" + "\n".join(rows) + "\n"


BVH_BASES = {
    "cmu_sample": lambda: cut_bvh(sample_path().read_text(), 4),
    "mixamo": lambda: cut_bvh((DATA / "mixamo_free_lf.bvh").read_text(), 3),
    "biovision": lambda: (DATA / "biovision_2frames.bvh").read_text(),
    "tiny_crlf": lambda: (DATA / "tiny_2joint_crlf.bvh").read_bytes().decode(),
}
MCAP_BASES = ("mixamo_free_frametransforms.mcap", "tiny_2joint_frametransforms_json.mcap")


def refused(capsys, argv: list[str], named: Path, folder: Path, code: int = 2) -> str:
    """Run the CLI; assert the one-line refusal naming `named` and that `folder` holds no new
    file. Returns the message."""
    before = sorted(p.name for p in folder.iterdir())
    assert main(argv) == code
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"retarget {argv[0]}: error: ") and str(named) in lines[0], lines[0]
    assert "Traceback" not in err and out == ""
    assert sorted(p.name for p in folder.iterdir()) == before
    return lines[0]


def accepted(capsys, argv: list[str]) -> str:
    assert main(argv) == 0
    out, err = capsys.readouterr()
    assert err == ""
    return out


def run_refuses(capsys, tmp_path: Path, path: Path) -> str:
    """`run CLIP -o OUT.npz` and `inspect CLIP` both refuse `path`; returns the message."""
    out_dir = tmp_path / "out"
    out_dir.mkdir(exist_ok=True)
    message = refused(capsys, ["run", str(path), "-o", str(out_dir / "result.npz")], path, out_dir)
    assert refused(capsys, ["inspect", str(path)], path, out_dir) == message.replace(
        "retarget run:", "retarget inspect:"
    )
    return message


# --- BVH: seeded mutations of real clips --------------------------------------------------------


def _replace_nth(rng: random.Random, text: str, pattern: str, make) -> str:
    found = list(re.finditer(pattern, text, flags=re.M))
    assert found, pattern
    match = rng.choice(found)
    return text[: match.start()] + make(match) + text[match.end() :]


def _motion_span(text: str) -> int:
    return text.index("Frame Time")


def non_ascii_channel_count(rng, text):
    digit = rng.choice("³²¹٣３")  # str.isdigit says yes to all of them
    return _replace_nth(rng, text, r"CHANNELS\s+\d", lambda m: f"CHANNELS {digit}"), "channel count 0..6"


def non_ascii_frame_count(rng, text):
    digit = rng.choice("²³٤")
    return re.sub(r"Frames:\s*\d+", f"Frames: {digit}", text, count=1), "whole number of frames"


def absurd_motion_value(rng, text):
    value = rng.choice(["1e308", "-1e308", "1e10", "-3e9", "nan", "inf", "-inf", "1e400"])
    start = text.index("\n", _motion_span(text)) + 1
    head, rows = text[:start], text[start:]
    rows = _replace_nth(rng, rows, r"-?\d+(\.\d+)?(e-?\d+)?", lambda m: value)
    return head + rows, "motion value"


def absurd_frame_time(rng, text):
    value = rng.choice(["1e-12", "5e-324", "0", "-0.0083", "1e9", "nan", "1e-300", "0x10"])
    return re.sub(r"Frame Time:\s*\S+", f"Frame Time: {value}", text, count=1), "Frame Time"


def absurd_offset(rng, text):
    value = rng.choice(["1e300", "-1e12", "nan", "inf"])
    return _replace_nth(rng, text, r"OFFSET\s+\S+", lambda m: f"OFFSET {value}"), "OFFSET"


def truncated(rng, text):
    lines = text.rstrip().splitlines()
    return "\n".join(lines[: rng.randrange(1, len(lines))]) + "\n", ""


def dropped_brace(rng, text):
    return _replace_nth(rng, text, r"^\s*[{}]\s*$", lambda m: ""), "'"


def duplicate_joint(rng, text):
    names = re.findall(r"^\s*(?:ROOT|JOINT)\s+(\S+)", text, flags=re.M)
    other = rng.choice(names[1:])  # a JOINT renamed to another joint's name
    first = rng.choice([n for n in names if n != other])
    return re.sub(
        rf"(JOINT\s+){re.escape(other)}(\s)", lambda m: m.group(1) + first + m.group(2), text, count=1
    ), "duplicate joint name"


def unknown_channel(rng, text):
    return _replace_nth(
        rng, text, r"[XYZ]rotation", lambda m: rng.choice(["Wrotation", "Xrot", "rotation"])
    ), "unknown channel"


def extra_value(rng, text):
    start = text.index("\n", _motion_span(text)) + 1
    rows = text[start:].splitlines()
    k = rng.randrange(len(rows))
    rows[k] += " 0.5"
    return text[:start] + "\n".join(rows) + "\n", "values per motion line"


def binary_garbage(rng, text):
    at = rng.randrange(len(text))
    return text[:at] + "\x00\x01\x02" * 40 + text[at:], "binary data"


BVH_MUTATIONS = [
    non_ascii_channel_count,
    non_ascii_frame_count,
    absurd_motion_value,
    absurd_frame_time,
    absurd_offset,
    truncated,
    dropped_brace,
    duplicate_joint,
    unknown_channel,
    extra_value,
    binary_garbage,
]


@pytest.mark.parametrize("base", sorted(BVH_BASES))
@pytest.mark.parametrize("mutate", BVH_MUTATIONS, ids=lambda f: f.__name__)
def test_mutated_bvh_is_refused_in_one_line(capsys, tmp_path, base, mutate):
    good = BVH_BASES[base]()
    rng = random.Random(f"{SEED}-{base}-{mutate.__name__}")
    for k in range(CASES_PER_GENERATOR):
        text, expected = mutate(rng, good)
        assert text != good
        path = tmp_path / f"{mutate.__name__}_{k}.bvh"
        path.write_bytes(text.encode("utf-8"))
        message = run_refuses(capsys, tmp_path, path)
        assert expected in message
        if "line" not in message and expected not in ("binary data",):
            assert re.search(rf"{re.escape(str(path))}:\d+: ", message), message  # the line is named


@pytest.mark.parametrize("base", sorted(BVH_BASES))
def test_the_unmutated_bases_and_a_bom_are_accepted(capsys, tmp_path, base):
    text = BVH_BASES[base]()
    frames = int(re.search(r"Frames:\s*(\d+)", text).group(1))
    for name, data in (("plain", text.encode()), ("bom", b"\xef\xbb\xbf" + text.encode())):
        path = tmp_path / f"{name}.bvh"
        path.write_bytes(data)
        assert json.loads(accepted(capsys, ["inspect", str(path), "--json"]))["frames"] == frames


def test_a_2000_deep_chain_is_read_without_recursion(capsys, tmp_path):
    depth = 2000
    body = "".join(f"JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n" for i in range(depth))
    text = (
        "HIERARCHY\nROOT base\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
        f"Yrotation\n{body}End Site\n{{\nOFFSET 0 1 0\n}}\n" + "}\n" * depth + "}\nMOTION\nFrames: 1\n"
        "Frame Time: 0.01\n" + " ".join(["0"] * (6 + 3 * depth)) + "\n"
    )
    path = tmp_path / "deep.bvh"
    path.write_text(text)
    info = json.loads(accepted(capsys, ["inspect", str(path), "--json"]))
    assert info["joints"] == depth + 1 and info["end_sites"] == 1
    assert info["hierarchy"][-1] == {"name": f"j{depth - 1}_end", "parent": f"j{depth - 1}", "end_site": True}


# --- non-regular files: refused without opening (a FIFO would block forever) ---------------------


def _main_in_time(argv: list[str], seconds: float = 30.0) -> int:
    """`main(argv)` in a daemon thread: a hang fails the test instead of stopping the suite."""
    codes: list[int] = []
    worker = threading.Thread(target=lambda: codes.append(main(argv)), daemon=True)
    worker.start()
    worker.join(seconds)
    assert not worker.is_alive(), f"retarget {' '.join(argv)} hung"
    return codes[0]


@pytest.mark.parametrize(
    "suffix, command",
    [(".bvh", "inspect"), (".mcap", "inspect"), (".bvh", "run"), (".npz", "validate"), (".bvh", "cleanup")],
)
def test_a_fifo_is_refused_at_once(capsys, tmp_path, suffix, command):
    fifo = tmp_path / f"pipe{suffix}"
    os.mkfifo(fifo)
    argv = [command, str(fifo)] + (["-o", str(tmp_path / "out.bvh")] if command == "cleanup" else [])
    try:
        assert _main_in_time(argv) == 2
    finally:
        os.close(os.open(fifo, os.O_RDONLY | os.O_NONBLOCK))  # would release a reader stuck on it
    out, err = capsys.readouterr()
    assert err.splitlines() == [f"retarget {command}: error: {fifo}: a FIFO (named pipe), expected a regular file"]
    assert out == "" and sorted(p.name for p in tmp_path.iterdir()) == [fifo.name]


@pytest.mark.parametrize("suffix", [".bvh", ".mcap"])
def test_a_folder_and_a_device_are_refused(capsys, tmp_path, suffix):
    folder = tmp_path / f"clip{suffix}"
    folder.mkdir()
    assert "a folder, expected a regular file" in run_refuses(capsys, tmp_path, folder)
    refused(capsys, ["inspect", "/dev/null"], Path("/dev/null"), tmp_path)  # no .bvh/.mcap: unknown extension


# --- MCAP: byte-level damage and message-level mutations of real files ---------------------------


@pytest.mark.parametrize("name", MCAP_BASES)
def test_a_cut_mcap_is_refused_as_truncated(capsys, tmp_path, name):
    data = (DATA / name).read_bytes()
    rng = random.Random(f"{SEED}-cut-{name}")
    # near the footer (where the message used to be "unpack requires a buffer") and anywhere
    cuts = [len(data) - rng.randrange(1, 64) for _ in range(4)] + [rng.randrange(16, len(data)) for _ in range(4)]
    for k, cut in enumerate(cuts):
        path = tmp_path / f"cut_{k}.mcap"
        path.write_bytes(data[:cut])
        message = run_refuses(capsys, tmp_path, path)
        assert f"truncated MCAP: the file ends at byte {cut} inside a record" in message


@pytest.mark.parametrize("name", MCAP_BASES)
def test_flipped_bits_are_refused_in_one_line_or_harmless(capsys, tmp_path, name):
    data = (DATA / name).read_bytes()
    rng = random.Random(f"{SEED}-flip-{name}")
    refusals = 0
    for k in range(12):
        damaged = bytearray(data)
        at = rng.randrange(len(damaged))
        damaged[at] ^= 1 << rng.randrange(8)
        path = tmp_path / f"flip_{k}.mcap"
        path.write_bytes(bytes(damaged))
        code = main(["inspect", str(path)])
        out, err = capsys.readouterr()
        assert code in (0, 2) and "Traceback" not in err
        if code == 2:  # a bit in a string or the unchecked summary may be harmless
            refusals += 1
            assert len(err.splitlines()) == 1 and str(path) in err and out == ""
    assert refusals >= 6  # most bits lie in CRC-checked chunks


def _json_messages() -> tuple[bytes, list[tuple[int, dict]]]:
    """Schema and (log time, message) of the JSON fixture."""
    with open(DATA / "tiny_2joint_frametransforms_json.mcap", "rb") as handle:
        reader = make_reader(handle)
        out, schema = [], None
        for sch, _, message in reader.iter_messages():
            schema = sch.data
            out.append((message.log_time, json.loads(message.data)))
    return schema, out


def _write_json_mcap(path: Path, schema: bytes, messages: list[tuple[int, dict]], raw: bool = False) -> None:
    with open(path, "wb") as handle:
        writer = McapWriter(handle, compression=CompressionType.NONE)
        writer.start(profile="", library="test_fuzz_inputs")
        schema_id = writer.register_schema("foxglove.FrameTransforms", "jsonschema", schema)
        channel = writer.register_channel("/tf", "json", schema_id)
        for time_ns, payload in messages:
            data = payload.encode() if raw else json.dumps(payload).encode()
            writer.add_message(channel, log_time=time_ns, publish_time=time_ns % 2**64, data=data)
        writer.finish()


def _a_transform(rng: random.Random, messages: list[tuple[int, dict]]) -> dict:
    _, message = rng.choice(messages)
    return rng.choice(message["transforms"])


def huge_json_integer(rng, messages):
    _a_transform(rng, messages)["translation"][rng.choice("xyz")] = int("9" * 400)
    return "400 digits"


def huge_translation(rng, messages):
    _a_transform(rng, messages)["translation"][rng.choice("xyz")] = rng.choice([1e300, -1e300, 2e9])
    return "is not a finite number within"


def nan_translation(rng, messages):
    _a_transform(rng, messages)["translation"]["x"] = rng.choice([float("nan"), float("inf")])
    return "is not a finite number within"


def huge_quaternion(rng, messages):
    rotation = _a_transform(rng, messages)["rotation"]
    factor = rng.choice([1e300, 1e-300, 1e6, 3.0])
    for key in "xyzw":
        rotation[key] *= factor
    return "expected a unit quaternion"


def one_timestamp(rng, messages):
    stamp = rng.choice([0, 123_456_789, 2**63 + 5])
    messages[:] = [(stamp, m) for _, m in messages]
    return "share one log time"


def nanosecond_steps(rng, messages):
    messages[:] = [(k * rng.choice([1, 7, 999]), m) for k, (_, m) in enumerate(messages)]
    return "outside 0.0167 to 100000 fps"


def string_in_translation(rng, messages):
    _a_transform(rng, messages)["translation"]["y"] = "0.5"
    return "non-numeric"


def missing_frame_id(rng, messages):
    del _a_transform(rng, messages)["child_frame_id"]
    return "cannot be decoded"


MCAP_MUTATIONS = [
    huge_json_integer,
    huge_translation,
    nan_translation,
    huge_quaternion,
    one_timestamp,
    nanosecond_steps,
    string_in_translation,
    missing_frame_id,
]


@pytest.mark.parametrize("mutate", MCAP_MUTATIONS, ids=lambda f: f.__name__)
def test_mutated_mcap_messages_are_refused_in_one_line(capsys, tmp_path, mutate):
    schema, good = _json_messages()
    rng = random.Random(f"{SEED}-{mutate.__name__}")
    for k in range(CASES_PER_GENERATOR):
        messages = json.loads(json.dumps(good))
        expected = mutate(rng, messages)
        path = tmp_path / f"{mutate.__name__}_{k}.mcap"
        _write_json_mcap(path, schema, messages)
        assert expected in run_refuses(capsys, tmp_path, path)


def test_log_times_past_2_63_are_read_as_the_same_clip(capsys, tmp_path):
    """MCAP log times are unsigned 64-bit: a clip starting at 2^63 + 1 ns is the same clip."""
    schema, good = _json_messages()
    shifted = [(t + 2**63 + 1, m) for t, m in good]
    path, reference = tmp_path / "late.mcap", tmp_path / "early.mcap"
    _write_json_mcap(path, schema, shifted)
    _write_json_mcap(reference, schema, good)
    late = json.loads(accepted(capsys, ["inspect", str(path), "--json"]))
    early = json.loads(accepted(capsys, ["inspect", str(reference), "--json"]))
    assert {k: v for k, v in late.items() if k != "clip"} == {k: v for k, v in early.items() if k != "clip"}


def test_inspect_takes_the_topic_like_run(capsys, tmp_path):
    source = DATA / "tiny_2joint_frametransforms_json.mcap"
    info = json.loads(accepted(capsys, ["inspect", str(source), "--topic", "/tf", "--json"]))
    assert info["frames"] == 2
    message = refused(capsys, ["inspect", str(source), "--topic", "/nope"], source, tmp_path)
    assert "no topic '/nope'; topics found: /tf" in message


# --- NPZ files that are not a result ------------------------------------------------------------


@pytest.fixture(scope="module")
def result_npz(tmp_path_factory) -> Path:
    """A real result: the bundled sample cut to 12 frames, run onto the bundled humanoid."""
    folder = tmp_path_factory.mktemp("result")
    clip = folder / "cut.bvh"
    clip.write_text(cut_bvh(sample_path().read_text(), 12))
    out = folder / "cut.npz"
    assert main(["run", str(clip), "-o", str(out), "--json"]) == 0
    return out


def _arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def _npz_cases(rng: random.Random, arrays: dict[str, np.ndarray]):
    """(label, arrays or raw bytes, the key the message must name) for each kind of damage."""
    pick = lambda keys: rng.choice(keys)  # noqa: E731
    key = pick(["qpos", "body_pos", "contacts", "support", "effector_error"])
    yield "missing key", {k: v for k, v in arrays.items() if k != key}, key
    key = pick(["body_pos", "body_quat", "effector_error", "effector_targets", "source_pos"])
    yield "wrong shape", {**arrays, key: arrays[key][..., :-1]}, key
    key = pick(["qpos", "body_pos", "effector_error"])
    yield "strings", {**arrays, key: arrays[key].astype(str)}, key
    key = pick(["qpos", "body_pos", "contacts", "joint_names"])
    yield "0-d array", {**arrays, key: np.array(arrays[key].flat[0])}, key
    fps = pick([1e-300, 0.0, -30.0, float("nan"), float("inf"), 1e12])
    yield "fps", {**arrays, "fps": np.float64(fps)}, "fps"
    yield "bad info_json", {**arrays, "info_json": np.array(pick(["{not json", "[1, 2]", ""]))}, "info_json"
    contacts = arrays["contacts"].astype(float)
    contacts[rng.randrange(len(contacts)), rng.randrange(2)] = float("nan")
    yield "NaN contacts", {**arrays, "contacts": contacts}, "contacts"
    qpos = arrays["qpos"].copy()
    qpos[rng.randrange(qpos.shape[0]), rng.randrange(qpos.shape[1])] = pick([float("nan"), float("inf")])
    yield "non-finite qpos", {**arrays, "qpos": qpos}, "qpos"
    support = arrays["support"].copy()
    support[rng.randrange(len(support))] = pick([4, 9, -1])
    yield "unknown support code", {**arrays, "support": support}, "support"
    key = pick(["qpos", "joint_names", "fps"])
    yield "object array", {**arrays, key: np.array([{"a": 1}, None], dtype=object)}, key


@pytest.mark.parametrize("seed", range(CASES_PER_GENERATOR))
def test_damaged_results_are_refused_naming_the_key(capsys, tmp_path, result_npz, seed):
    arrays = _arrays(result_npz)
    for k, (label, damaged, key) in enumerate(_npz_cases(random.Random(f"{SEED}-npz-{seed}"), arrays)):
        path = tmp_path / f"damaged_{k}.npz"
        np.savez(path, **damaged)
        message = refused(
            capsys, ["validate", str(path), "--no-rollout", "-o", str(tmp_path / "r.json")], path, tmp_path
        )
        assert f"'{key}'" in message, (label, message)


def test_files_that_are_no_npz_archive_are_refused(capsys, tmp_path, result_npz):
    data = result_npz.read_bytes()
    rng = random.Random(f"{SEED}-zip")
    cases = {"empty.npz": b"", "npy.npz": None, "text.npz": b"qpos = 1\n"}
    cases.update({f"cut_{k}.npz": data[: rng.randrange(1, len(data))] for k in range(4)})
    for name, raw in cases.items():
        path = tmp_path / name
        if raw is None:
            with open(path, "wb") as handle:  # a .npy renamed .npz
                np.save(handle, np.zeros((3, 4)))
        else:
            path.write_bytes(raw)
        message = refused(capsys, ["validate", str(path), "--no-rollout"], path, tmp_path)
        if name == "empty.npz":
            assert message.endswith("empty file (0 bytes), expected an NPZ result")
        if name == "npy.npz":
            assert "not an NPZ archive of named arrays" in message


def test_the_unmutated_result_validates(capsys, result_npz):
    assert main(["validate", str(result_npz), "--no-rollout", "--json"]) in (0, 1)
    assert capsys.readouterr().err == ""


# --- outputs: checked before any work -----------------------------------------------------------


@pytest.fixture
def clip(tmp_path) -> Path:
    path = tmp_path / "clip.bvh"
    path.write_text(cut_bvh(sample_path().read_text(), 12))
    return path


def test_outputs_that_cannot_be_written_are_refused_before_work(capsys, tmp_path, clip):
    folder = tmp_path / "existing"
    folder.mkdir()
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    original = clip.read_bytes()
    cases = [
        (["run", str(clip), "-o", str(folder)], folder, "is an existing folder"),
        (["run", str(clip), "-o", str(plain / "out.npz")], plain / "out.npz", f"{plain} is a file"),
        (
            ["run", str(clip), "-o", str(tmp_path / "a.npz"), "-o", str(tmp_path / "." / "a.npz")],
            tmp_path / "a.npz",
            "given twice",
        ),
        (["run", str(clip), "-o", str(clip)], clip, "is the input"),
        (["cleanup", str(clip), "-o", str(clip)], clip, "is the input"),
        (["cleanup", str(clip), "-o", str(tmp_path / "out.npz")], tmp_path / "out.npz", "expected a .bvh output"),
        (["run", str(clip), "-o", str(tmp_path / "out.fbx")], tmp_path / "out.fbx", "unknown output format"),
    ]
    for argv, named, expected in cases:
        message = refused(capsys, argv, named, tmp_path)
        assert expected in message
    assert clip.read_bytes() == original


def test_validate_checks_its_outputs_before_work(capsys, tmp_path, result_npz):
    original = result_npz.read_bytes()
    message = refused(capsys, ["validate", str(result_npz), "-o", str(result_npz)], result_npz, result_npz.parent)
    assert "is the input" in message
    (tmp_path / "a.npz").write_bytes(b"")
    message = refused(
        capsys,
        ["validate", str(result_npz), "--plot", str(tmp_path / "a.npz" / "x.png"), "-o", str(tmp_path / "r.json")],
        tmp_path / "a.npz" / "x.png",
        tmp_path,
    )
    assert "is a file, not a folder" in message
    assert result_npz.read_bytes() == original


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_an_unwritable_folder_is_refused_before_work(capsys, tmp_path, clip):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        assert "cannot write in" in refused(
            capsys, ["run", str(clip), "-o", str(folder / "o.npz")], folder / "o.npz", folder
        )
    finally:
        folder.chmod(0o700)


def _main_in_child(argv: list[str], file_size_limit: int) -> tuple[int, str]:
    """`main(argv)` in a forked child whose files may not grow past `file_size_limit` bytes (the
    kernel then refuses writes as a full disk does); returns (exit code, stderr)."""
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:
        code = 99
        try:
            os.close(read_end)
            sys.stderr = os.fdopen(write_end, "w")
            sys.stdout = open(os.devnull, "w")
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # write() fails with EFBIG instead
            resource.setrlimit(resource.RLIMIT_FSIZE, (file_size_limit, file_size_limit))
            code = main(argv)
            sys.stderr.flush()
        finally:
            os._exit(code)
    os.close(write_end)
    with os.fdopen(read_end) as stream:
        err = stream.read()
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status), err


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs RLIMIT_FSIZE semantics of Linux")
@pytest.mark.parametrize("suffix", [".npz", ".bvh", ".mcap"])
def test_a_write_refused_by_the_system_exits_3_and_leaves_nothing(tmp_path, result_npz, clip, suffix):
    """A file-size limit makes the kernel refuse the write as a full disk does (the result
    fixture has compiled the solver, so the child only solves)."""
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out = out_dir / f"r{suffix}"
    code, err = _main_in_child(["run", str(clip), "-o", str(out), "-o", str(out_dir / "first.npz")], 8192)
    assert code == 3, err
    assert err.splitlines() == [f"retarget run: error: {out}: cannot write: File too large; nothing was written"]
    assert list(out_dir.iterdir()) == []
