"""Recording plans as rosbag2 bags with MCAP storage, readable by ``ros2 bag``, rosbags and mcap.

A bag is a folder ``<name>/`` holding ``metadata.yaml`` and ``<name>_0.mcap`` (profile ``ros2``,
one ``ros2msg`` schema per type with its dependencies appended, ``cdr`` messages). Messages are
encoded by mcap-ros2-support from the schema text, not by ``rclpy.serialization``: Fast DDS's
buffers carry trailing slack that rosbags rejects (see README, "Bags").

The folder is written as ``.<name>.tmp`` and renamed when complete, so a killed process never
leaves a half-written bag under a final name.
"""
from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import sys
import time
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml
from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

# mcap-ros2-support's own Writer cannot attach channel metadata, which rosbag2 readers compare
# with metadata.yaml (offered QoS); so we use its CDR encoder with the plain MCAP writer.
from mcap_ros2._dynamic import serialize_dynamic

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string", "wstring"}
_SECTIONS = {"srv": ("Request", "Response"), "action": ("Goal", "Result", "Feedback")}

# QoS offered by the recorded topics, in metadata.yaml's v9 form (reliable, transient local).
_QOS_LATCHED = [{
    "history": "keep_last", "depth": 1, "reliability": "reliable", "durability": "transient_local",
    "deadline": {"sec": 0, "nsec": 0}, "lifespan": {"sec": 0, "nsec": 0},
    "liveliness": "automatic", "liveliness_lease_duration": {"sec": 0, "nsec": 0},
    "avoid_ros_namespace_conventions": False,
}]


def _share_dir(package: str) -> Path:
    """Where a package's interface files are: the venv's share/ (wheels), else the ament index."""
    local = Path(sys.prefix) / "share" / package
    if local.is_dir():
        return local
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(package))


def _split_type(type_name: str) -> tuple[str, str, str, str]:
    """'pkg/srv/Name_Request' -> (pkg, 'srv', 'Name', 'Request'); messages have section ''."""
    pkg, kind, name = type_name.split("/")
    section = ""
    if kind in _SECTIONS:
        for s in _SECTIONS[kind]:
            if name.endswith("_" + s):
                name, section = name[: -len(s) - 1], s
                break
        else:
            raise ValueError(f"{type_name}: expected one of {_SECTIONS[kind]} as suffix")
    return pkg, kind, name, section


@lru_cache(maxsize=None)
def _definition_text(type_name: str) -> str:
    pkg, kind, name, section = _split_type(type_name)
    text = (_share_dir(pkg) / kind / f"{name}.{kind}").read_text()
    if section:
        text = re.split(r"^---\s*$", text, flags=re.M)[_SECTIONS[kind].index(section)]
    return text.strip("\n") + "\n"


def _dependencies(type_name: str, text: str) -> list[str]:
    pkg = type_name.split("/")[0]
    deps = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        words = line.split()
        if len(words) > 1 and "=" in words[1]:
            continue  # a constant
        base = re.sub(r"\[.*\]$", "", words[0])
        if base in PRIMITIVES:
            continue
        parts = base.split("/")
        if len(parts) == 1:
            parts = [pkg, parts[0]]
        deps.append(f"{parts[0]}/msg/{parts[-1]}")
    return deps


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """The ros2msg schema text of a type: its own definition, then every dependency once."""
    seen: list[str] = []
    pending = _dependencies(type_name, _definition_text(type_name))
    while pending:
        dep = pending.pop(0)
        if dep in seen:
            continue
        seen.append(dep)
        pending.extend(_dependencies(dep, _definition_text(dep)))
    out = _definition_text(type_name)
    for dep in seen:
        pkg, _, name = dep.split("/")
        out += "=" * 80 + f"\nMSG: {pkg}/{name}\n" + _definition_text(dep)
    return out


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The RIHS01 type description hash that the interface's generated JSON records."""
    pkg, kind, name, section = _split_type(type_name)
    data = json.loads((_share_dir(pkg) / kind / f"{name}.json").read_text())
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == type_name:
            return entry.get("hash_string", "")
    return ""


def ros_type_name(msg: Any) -> str:
    """'segman_msgs/srv/PlanManipulation_Request' for an instance of that generated class."""
    module = type(msg).__module__.split(".")  # e.g. segman_msgs.srv._plan_manipulation
    return f"{module[0]}/{module[1]}/{type(msg).__name__}"


@dataclasses.dataclass
class BagRecord:
    topic: str
    message: Any          # a generated rclpy message instance
    time_ns: int          # log time (receive or publish time)


def write_bag(bag_dir: str | os.PathLike, name: str, records: list[BagRecord],
              custom_data: dict[str, str]) -> Path:
    """Write ``records`` as the bag ``bag_dir/name``; return its final folder.

    Raises ``OSError`` (unwritable, full disk) with nothing left under the final name.
    """
    bag_dir = Path(bag_dir)
    final = bag_dir / name
    tmp = bag_dir / f".{name}.tmp"
    if final.exists():
        raise FileExistsError(f"bag {final} already exists")
    bag_dir.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        mcap_name = f"{name}_0.mcap"
        counts: dict[str, int] = {}
        types: dict[str, str] = {}
        qos_text = yaml.safe_dump(_QOS_LATCHED, sort_keys=False)
        with open(tmp / mcap_name, "wb") as stream:
            writer = McapWriter(stream, compression=CompressionType.ZSTD)
            writer.start(profile=Profile.ROS2, library="segman_ros")
            schemas: dict[str, tuple[int, Any]] = {}
            channels: dict[str, int] = {}
            for rec in sorted(records, key=lambda r: r.time_ns):
                tname = ros_type_name(rec.message)
                if tname not in schemas:
                    text = message_definition(tname)
                    sid = writer.register_schema(tname, SchemaEncoding.ROS2, text.encode())
                    schemas[tname] = (sid, serialize_dynamic(tname, text)[tname])
                sid, encode = schemas[tname]
                if rec.topic not in channels:
                    channels[rec.topic] = writer.register_channel(
                        rec.topic, MessageEncoding.CDR, sid, metadata={"offered_qos_profiles": qos_text})
                writer.add_message(channels[rec.topic], log_time=rec.time_ns, publish_time=rec.time_ns,
                                   data=encode(rec.message), sequence=counts.get(rec.topic, 0))
                counts[rec.topic] = counts.get(rec.topic, 0) + 1
                types[rec.topic] = tname
            writer.add_metadata("segman", {k: str(v) for k, v in custom_data.items()})
            writer.finish()
            stream.flush()
            os.fsync(stream.fileno())
        times = [r.time_ns for r in records] or [time.time_ns()]
        start, duration = min(times), max(times) - min(times)
        info = {
            "version": 9,
            "storage_identifier": "mcap",
            "relative_file_paths": [mcap_name],
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": len(records),
            "topics_with_message_count": [
                {"topic_metadata": {"name": topic, "type": types[topic], "serialization_format": "cdr",
                                    "offered_qos_profiles": _QOS_LATCHED,
                                    "type_description_hash": type_hash(types[topic])},
                 "message_count": counts[topic]}
                for topic in counts],
            "compression_format": "",
            "compression_mode": "",
            "files": [{"path": mcap_name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": len(records)}],
            "custom_data": {k: str(v) for k, v in custom_data.items()},
            "ros_distro": "jazzy",
        }
        with open(tmp / "metadata.yaml", "w") as f:
            yaml.safe_dump({"rosbag2_bagfile_information": info}, f, sort_keys=False)
            f.flush()
            os.fsync(f.fileno())
        os.rename(tmp, final)  # atomic on one file system: the bag appears complete or not at all
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


def custom_data(request_id: int, seed: int, options, node_options, provenance: dict[str, str]) -> dict[str, str]:
    """A plan bag's ``custom_data``: what produced it, enough to re-run it (``segman replay``).

    ``parameters``: every planner option used (after the request's overrides), nested as
    ``PlannerOptions.as_dict`` gives them (groups as mappings), in JSON; ``node_parameters``:
    the node's options likewise; ``segman_version`` and ``git_commit``: the code."""
    return {**{k: str(v) for k, v in provenance.items()}, "request_id": str(request_id), "seed": str(seed),
            "parameters": json.dumps(options.as_dict()), "node_parameters": json.dumps(node_options.as_dict())}


def unique_bag_name(prefix: str) -> str:
    stamp = time.strftime("%Y%m%d_%H%M%S", time.gmtime())
    return f"{prefix}_{stamp}_{time.time_ns() % 1_000_000_000:09d}"


@dataclasses.dataclass
class RecordedMessage:
    topic: str
    type_name: str
    time_ns: int
    data: bytes  # CDR

    def to_ros(self) -> Any:
        """The message as an instance of its generated rclpy class."""
        from rclpy.serialization import deserialize_message
        return deserialize_message(self.data, message_class(self.type_name))


def message_class(type_name: str) -> type:
    import importlib
    pkg, kind, name, section = _split_type(type_name)
    module = importlib.import_module(f"{pkg}.{kind}")
    cls = getattr(module, name)
    return getattr(cls, section) if section else cls


def read_bag(path: str | os.PathLike) -> tuple[list[RecordedMessage], dict[str, str]]:
    """Messages of a bag folder written by ``write_bag`` (in log-time order) and its custom data."""
    from mcap.reader import make_reader
    path = Path(path)
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    messages = []
    for rel in info["relative_file_paths"]:
        with open(path / rel, "rb") as stream:
            for schema, channel, message in make_reader(stream).iter_messages(log_time_order=True):
                messages.append(RecordedMessage(channel.topic, schema.name, message.log_time, message.data))
    return messages, dict(info.get("custom_data") or {})
