"""`segman replay` never trusts a file: a corrupt or malformed bag is one line on stderr and exit
code 3 (CORRUPT), distinct from a mismatch (1), never a traceback."""
import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.ros  # needs segman_msgs / ROS; never skipped (conftest.py)

from conftest import ROOT  # noqa: E402

from segman_ros.cli import replay  # noqa: E402

SAMPLE = ROOT / "bags" / "sample_corner_seed0"
FAILED_SAMPLE = ROOT / "bags" / "sample_unknown_object"


def run_replay(path, capsys, mode: str = "replan") -> tuple[int, str, str]:
    args = argparse.Namespace(bag=str(path), publish=False, rate=1.0, animate=None)
    if mode == "animate":
        args.animate = str(Path(path).parent / "out.gif")
    code = replay.main(args)
    out, err = capsys.readouterr()
    return code, out, err


def assert_corrupt(code: int, out: str, err: str, *words: str) -> None:
    assert code == replay.CORRUPT == 3, (code, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("segman replay: corrupt bag: "), err
    assert "Traceback" not in out + err
    for word in words:
        assert word in lines[0], lines[0]


def copy(tmp_path: Path, sample: Path = SAMPLE) -> Path:
    target = tmp_path / sample.name
    shutil.copytree(sample, target)
    return target


def mcap_of(path: Path) -> Path:
    (file,) = path.glob("*.mcap")
    return file


def edit_metadata(path: Path, change) -> None:
    meta = path / "metadata.yaml"
    doc = yaml.safe_load(meta.read_text())
    change(doc["rosbag2_bagfile_information"])
    meta.write_text(yaml.safe_dump(doc, sort_keys=False))


def edit_custom(path: Path, key: str, value: str) -> None:
    edit_metadata(path, lambda info: info["custom_data"].__setitem__(key, value))


def edit_parameters(path: Path, key: str, change) -> None:
    def apply(info):
        params = json.loads(info["custom_data"][key])
        change(params)
        info["custom_data"][key] = json.dumps(params)
    edit_metadata(path, apply)


def chunk_data_span(data: bytes) -> tuple[int, int]:
    """(start, end) of the compressed bytes of the first chunk record of an mcap file."""
    import struct
    pos = 8  # magic
    while pos < len(data):
        opcode, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        body = pos + 9
        if opcode == 0x06:  # Chunk: start, end, uncompressed size, crc, compression, records
            p = body + 8 + 8 + 8 + 4
            p += 4 + struct.unpack_from("<I", data, p)[0]
            size = struct.unpack_from("<Q", data, p)[0]
            return p + 8, p + 8 + size
        pos = body + length
    raise AssertionError("no chunk")


CASES = {
    "truncated mcap": lambda p: mcap_of(p).write_bytes(mcap_of(p).read_bytes()[: len(mcap_of(p).read_bytes()) // 2]),
    "truncated by one byte": lambda p: mcap_of(p).write_bytes(mcap_of(p).read_bytes()[:-1]),
    "empty mcap": lambda p: mcap_of(p).write_bytes(b""),
    "missing mcap": lambda p: mcap_of(p).unlink(),
    "missing metadata": lambda p: (p / "metadata.yaml").unlink(),
    "empty metadata": lambda p: (p / "metadata.yaml").write_text(""),
    "non-YAML metadata": lambda p: (p / "metadata.yaml").write_text("rosbag2_bagfile_information: {: [\n\t:"),
    "metadata a list": lambda p: (p / "metadata.yaml").write_text("- 1\n- 2\n"),
    "bad JSON parameters": lambda p: edit_custom(p, "parameters", "{not json"),
    "parameters not an object": lambda p: edit_custom(p, "parameters", "[1, 2]"),
    "unknown parameter key": lambda p: edit_parameters(p, "parameters", lambda d: d.__setitem__("bogus", 1)),
    "unknown nested key": lambda p: edit_parameters(p, "parameters", lambda d: d["phase1"].__setitem__("x", 1)),
    "unknown node parameter": lambda p: edit_parameters(p, "node_parameters", lambda d: d.__setitem__("x", 1)),
    "text seed": lambda p: edit_custom(p, "seed", "banana"),
    "no parameters": lambda p: edit_metadata(p, lambda info: info["custom_data"].pop("parameters")),
    "max_outer_iterations 0": lambda p: edit_parameters(
        p, "parameters", lambda d: d.__setitem__("max_outer_iterations", 0)),
    "negative queue_size": lambda p: edit_parameters(p, "node_parameters", lambda d: d.__setitem__("queue_size", -1)),
    "wrong type for an option": lambda p: edit_parameters(p, "parameters", lambda d: d.__setitem__("gamma", "x")),
    "absolute file path": lambda p: edit_metadata(p, lambda info: info.__setitem__("relative_file_paths",
                                                                                   ["/etc/passwd"])),
    "parent file path": lambda p: edit_metadata(p, lambda info: info.__setitem__("relative_file_paths", ["../x"])),
    "dot-dot": lambda p: edit_metadata(p, lambda info: info.__setitem__("relative_file_paths", [".."])),
    "file paths not a list": lambda p: edit_metadata(p, lambda info: info.__setitem__("relative_file_paths", "x")),
    "storage sqlite3": lambda p: edit_metadata(p, lambda info: info.__setitem__("storage_identifier", "sqlite3")),
    "message count off": lambda p: edit_metadata(
        p, lambda info: info["topics_with_message_count"][0].__setitem__("message_count", 7)),
    "topic type changed": lambda p: edit_metadata(
        p, lambda info: info["topics_with_message_count"][0]["topic_metadata"].__setitem__(
            "type", "std_msgs/msg/String")),
    "byte flip in the chunk": lambda p: _flip(mcap_of(p), 0.5),
    "byte flip at the chunk's end": lambda p: _flip(mcap_of(p), 0.999),
    "byte flip in the summary": lambda p: _flip_summary(mcap_of(p)),
    "byte flip in the mcap's copy of custom_data": lambda p: _flip_metadata_record(mcap_of(p)),
}


def _flip_metadata_record(file: Path) -> None:
    """A byte in the middle of the mcap's metadata record (which has no CRC) flipped."""
    import struct
    data = bytearray(file.read_bytes())
    pos = 8
    while data[pos] != 0x0C:  # Metadata
        pos += 9 + struct.unpack_from("<Q", data, pos + 1)[0]
    data[pos + 9 + struct.unpack_from("<Q", data, pos + 1)[0] // 2] ^= 0x01
    file.write_bytes(bytes(data))


def _flip(file: Path, where: float) -> None:
    data = bytearray(file.read_bytes())
    start, end = chunk_data_span(bytes(data))
    data[start + int((end - start - 1) * where)] ^= 0x20
    file.write_bytes(bytes(data))


def _flip_summary(file: Path) -> None:
    import struct
    data = bytearray(file.read_bytes())
    summary_start = struct.unpack_from("<Q", data, len(data) - 8 - 29 + 9)[0]
    data[summary_start + 20] ^= 0x01
    file.write_bytes(bytes(data))


@pytest.mark.parametrize("case", sorted(CASES))
def test_corrupt_bag_is_one_line_and_exit_3(tmp_path, capsys, case):
    path = copy(tmp_path)
    CASES[case](path)
    assert_corrupt(*run_replay(path, capsys))


def test_empty_folder(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert_corrupt(*run_replay(tmp_path / "empty", capsys), "no metadata.yaml")


def test_a_file_instead_of_a_folder(tmp_path, capsys):
    assert_corrupt(*run_replay(mcap_of(SAMPLE), capsys), "not a bag folder")


def test_a_missing_path(tmp_path, capsys):
    assert_corrupt(*run_replay(tmp_path / "nothing_here", capsys), "no such bag folder")


def test_paths_outside_the_folder_are_never_opened(tmp_path, capsys, monkeypatch):
    import builtins
    opened = []
    real_open = builtins.open
    monkeypatch.setattr(builtins, "open", lambda f, *a, **k: (opened.append(str(f)), real_open(f, *a, **k))[1])
    for bad in ("/etc/passwd", "../x", "sub/../../x"):
        path = tmp_path / f"b{len(opened)}"
        shutil.copytree(SAMPLE, path)
        (tmp_path / "x").write_bytes(mcap_of(SAMPLE).read_bytes())  # a valid file outside
        edit_metadata(path, lambda info, bad=bad: info.__setitem__("relative_file_paths", [bad]))
        assert_corrupt(*run_replay(path, capsys), "outside the bag folder" if bad == "/etc/passwd" else "")
    assert not any(f.endswith("passwd") or f.endswith("/x") for f in opened), opened


def test_chunk_crc_is_verified(tmp_path, capsys):
    """On main a flipped byte inside the compressed chunk often replayed as a match (exit 0)."""
    path = copy(tmp_path)
    _flip(mcap_of(path), 0.5)
    assert_corrupt(*run_replay(path, capsys), "mcap")


def test_out_of_range_recorded_parameter_is_not_run(tmp_path, capsys, monkeypatch):
    from segman_ros.core import request
    ran = []
    monkeypatch.setattr(request.PlanningJob, "run", lambda self, *a, **k: ran.append(self))
    path = copy(tmp_path)
    edit_parameters(path, "parameters", lambda d: d.__setitem__("max_outer_iterations", 0))
    assert_corrupt(*run_replay(path, capsys), "max_outer_iterations", "outside [1, 1000]")
    assert ran == []


@pytest.mark.parametrize("mode", ["animate"])
def test_other_modes_refuse_a_corrupt_bag_too(tmp_path, capsys, mode):
    path = copy(tmp_path)
    _flip(mcap_of(path), 0.3)
    assert_corrupt(*run_replay(path, capsys, mode))


def test_intact_copies_still_match(tmp_path, capsys):
    for sample in (SAMPLE, FAILED_SAMPLE):
        code, out, err = run_replay(copy(tmp_path, sample), capsys)
        assert code == replay.MATCH and out.strip().endswith("match"), out + err


def test_cli_exit_codes_and_help(tmp_path):
    cli = [sys.executable, "-m", "segman_ros.cli.main", "replay"]
    helped = subprocess.run([*cli, "--help"], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert helped.returncode == 0
    for line in ("exit codes:", "0  match", "1  mismatch", "3  corrupt or malformed bag"):
        assert line in helped.stdout, helped.stdout
    path = copy(tmp_path)
    edit_metadata(path, lambda info: info.__setitem__("relative_file_paths", ["/etc/passwd"]))
    for target in (path, tmp_path / "missing", mcap_of(path)):
        done = subprocess.run([*cli, str(target)], capture_output=True, text=True, timeout=120, cwd=ROOT)
        assert done.returncode == 3, done.stdout + done.stderr
        assert "Traceback" not in done.stdout + done.stderr
        assert len(done.stderr.strip().splitlines()) == 1 and "corrupt bag" in done.stderr
