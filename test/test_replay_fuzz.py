"""Fuzzing `segman replay` with mutated sample bags (truncation, byte flips inside the compressed
chunk and anywhere in the file, metadata edits): every run ends with 0 (match), 1 (mismatch) or
3 (corrupt bag), each with its message, and never a traceback. Bounded and deterministic."""
import argparse
import collections
import json
import random
import shutil
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.ros  # needs segman_msgs; about 5 s

from conftest import ROOT  # noqa: E402
from test_replay_corrupt import chunk_data_span, mcap_of  # noqa: E402

from segman_ros.cli import replay  # noqa: E402

SEED = 20261214
COUNTS = {"truncate": 20, "chunk_flip": 40, "file_flip": 10, "metadata": 30}
SAMPLES = sorted((ROOT / "bags").glob("sample_*"))
BAD_VALUES = ["x", -1e9, 1e9, None, [], {"a": 1}, True, -1]
BAD_PATHS = ["/etc/passwd", "../x", "", "a/b", "missing.mcap", "..", "."]


def _metadata_edit(rng: random.Random, path: Path) -> str:
    meta = path / "metadata.yaml"
    doc = yaml.safe_load(meta.read_text())
    info = doc["rosbag2_bagfile_information"]
    op = rng.choice(["seed", "parameter", "node_parameter", "drop_key", "file_path", "count", "text_flip", "json",
                     "valid_parameter", "valid_parameter"])
    if op == "seed":
        info["custom_data"]["seed"] = rng.choice([str(rng.randrange(-5, 50)), "1.5", "seed", "", "0x10"])
    elif op in ("parameter", "node_parameter"):
        key = "parameters" if op == "parameter" else "node_parameters"
        params = json.loads(info["custom_data"][key])
        name = rng.choice(sorted(params))
        params[name] = rng.choice(BAD_VALUES)
        info["custom_data"][key] = json.dumps(params)
    elif op == "valid_parameter":  # in range: replays, and the plan may differ (a mismatch)
        params = json.loads(info["custom_data"]["parameters"])
        name, value = rng.choice([("subgoal_threshold", 6), ("rrt_clearance", 0.01), ("collision_margin", 0.02)])
        params[name] = value
        info["custom_data"]["parameters"] = json.dumps(params)
    elif op == "drop_key":
        info.pop(rng.choice(sorted(info)))
    elif op == "file_path":
        info["relative_file_paths"] = [rng.choice(BAD_PATHS)]
    elif op == "count":
        entry = rng.choice(info["topics_with_message_count"])
        entry["message_count"] = entry["message_count"] + rng.choice([-1, 1, 100])
    elif op == "json":
        info["custom_data"][rng.choice(["parameters", "node_parameters"])] = rng.choice(["{", "[]", "null", "1", ""])
    if op == "text_flip":
        data = bytearray(meta.read_bytes())
        data[rng.randrange(len(data))] ^= rng.randrange(1, 256)
        meta.write_bytes(bytes(data))
    else:
        meta.write_text(yaml.safe_dump(doc, sort_keys=False))
    return f"metadata {op}"


def mutate(rng: random.Random, kind: str, path: Path) -> str:
    file = mcap_of(path)
    data = bytearray(file.read_bytes())
    if kind == "truncate":
        cut = rng.randrange(len(data))
        file.write_bytes(bytes(data[:cut]))
        return f"truncate at {cut}/{len(data)}"
    if kind == "chunk_flip":
        start, end = chunk_data_span(bytes(data))
        where = rng.randrange(start, end)
        data[where] ^= rng.randrange(1, 256)
        file.write_bytes(bytes(data))
        return f"chunk byte {where - start}/{end - start}"
    if kind == "file_flip":
        where = rng.randrange(len(data))
        data[where] ^= rng.randrange(1, 256)
        file.write_bytes(bytes(data))
        return f"file byte {where}/{len(data)}"
    return _metadata_edit(rng, path)


@pytest.mark.timeout(900)
def test_mutated_bags_end_in_a_documented_exit_code(tmp_path, capsys):
    rng = random.Random(SEED)
    outcomes: collections.Counter = collections.Counter()
    by_kind: dict = collections.defaultdict(collections.Counter)
    n = 0
    for kind, count in COUNTS.items():
        for _ in range(count):
            sample = rng.choice(SAMPLES)
            path = tmp_path / f"m{n:03d}" / sample.name
            shutil.copytree(sample, path)
            what = mutate(rng, kind, path)
            code = replay.main(argparse.Namespace(bag=str(path), publish=False, rate=1.0, animate=None))
            out, err = capsys.readouterr()
            context = f"{sample.name}: {what}: exit {code}\n{out}{err}"
            assert code in (replay.MATCH, replay.MISMATCH, replay.CORRUPT), context
            assert "Traceback" not in out + err, context
            if code == replay.MATCH:
                assert out.strip().endswith("match"), context
            elif code == replay.MISMATCH:
                assert "MISMATCH:" in out, context
            else:
                lines = err.strip().splitlines()
                assert len(lines) == 1 and lines[0].startswith("segman replay: corrupt bag: "), context
            outcomes[code] += 1
            by_kind[kind][code] += 1
            shutil.rmtree(path.parent)
            n += 1
    assert n == sum(COUNTS.values()) == 100
    # Every mutation of the mcap file is caught (CRCs, structure, summary): none replays.
    for kind in ("truncate", "chunk_flip", "file_flip"):
        assert set(by_kind[kind]) == {replay.CORRUPT}, (kind, dict(by_kind[kind]))
    with capsys.disabled():
        print(f"\nreplay fuzz (seed {SEED}, {n} mutations): "
              + ", ".join(f"exit {code}: {count}" for code, count in sorted(outcomes.items()))
              + "; " + "; ".join(f"{k}: " + ", ".join(f"exit {c}: {v}" for c, v in sorted(by_kind[k].items()))
                                 for k in COUNTS))
