"""Recording plans as rosbag2 bags with MCAP storage, readable by ``ros2 bag``, rosbags and mcap.

A bag is a folder ``<name>/`` holding ``metadata.yaml`` and ``<name>_0.mcap`` (profile ``ros2``,
``cdr`` messages, one schema per type with its dependencies appended). Messages are encoded by
mcap-ros2-support from the schema text, not by ``rclpy.serialization``: Fast DDS's buffers carry
trailing slack that rosbags rejects (see README, "Bags").

Service calls are recorded as Jazzy records them (``ros2 bag record --services``): service events
(``<pkg>/srv/<Srv>_Event``: ``service_msgs/ServiceEventInfo`` plus the request or the response)
on ``<service>/_service_event``. Their schema is ``ros2idl`` (the interfaces' own IDL): rosbags
files ``ros2msg`` definitions of ``srv`` types under ``<pkg>/srv/msg/...`` and then cannot find
the bag's type, while it keeps IDL names as they are. Every other type has a ``ros2msg`` schema.
The topic and type names are Jazzy's, the schema is not: Jazzy's rosbag2 writes ``ros2msg`` text
that is the ``.srv`` under an ``SRV:`` header plus its dependencies (no event struct), which
neither rosbags nor mcap-ros2-support can parse. Whatever the schema, the ``srv/..._Event`` name
itself keeps two tools from the events (rosbags 0.11.9 and mcap-ros2-support 0.6.0, the newest):
the rosbag1 writer of rosbags asserts ``/msg/`` in every type name (ROS 1 has no service types:
convert with ``--exclude-msgtype segman_msgs/srv/PlanManipulation_Event``), and the message-name
check of mcap-ros2-support knows the ``_Request``/``_Response`` suffixes but not ``_Event``.

The folder is written as ``.<name>.tmp`` and renamed when complete, so a killed process never
leaves a half-written bag under a final name. ``read_bag`` trusts nothing in a bag: it checks
the metadata, confines the files to the bag folder, validates chunk, data and summary CRCs and
compares the summary and the metadata with what it read; any fault is one ``BagError``.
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
_SECTIONS = {"srv": ("Request", "Response", "Event"), "action": ("Goal", "Result", "Feedback")}

# QoS offered by the recorded topics, in metadata.yaml's v9 form (reliable, transient local).
_QOS_LATCHED = [{
    "history": "keep_last", "depth": 1, "reliability": "reliable", "durability": "transient_local",
    "deadline": {"sec": 0, "nsec": 0}, "lifespan": {"sec": 0, "nsec": 0},
    "liveliness": "automatic", "liveliness_lease_duration": {"sec": 0, "nsec": 0},
    "avoid_ros_namespace_conventions": False,
}]
# Service events are published reliable and volatile (rcl's service introspection publisher).
_QOS_EVENTS = [{**_QOS_LATCHED[0], "depth": 10, "durability": "volatile"}]


def _qos(type_name: str) -> list[dict]:
    return _QOS_EVENTS if is_service_event(type_name) else _QOS_LATCHED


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
    if section == "Event":
        raise ValueError(f"{type_name}: a service event has no .msg text (see service_event_idl)")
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


SEPARATOR = "=" * 80 + "\n"


def is_service_event(type_name: str) -> bool:
    """``pkg/srv/Name_Event``: the type of a service's ``_service_event`` topic."""
    parts = type_name.split("/")
    return len(parts) == 3 and parts[1] == "srv" and parts[2].endswith("_Event")


def _closure(types: list[str]) -> list[str]:
    seen: list[str] = []
    pending = list(types)
    while pending:
        dep = pending.pop(0)
        if dep not in seen:
            seen.append(dep)
            pending.extend(_dependencies(dep, _definition_text(dep)))
    return seen


def _idl_text(pkg: str, kind: str, name: str) -> str:
    """An interface's generated IDL without its ``#include`` lines (its dependencies follow it
    in the schema; rosbags' IDL parser takes no preprocessor lines)."""
    text = (_share_dir(pkg) / kind / f"{name}.idl").read_text()
    return re.sub(r"^#include .*\n", "", text, flags=re.M).strip("\n") + "\n"


@lru_cache(maxsize=None)
def service_event_idl(type_name: str) -> str:
    """The ``ros2idl`` schema of ``pkg/srv/Srv_Event``, in rosbag2's form (every definition after a
    separator and ``IDL: <type>``): the event struct as rosidl generates it, the service's IDL
    (request and response) and the IDL of every message they use.

    The request and response structs are declared in the package's ``msg`` module: rosbags
    (0.11.9) writes a ``.msg`` text for every nested type when it converts a bag and asserts that
    nested names are ``pkg/msg/...``; the CDR is the same. For the same reason the topic's
    ``type_description_hash`` is left empty (it hashes the nested names)."""
    pkg, _, name, _ = _split_type(type_name)
    srv = f"{pkg}::msg::{name}"
    event = (f"module {pkg} {{\n  module srv {{\n    struct {name}_Event {{\n"
             f"      service_msgs::msg::ServiceEventInfo info;\n\n"
             f"      sequence<{srv}_Request, 1> request;\n\n"
             f"      sequence<{srv}_Response, 1> response;\n    }};\n  }};\n}};\n")
    out = SEPARATOR + f"IDL: {type_name}\n" + event
    service = re.sub(r"^(\s*)module srv \{", r"\1module msg {", _idl_text(pkg, "srv", name), count=1, flags=re.M)
    out += SEPARATOR + f"IDL: {pkg}/msg/{name}\n" + service
    roots = ["service_msgs/msg/ServiceEventInfo"]
    for section in ("Request", "Response"):
        part = f"{pkg}/srv/{name}_{section}"
        roots += _dependencies(part, _definition_text(part))
    for dep in _closure(roots):
        dpkg, dkind, dname = dep.split("/")
        out += SEPARATOR + f"IDL: {dep}\n" + _idl_text(dpkg, dkind, dname)
    return out


def schema_for(type_name: str) -> tuple[str, str]:
    """(schema encoding, schema text) written for a type: ``ros2idl`` for service events, else ``ros2msg``."""
    if is_service_event(type_name):
        return "ros2idl", service_event_idl(type_name)
    return SchemaEncoding.ROS2, message_definition(type_name)


def _plain(value: Any) -> Any:
    """A generated message as nested dicts and lists (the CDR encoder takes no numpy arrays)."""
    if hasattr(value, "get_fields_and_field_types"):
        return {k: _plain(getattr(value, k)) for k in value.get_fields_and_field_types()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if type(value).__module__ == "numpy":
        return value.tolist()
    return value


@lru_cache(maxsize=None)
def encoder(type_name: str):
    """The CDR encoder of a type (a generated message -> bytes), from its ``ros2msg`` text.

    mcap-ros2-support's parser predates service events (it refuses ``..._Event`` names), so an
    event is encoded as the identical message ``pkg/msg/<Srv>ServiceEvent`` with the same fields."""
    if not is_service_event(type_name):
        return serialize_dynamic(type_name, message_definition(type_name))[type_name]
    pkg, _, name, _ = _split_type(type_name)
    alias = f"{pkg}/msg/{name}ServiceEvent"
    text = (f"service_msgs/ServiceEventInfo info\n{name}_Request[<=1] request\n{name}_Response[<=1] response\n")
    for section in ("Request", "Response"):
        text += SEPARATOR + f"MSG: {pkg}/{name}_{section}\n" + _definition_text(f"{pkg}/srv/{name}_{section}")
    roots = ["service_msgs/msg/ServiceEventInfo"]
    for section in ("Request", "Response"):
        part = f"{pkg}/srv/{name}_{section}"
        roots += _dependencies(part, _definition_text(part))
    for dep in _closure(roots):
        dpkg, _, dname = dep.split("/")
        text += SEPARATOR + f"MSG: {dpkg}/{dname}\n" + _definition_text(dep)
    encode = serialize_dynamic(alias, text)[alias]
    return lambda msg: encode(_plain(msg))


def service_event(service_cls, event_type: int, time_ns: int, sequence_number: int,
                  request: Any = None, response: Any = None):
    """A ``<Srv>_Event`` as the server side publishes it (REQUEST_RECEIVED with the request,
    RESPONSE_SENT with the response), stamped ``time_ns``."""
    event = service_cls.Event()
    event.info.event_type = event_type
    event.info.stamp.sec, event.info.stamp.nanosec = divmod(int(time_ns), 1_000_000_000)
    event.info.sequence_number = int(sequence_number)
    if request is not None:
        event.request = [request]
    if response is not None:
        event.response = [response]
    return event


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
        with open(tmp / mcap_name, "wb") as stream:
            writer = McapWriter(stream, compression=CompressionType.ZSTD)
            writer.start(profile=Profile.ROS2, library="segman_ros")
            schemas: dict[str, tuple[int, Any]] = {}
            channels: dict[str, int] = {}
            for rec in sorted(records, key=lambda r: r.time_ns):
                tname = ros_type_name(rec.message)
                if tname not in schemas:
                    encoding, text = schema_for(tname)
                    schemas[tname] = (writer.register_schema(tname, encoding, text.encode()), encoder(tname))
                sid, encode = schemas[tname]
                if rec.topic not in channels:
                    qos = yaml.safe_dump(_qos(tname), sort_keys=False)
                    channels[rec.topic] = writer.register_channel(
                        rec.topic, MessageEncoding.CDR, sid, metadata={"offered_qos_profiles": qos})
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
                                    "offered_qos_profiles": _qos(types[topic]),
                                    "type_description_hash": ("" if is_service_event(types[topic])
                                                              else type_hash(types[topic]))},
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
    schema: str = ""  # the definition the bag recorded for the type ("": assume today's)

    def to_ros(self) -> Any:
        """The message as an instance of its generated rclpy class.

        A bag recorded under an older definition of the type (a field added since) is decoded
        with the definition it recorded, then copied field by field into today's class (fields it
        lacks keep their defaults): the CDR of the old layout does not decode as the new one."""
        cls = message_class(self.type_name)
        if self.schema and self.schema != schema_for(self.type_name)[1]:
            return _to_current(_decode_recorded(self.type_name, self.schema, self.data), cls)
        from rclpy.serialization import deserialize_message
        return deserialize_message(self.data, cls)


@lru_cache(maxsize=16)
def _recorded_typestore(schema: str):
    """A rosbags type store of a recorded schema (``ros2idl`` in rosbag2's sectioned form, or
    ``ros2msg`` text, which needs the type name: see ``_decode_recorded``)."""
    from rosbags.typesys import Stores, get_typestore
    from rosbags.typesys.idl import get_types_from_idl
    store = get_typestore(Stores.EMPTY)
    types: dict = {}
    for section in schema.split(SEPARATOR)[1:]:
        _header, idl = section.split("\n", 1)
        types.update(get_types_from_idl(idl))
    store.register(types)
    return store


def _decode_recorded(type_name: str, schema: str, data: bytes):
    """The message decoded by rosbags from the schema text the bag recorded."""
    if schema.startswith(SEPARATOR + "IDL: "):
        store = _recorded_typestore(schema)
    else:
        from rosbags.typesys import Stores, get_typestore
        from rosbags.typesys.msg import get_types_from_msg
        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(schema, type_name))
    return store.deserialize_cdr(data, type_name)


def _to_current(value: Any, cls: type) -> Any:
    """A rosbags message as an instance of today's rclpy ``cls``: the fields both know."""
    from rosidl_parser.definition import AbstractNestedType, NamespacedType
    msg = cls()
    for name, slot in zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES):
        if not hasattr(value, name):
            continue
        item = getattr(value, name)
        inner = slot.value_type if isinstance(slot, AbstractNestedType) else slot
        if isinstance(inner, NamespacedType):
            import importlib
            sub = getattr(importlib.import_module(".".join(inner.namespaces)), inner.name)
            item = [_to_current(v, sub) for v in item] if inner is not slot else _to_current(item, sub)
        elif hasattr(item, "tolist"):
            item = item.tolist()
        setattr(msg, name, item)
    return msg


def message_class(type_name: str) -> type:
    import importlib
    pkg, kind, name, section = _split_type(type_name)
    module = importlib.import_module(f"{pkg}.{kind}")
    cls = getattr(module, name)
    return getattr(cls, section) if section else cls


class BagError(ValueError):
    """A bag that cannot be trusted: missing, malformed, corrupt or pointing outside its folder.
    The message is one line that names the bag."""


MAX_CHUNK_BYTES = 512 * 1024 * 1024  # a chunk claiming more when decompressed is corrupt


def _metadata(path: Path) -> dict:
    meta = path / "metadata.yaml"
    if not meta.is_file():
        raise BagError(f"{path.name}: no metadata.yaml")
    try:
        doc = yaml.safe_load(meta.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise BagError(f"{path.name}: metadata.yaml is not YAML ({first})") from None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{path.name}: metadata.yaml has no rosbag2_bagfile_information mapping")
    if info.get("storage_identifier") != "mcap":
        raise BagError(f"{path.name}: storage {info.get('storage_identifier')!r} is not mcap")
    if not isinstance(info.get("version"), int) or not 1 <= info["version"] <= 9:
        raise BagError(f"{path.name}: metadata version {info.get('version')!r} is not 1..9")
    files = info.get("relative_file_paths")
    if not isinstance(files, list) or not files or not all(isinstance(f, str) for f in files):
        raise BagError(f"{path.name}: relative_file_paths must be a non-empty list of file names")
    custom = info.get("custom_data") or {}
    if not isinstance(custom, dict) or not all(isinstance(k, str) for k in custom):
        raise BagError(f"{path.name}: custom_data must be a mapping of strings")
    topics = info.get("topics_with_message_count")
    if not isinstance(topics, list):
        raise BagError(f"{path.name}: topics_with_message_count must be a list")
    return info


def _bag_file(path: Path, rel: str) -> Path:
    """``rel`` as a file directly inside the bag folder; anything else is refused."""
    if not rel or "/" in rel or "\\" in rel or rel in (".", "..") or "\0" in rel:
        raise BagError(f"{path.name}: file {rel[:80]!r} is outside the bag folder "
                       "(a bag names files inside its own folder)")
    target = path / rel
    if target.resolve().parent != path.resolve() or target.is_symlink():
        raise BagError(f"{path.name}: file {rel[:80]!r} is outside the bag folder")
    if not target.is_file():
        raise BagError(f"{path.name}: file {rel!r} is missing")
    return target


def _summary_crc_ok(data: bytes) -> bool:
    """The footer's summary CRC (which mcap's reader does not check): CRC32 of the summary section
    through the footer's summary_offset_start field."""
    import struct
    import zlib
    footer = data[-8 - 29:-8]
    if len(footer) != 29 or footer[0] != 0x02:
        return False
    summary_start, _offset_start, crc = struct.unpack("<QQI", footer[9:])
    if crc == 0:
        return True
    if summary_start == 0 or summary_start > len(data) - 8 - 29:
        return False
    return zlib.crc32(data[summary_start:len(data) - 8 - 4]) == crc


def _read_mcap(path: Path, file: Path, topics: dict[str, tuple[str, int]],
               copy: dict[str, str]) -> list["RecordedMessage"]:
    """The messages of one mcap file of the bag, checked; adds its "segman" metadata record (the
    copy of ``custom_data`` that ``write_bag`` keeps) to ``copy``."""
    import io

    from mcap.records import Channel, Chunk, Message, Metadata, Schema, Statistics
    from mcap.stream_reader import StreamReader, breakup_chunk
    data = file.read_bytes()
    name = f"{path.name}/{file.name}"
    if len(data) < 8 + 29 + 8:
        raise BagError(f"{name}: {'empty' if not data else 'truncated'} mcap file ({len(data)} bytes)")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    out: list[RecordedMessage] = []
    statistics = None
    reader = StreamReader(io.BytesIO(data), validate_crcs=True, emit_chunks=True, record_size_limit=len(data))

    def take(record) -> None:
        nonlocal statistics
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Statistics):
            statistics = record
        elif isinstance(record, Metadata) and record.name == "segman":
            copy.update(record.metadata)
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            schema = schemas.get(channel.schema_id) if channel is not None else None
            if schema is None:
                raise BagError(f"{name}: a message on an unknown channel or schema")
            out.append(RecordedMessage(channel.topic, schema.name, record.log_time, bytes(record.data),
                                       schema.data.decode("utf-8", "replace")))
    try:
        for record in reader.records:
            if isinstance(record, Chunk):
                if record.uncompressed_size > MAX_CHUNK_BYTES:
                    raise BagError(f"{name}: a chunk claims {record.uncompressed_size} bytes uncompressed")
                for inner in breakup_chunk(record, validate_crc=True):
                    take(inner)
            else:
                take(record)
    except BagError:
        raise
    except Exception as exc:  # the mcap and zstd libraries raise many kinds on a corrupt file
        detail = str(exc).strip().splitlines()[0][:160] if str(exc).strip() else ""
        raise BagError(f"{name}: corrupt mcap ({type(exc).__name__}{': ' + detail if detail else ''})") from None
    if not _summary_crc_ok(data):
        raise BagError(f"{name}: summary CRC mismatch")
    if statistics is None:
        raise BagError(f"{name}: no summary statistics")
    if statistics.message_count != len(out):
        raise BagError(f"{name}: summary counts {statistics.message_count} messages, the file holds {len(out)}")
    for channel in channels.values():
        schema = schemas.get(channel.schema_id)
        expected = topics.get(channel.topic)
        if expected is None or schema is None or schema.name != expected[0]:
            raise BagError(f"{name}: channel {channel.topic!r} is not in metadata.yaml as recorded")
    counts: dict[str, int] = {}
    for m in out:
        counts[m.topic] = counts.get(m.topic, 0) + 1
    for topic, (_type, count) in topics.items():
        if counts.get(topic, 0) != count:
            raise BagError(f"{name}: metadata.yaml counts {count} messages on {topic!r}, "
                           f"the file holds {counts.get(topic, 0)}")
    return out


def read_bag(path: str | os.PathLike) -> tuple[list[RecordedMessage], dict[str, str]]:
    """``read_bag_with_copy`` without the mcap files' copy of the custom data."""
    messages, custom, _copy = read_bag_with_copy(path)
    return messages, custom


def read_bag_with_copy(path: str | os.PathLike) -> tuple[list[RecordedMessage], dict[str, str], dict[str, str]]:
    """Messages of a bag folder written by ``write_bag`` (in log-time order), its custom data
    (metadata.yaml's) and the mcap files' copy of it (their "segman" metadata records; empty when
    there are none).

    Raises ``BagError`` (one line) for anything wrong with the bag: a missing path, a file given
    for a folder, missing or malformed metadata, a file outside the folder, a truncated or corrupt
    mcap (chunk, data-section and summary CRCs), or counts that disagree with the metadata."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag folder")
    if not path.is_dir():
        raise BagError(f"{path}: not a bag folder (a bag is a folder with metadata.yaml)")
    info = _metadata(path)
    topics: dict[str, tuple[str, int]] = {}
    for entry in info["topics_with_message_count"]:
        try:
            meta = entry["topic_metadata"]
            topic, tname, count = meta["name"], meta["type"], entry["message_count"]
        except (TypeError, KeyError):
            raise BagError(f"{path.name}: malformed topics_with_message_count entry") from None
        if not (isinstance(topic, str) and isinstance(tname, str) and isinstance(count, int)):
            raise BagError(f"{path.name}: malformed topics_with_message_count entry")
        topics[topic] = (tname, count)
    messages: list[RecordedMessage] = []
    copy: dict[str, str] = {}
    for rel in info["relative_file_paths"]:
        messages.extend(_read_mcap(path, _bag_file(path, rel), topics, copy))
    messages.sort(key=lambda m: m.time_ns)
    return messages, {k: str(v) for k, v in (info.get("custom_data") or {}).items()}, copy


REQUEST_RECEIVED, RESPONSE_SENT = 1, 2  # service_msgs/ServiceEventInfo event types


def plan_messages(messages: list[RecordedMessage]):
    """(scene, request, response) of a plan bag, found by type so that every layout reads: the
    service events (``segman_msgs/srv/PlanManipulation_Event``), the request and response as
    messages of their own (the layout before), or an action goal and result. Missing parts are
    None; raises ``BagError`` when a message does not decode."""
    scene = request = response = None
    for m in messages:
        try:
            if m.type_name == "segman_msgs/msg/Scene":
                scene = m.to_ros()
            elif m.type_name in ("segman_msgs/srv/PlanManipulation_Request",
                                 "segman_msgs/action/PlanManipulation_Goal"):
                request = m.to_ros()
            elif m.type_name in ("segman_msgs/srv/PlanManipulation_Response",
                                 "segman_msgs/action/PlanManipulation_Result"):
                response = m.to_ros()
            elif m.type_name == "segman_msgs/srv/PlanManipulation_Event":
                event = m.to_ros()
                if len(event.request):
                    request = event.request[0]
                if len(event.response):
                    response = event.response[0]
        except Exception as exc:  # CDR that does not decode as its type
            raise BagError(f"{m.topic}: a {m.type_name} message does not decode "
                           f"({type(exc).__name__})") from None
    return scene, request, response
