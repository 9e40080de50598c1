"""rosbag2-compatible MCAP bags without rosbag2: a writer and a reader.

What a bag written here contains (the fields Jazzy's rosbag2 MCAP storage writes and reads,
``../shared/spec/toolchain.md`` "Bags without rosbag2"):

* a folder ``<bag>/`` with ``<bag>_0.mcap`` (``_1``, ``_2``, ... after a split) and ``metadata.yaml``
  (``rosbag2_bagfile_information``, version 9, storage ``mcap``, ``ros_distro``);
* MCAP header profile ``ros2``; one schema per message type, encoding ``ros2msg``, data = the
  installed ``share/<pkg>/msg/<Type>.msg`` text with its dependencies appended exactly as rosbag2's
  ``LocalMessageDefinitionSource`` does (depth first, each dependency once, in sorted order, after a
  line of 80 ``=`` and ``MSG: pkg/Type``);
* one channel per topic, message encoding ``cdr``, metadata ``offered_qos_profiles`` (the YAML
  rosbag2 writes: a list of dicts history, depth, reliability, durability, deadline, lifespan,
  liveliness, liveliness_lease_duration, avoid_ros_namespace_conventions) and ``topic_type_hash``
  (``RIHS01_...`` from ``share/<pkg>/msg/<Type>.json``);
* messages whose data are exactly ``rclpy.serialization.serialize_message(msg)``; log time = receive
  time [ns since the Unix epoch], publish time = the publisher's source time when known;
* a metadata record ``rosbag2`` with ``ROS_DISTRO``; chunks (zstd by default), message indexes,
  chunk indexes, statistics and summary offsets (the PyPI ``mcap`` writer does the encoding).

Crash safety (the guarantee the recorder documents): every chunk is written to the operating system
with one ``write`` call as soon as it is closed, chunks close when they reach ``chunk_size`` or when
``max_chunk_interval`` seconds have passed since the last flush, and each flush is followed by
``fsync`` when ``fsync=True``. After SIGKILL (or, with ``fsync``, power loss) a file therefore ends
somewhere after its last complete chunk: everything up to that chunk is readable with
``BagReader(path, recover=True)`` or with the ``mcap`` library's ``NonSeekingReader``; at most the
messages of the last ``max_chunk_interval`` seconds are lost.

This module has no rclpy node code. Typed reading and :meth:`BagWriter.write_message` import
``rclpy.serialization`` lazily; everything else works on bytes and plain dicts.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import os
import re
import struct
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml
import zstandard
from mcap.exceptions import McapError

#: libyaml's dumper when present (10x faster than PyYAML's: metadata.yaml is rewritten at each split).
_YAML_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)
#: What the mcap library raises on damaged or truncated data.
_READ_ERRORS = (McapError, ValueError, EOFError, KeyError, OSError, struct.error, zstandard.ZstdError)

#: rosbag2 metadata.yaml format version written (Jazzy writes 9).
METADATA_VERSION = 9
#: Distribution stored in the ``rosbag2`` metadata record and in metadata.yaml.
DEFAULT_ROS_DISTRO = 'jazzy'
#: Line separating a dependency in a ``ros2msg`` schema (80 ``=``).
DEFINITION_DELIMITER = '=' * 80
#: Default chunk size before compression [bytes] (the C++ mcap writer's, which rosbag2 uses).
DEFAULT_CHUNK_SIZE = 768 * 1024
#: Default longest time a message waits in an open chunk before it is written out [s].
DEFAULT_MAX_CHUNK_INTERVAL = 1.0
#: Smallest split size rosbag2's MCAP storage accepts [bytes].
MIN_SPLIT_SIZE = 1024
#: rmw's infinite duration, as rosbag2 stores it (``RMW_DURATION_INFINITE``).
INFINITE_SEC, INFINITE_NSEC = 9223372036, 854775807
INFINITE_NS = INFINITE_SEC * 1_000_000_000 + INFINITE_NSEC

_PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32',
    'int64', 'uint64', 'string', 'wstring',
})
# rosbag2's MSG_FIELD_TYPE_REGEX: the type at the start of a field line ("foo_msgs/Bar[] bar").
_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_ROS_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_2 = re.compile(rf'^({_ROS_NAME})/({_ROS_NAME})$')
_TYPE_3 = re.compile(rf'^({_ROS_NAME})/({_ROS_NAME})/({_ROS_NAME})$')

_QOS_KEYS = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan', 'liveliness',
             'liveliness_lease_duration', 'avoid_ros_namespace_conventions')
# rmw enum values (metadata version <= 8 stored these integers) -> rmw_qos_*_policy_to_str names.
_HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
_RELIABILITY = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown', 4: 'best_available'}
_DURABILITY = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown', 4: 'best_available'}
_LIVELINESS = {0: 'system_default', 1: 'automatic', 3: 'manual_by_topic', 4: 'unknown', 5: 'best_available'}
_POLICIES = {'history': _HISTORY, 'reliability': _RELIABILITY, 'durability': _DURABILITY,
             'liveliness': _LIVELINESS}


# --- errors ------------------------------------------------------------------------------------

class BagError(Exception):
    """Base of every error of this module."""


class BagNotFoundError(BagError, FileNotFoundError):
    """The bag path does not exist, or holds no MCAP file."""


class BagFormatError(BagError, ValueError):
    """A file is not a readable MCAP / rosbag2 bag (corrupt, truncated, wrong format)."""


class UnknownTypeError(BagError, LookupError):
    """A message type is not installed (no ``.msg`` in the ament index, or no Python module)."""

    def __init__(self, type_name: str, reason: str, topic: str | None = None) -> None:
        self.type_name = type_name
        self.topic = topic
        where = f' (topic {topic!r})' if topic else ''
        super().__init__(f'unknown message type {type_name!r}{where}: {reason}')


class UnknownTopicError(BagError, LookupError):
    """A topic asked for is not in the bag (the message lists the topics it has)."""

    def __init__(self, topic: str, available: Iterable[str]) -> None:
        self.topic = topic
        self.available = sorted(available)
        super().__init__(f'topic {topic!r} is not in the bag; it has {self.available}')


class BagWriteError(BagError, RuntimeError):
    """Misuse of a writer: closed, topic not added, output exists, ..."""


# --- message types and definitions ---------------------------------------------------------------

def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``'pkg/msg/Type'`` or ``'pkg/Type'`` → ``(pkg, 'msg', Type)``.

    Raises:
        UnknownTypeError: not a ROS interface type name.
    """
    m = _TYPE_3.match(type_name)
    if m:
        return m.group(1), m.group(2), m.group(3)
    m = _TYPE_2.match(type_name)
    if m:
        return m.group(1), 'msg', m.group(2)
    raise UnknownTypeError(type_name, "not a type name of the form 'pkg/msg/Type'")


def normalize_type_name(type_name: str) -> str:
    """``'pkg/Type'`` → ``'pkg/msg/Type'`` (the form rosbag2 stores)."""
    pkg, ns, name = split_type_name(type_name)
    return f'{pkg}/{ns}/{name}'


def _interface_file(type_name: str, extension: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    pkg, ns, name = split_type_name(type_name)
    try:
        share = get_package_share_directory(pkg)
    except PackageNotFoundError:
        raise UnknownTypeError(type_name, f'package {pkg!r} is not in the ament index '
                               f'(AMENT_PREFIX_PATH={os.environ.get("AMENT_PREFIX_PATH", "")!r})') from None
    path = Path(share) / ns / f'{name}{extension}'
    if not path.is_file():
        raise UnknownTypeError(type_name, f'{path} does not exist')
    return path


def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text of a type, as rosbag2 Jazzy writes it.

    The root ``.msg`` text, then for each dependency (depth first, each once, sorted by name as
    rosbag2's ``std::set``) a newline, 80 ``=``, ``MSG: pkg/Type`` and the dependency's text.

    Raises:
        UnknownTypeError: the type or one of its dependencies has no installed ``.msg`` file.
    """
    seen: set[str] = set()
    cache: dict[str, tuple[str, list[str]]] = {}

    def spec(name: str) -> tuple[str, list[str]]:
        if name not in cache:
            pkg = split_type_name(name)[0]
            text = _interface_file(name, '.msg').read_text()
            deps = set()
            for field_type in _MSG_FIELD_TYPE.findall(text):
                if field_type in _PRIMITIVE_TYPES:
                    continue
                deps.add(field_type if '/' in field_type else f'{pkg}/{field_type}')
            cache[name] = (text, sorted(deps))
        return cache[name]

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise UnknownTypeError(type_name, 'dependency recursion too deep')
        text, deps = spec(name)
        out = text
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                out += f'\n{DEFINITION_DELIMITER}\nMSG: {dep}\n' + append(dep, depth - 1)
        return out

    return append(type_name, 50)


def type_hash(type_name: str) -> str:
    """The ``RIHS01_...`` hash of a type from its installed ``share/<pkg>/msg/<Type>.json``.

    Raises:
        UnknownTypeError: no such file, or it does not list the type.
    """
    name = normalize_type_name(type_name)
    path = _interface_file(name, '.json')
    for entry in json.loads(path.read_text()).get('type_hashes', []):
        if entry.get('type_name') == name:
            return str(entry['hash_string'])
    raise UnknownTypeError(type_name, f'{path} has no type_hashes entry for it')


def message_class(type_name: str) -> type:
    """The generated Python class of a message type (``rosidl_runtime_py.get_message`` equivalent).

    Raises:
        UnknownTypeError: the package or the type is not importable.
    """
    pkg, ns, name = split_type_name(type_name)
    try:
        module = importlib.import_module(f'{pkg}.{ns}')
    except ImportError as exc:
        raise UnknownTypeError(type_name, f'cannot import {pkg}.{ns} ({exc})') from None
    cls = getattr(module, name, None)
    if cls is None:
        raise UnknownTypeError(type_name, f'{pkg}.{ns} has no {name}')
    return cls


def serialized_bytes(msg: Any) -> bytes:
    """``rclpy.serialization.serialize_message(msg)`` cut to the exact CDR length.

    With ``rmw_fastrtps_cpp`` (Jazzy), ``serialize_message`` returns the type support's *estimated*
    size: the CDR data followed by a few uninitialized bytes (JointState with two joints: 68 bytes of
    CDR, 76 returned). The wire, and therefore a raw subscription and rosbag2, carry only the 68;
    readers such as ``rosbags`` reject more than 3 trailing bytes. The exact length is the shortest
    prefix that rclpy's own deserializer accepts (a shorter one makes it read past the end), found by
    bisection, so no CDR is re-implemented here and the kept bytes are unchanged.
    """
    from rclpy.serialization import deserialize_message, serialize_message

    data = serialize_message(msg)
    cls = type(msg)

    def ok(n: int) -> bool:
        try:
            deserialize_message(data[:n], cls)
        except Exception:  # noqa: BLE001 - rclpy raises a plain RuntimeError/ValueError mix
            return False
        return True

    hi = len(data)  # accepted
    step = 1
    lo = hi - step
    while lo > 4 and ok(lo):  # gallop down: the overshoot is usually a few bytes
        hi = lo
        step *= 2
        lo = max(4, hi - step)
    if lo <= 4 and ok(4):
        return data[:4]
    while hi - lo > 1:  # invariant: ok(hi), not ok(lo)
        mid = (lo + hi) // 2
        if ok(mid):
            hi = mid
        else:
            lo = mid
    return data[:hi]


# --- QoS profiles (rosbag2's offered_qos_profiles) ------------------------------------------------

def _duration_dict(value: Any) -> dict[str, int]:
    if isinstance(value, Mapping):
        return {'sec': int(value['sec']), 'nsec': int(value['nsec'])}
    ns = int(getattr(value, 'nanoseconds', value))
    if ns >= INFINITE_NS:
        return {'sec': INFINITE_SEC, 'nsec': INFINITE_NSEC}
    sec, nsec = divmod(ns, 1_000_000_000)
    return {'sec': sec, 'nsec': nsec}


def _policy_name(key: str, value: Any) -> str:
    table = _POLICIES[key]
    if isinstance(value, str):
        name = value.lower()
        if name not in table.values():
            raise BagFormatError(f'offered_qos_profiles: unknown {key} {value!r}')
        return name
    if hasattr(value, 'name') and hasattr(value, 'value'):  # an rclpy policy enum
        return str(value.name).lower()
    if int(value) not in table:
        raise BagFormatError(f'offered_qos_profiles: unknown {key} {value!r}')
    return table[int(value)]


def qos_dict(profile: Any) -> dict[str, Any]:
    """One offered QoS profile as the dict rosbag2 stores (keys in rosbag2's order).

    Args:
        profile: An ``rclpy.qos.QoSProfile`` (policy enums, ``Duration``), or a mapping with the same
            keys (policies as rmw names or integers, durations as ``{sec, nsec}`` or nanoseconds).
    """
    get = (lambda k: profile[k]) if isinstance(profile, Mapping) else (lambda k: getattr(profile, k))
    out: dict[str, Any] = {}
    for k in _QOS_KEYS:
        v = get(k)
        if k in _POLICIES:
            out[k] = _policy_name(k, v)
        elif k in ('deadline', 'lifespan', 'liveliness_lease_duration'):
            out[k] = _duration_dict(v)
        elif k == 'depth':
            out[k] = int(v)
        else:
            out[k] = bool(v)
    return out


def dump_qos_profiles(profiles: Sequence[Any]) -> str:
    """Serialize offered QoS profiles as rosbag2 Jazzy does (yaml-cpp block style, no final newline)."""
    if not profiles:
        return ''
    return yaml.safe_dump([qos_dict(p) for p in profiles], default_flow_style=False,
                          sort_keys=False).rstrip('\n')


def parse_qos_profiles(value: str | Sequence[Mapping[str, Any]] | None) -> list[dict[str, Any]]:
    """Parse ``offered_qos_profiles`` (a YAML string, or the list of metadata.yaml version 9).

    Accepts both the version-9 names (``reliable``) and the version-8 integers.

    Raises:
        BagFormatError: not a list of QoS dicts.
    """
    if not value:
        return []
    if isinstance(value, str):
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            raise BagFormatError(f'offered_qos_profiles is not YAML: {exc}') from None
    if not isinstance(value, list):
        raise BagFormatError(f'offered_qos_profiles is not a list: {value!r}')
    try:
        return [qos_dict(p) for p in value]
    except (KeyError, TypeError, ValueError) as exc:
        raise BagFormatError(f'offered_qos_profiles malformed ({exc!r}): {value!r}') from None


# --- topic and bag information -------------------------------------------------------------------

@dataclasses.dataclass
class TopicInfo:
    """One topic of a bag (rosbag2's ``topic_metadata`` plus its message count).

    Attributes:
        name: Fully qualified topic name (``/joint_states``).
        type: ``pkg/msg/Type``.
        serialization_format: ``cdr``.
        offered_qos_profiles: The publishers' QoS, as dicts (:func:`qos_dict`).
        type_description_hash: ``RIHS01_...`` ('' when unknown).
        message_count: Messages in the bag.
        schema_encoding: ``ros2msg`` (or ``ros2idl`` / '' for bags from elsewhere).
        schema: The schema text.
    """

    name: str
    type: str
    serialization_format: str = 'cdr'
    offered_qos_profiles: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    type_description_hash: str = ''
    message_count: int = 0
    schema_encoding: str = 'ros2msg'
    schema: str = ''


@dataclasses.dataclass
class FileInfo:
    """One ``.mcap`` file of a bag (metadata.yaml ``files``); times in ns since the Unix epoch."""

    path: str
    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0


@dataclasses.dataclass
class BagSummary:
    """What a writer wrote: files, counts, bytes, times [ns since the Unix epoch]."""

    path: str
    files: list[FileInfo]
    topics: list[TopicInfo]
    message_count: int
    bytes_written: int
    starting_time_ns: int
    duration_ns: int


def metadata_dict(path: Path, files: Sequence[FileInfo], topics: Sequence[TopicInfo], ros_distro: str,
                  custom_data: Mapping[str, str] | None = None) -> dict[str, Any]:
    """``metadata.yaml`` content (``rosbag2_bagfile_information``, version 9) for a finished bag."""
    counted = [f for f in files if f.message_count]
    start = min((f.starting_time_ns for f in counted), default=0)
    end = max((f.starting_time_ns + f.duration_ns for f in counted), default=0)
    return {'rosbag2_bagfile_information': {
        'version': METADATA_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': max(0, end - start)},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(f.message_count for f in files),
        'topics_with_message_count': [
            {'topic_metadata': {
                'name': t.name,
                'type': t.type,
                'serialization_format': t.serialization_format,
                'offered_qos_profiles': [qos_dict(q) for q in t.offered_qos_profiles],
                'type_description_hash': t.type_description_hash,
            }, 'message_count': t.message_count}
            for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f.path for f in files],
        'files': [{'path': f.path,
                   'starting_time': {'nanoseconds_since_epoch': f.starting_time_ns},
                   'duration': {'nanoseconds': f.duration_ns},
                   'message_count': f.message_count} for f in files],
        # An empty map, not null: rosbag2 decodes custom_data as a string map.
        'custom_data': dict(custom_data) if custom_data else {},
        'ros_distro': ros_distro,
    }}


# --- writer --------------------------------------------------------------------------------------

class _SyncFile:
    """An unbuffered output file: every ``write`` reaches the operating system at once.

    The mcap writer buffers a chunk in memory and writes it with one call, so after SIGKILL the
    file holds every chunk closed so far, complete.
    """

    def __init__(self, path: Path) -> None:
        self._f = open(path, 'xb', buffering=0)  # noqa: SIM115 - closed in close()
        self._pos = 0

    def write(self, data: bytes | memoryview) -> int:
        view = memoryview(data)
        while view.nbytes:
            n = self._f.write(view)
            view = view[n:]
        self._pos += len(data)
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:  # nothing is buffered here
        pass

    def fsync(self) -> None:
        os.fsync(self._f.fileno())

    def close(self) -> None:
        self._f.close()


class BagWriter:
    """Write a rosbag2 bag folder of MCAP files (see the module docstring for the format).

    Use as a context manager, or call :meth:`close`. Not thread-safe: one thread writes (the
    recorder feeds a writer thread through a queue).

    Args:
        path: Bag folder to create (must not exist, or be an empty folder). Files are named
            ``<folder name>_<i>.mcap`` as rosbag2 names them.
        compression: ``'zstd'`` (default), ``'lz4'`` or ``'none'`` (chunk compression).
        chunk_size: Close a chunk when its uncompressed size passes this [bytes].
        max_chunk_interval: Close a chunk at the latest this long after the last flush [s]
            (bounds what a crash can lose); 0 = only by size.
        max_bag_size: Split to a new file when the current one reaches this size [bytes]; 0 = never.
        max_bag_duration: Split when the current file spans this much log time [s]; 0 = never.
        fsync: ``fsync`` the file after every time-based flush, split and close (power-loss safety).
        ros_distro: Stored in the ``rosbag2`` metadata record; default ``$ROS_DISTRO`` or ``jazzy``.
        library: MCAP header library string.
        custom_data: metadata.yaml ``custom_data``.

    Raises:
        BagWriteError: the path exists and is not an empty folder; a bad option.
    """

    def __init__(self, path: str | os.PathLike, *, compression: str = 'zstd',
                 chunk_size: int = DEFAULT_CHUNK_SIZE, max_chunk_interval: float = DEFAULT_MAX_CHUNK_INTERVAL,
                 max_bag_size: int = 0, max_bag_duration: float = 0.0, fsync: bool = True,
                 ros_distro: str | None = None, library: str | None = None,
                 custom_data: Mapping[str, str] | None = None) -> None:
        from mcap.writer import CompressionType

        self.path = Path(path)
        kinds = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4, 'none': CompressionType.NONE,
                 '': CompressionType.NONE}
        if compression not in kinds:
            raise BagWriteError(f'compression must be one of zstd, lz4, none; got {compression!r}')
        if max_bag_size and max_bag_size < MIN_SPLIT_SIZE:
            raise BagWriteError(f'max_bag_size must be 0 or >= {MIN_SPLIT_SIZE} bytes; got {max_bag_size}')
        if chunk_size <= 0 or max_chunk_interval < 0 or max_bag_duration < 0:
            raise BagWriteError('chunk_size must be > 0, max_chunk_interval and max_bag_duration >= 0')
        if self.path.exists() and not (self.path.is_dir() and not any(self.path.iterdir())):
            raise BagWriteError(f'output {str(self.path)!r} already exists')
        self.path.mkdir(parents=True, exist_ok=True)
        self._compression = kinds[compression]
        self._chunk_size = int(chunk_size)
        self._max_chunk_interval = float(max_chunk_interval)
        self._max_bag_size = int(max_bag_size)
        self._max_bag_duration_ns = int(max_bag_duration * 1e9)
        self._fsync = fsync
        self.ros_distro = ros_distro or os.environ.get('ROS_DISTRO') or DEFAULT_ROS_DISTRO
        self._library = library or f'pa10_msgs_py.bag (mcap-python {_mcap_version()})'
        self._custom_data = dict(custom_data) if custom_data else None
        self._topics: dict[str, TopicInfo] = {}
        self._schema_text: dict[str, str] = {}
        self._files: list[FileInfo] = []
        self._bytes_closed = 0
        self._closed = False
        self._file: _SyncFile | None = None
        self._mcap: Any = None
        self._schema_ids: dict[str, int] = {}
        self._channel_ids: dict[str, int] = {}
        self._file_end_ns = 0
        self._last_flush = time.monotonic()
        self._pending = 0
        self._open_file()

    # --- files ---

    def _open_file(self) -> None:
        from mcap.writer import IndexType, Writer

        info = FileInfo(path=f'{self.path.name}_{len(self._files)}.mcap')
        self._files.append(info)
        self._file = _SyncFile(self.path / info.path)
        self._mcap = Writer(self._file, chunk_size=self._chunk_size, compression=self._compression,
                            index_types=IndexType.ALL, use_chunking=True, use_statistics=True,
                            use_summary_offsets=True, enable_crcs=True)
        self._mcap.start(profile='ros2', library=self._library)
        self._mcap.add_metadata('rosbag2', {'ROS_DISTRO': self.ros_distro})
        self._schema_ids.clear()
        self._channel_ids.clear()
        for topic in self._topics.values():
            self._register(topic)
        self._last_flush = time.monotonic()
        self._pending = 0

    def _register(self, topic: TopicInfo) -> None:
        if topic.type not in self._schema_ids:
            self._schema_ids[topic.type] = self._mcap.register_schema(
                topic.type, topic.schema_encoding, topic.schema.encode())
        self._channel_ids[topic.name] = self._mcap.register_channel(
            topic.name, topic.serialization_format, self._schema_ids[topic.type],
            {'offered_qos_profiles': dump_qos_profiles(topic.offered_qos_profiles),
             'topic_type_hash': topic.type_description_hash})

    def _finish_file(self) -> None:
        assert self._file is not None
        self._mcap.finish()
        if self._fsync:
            self._file.fsync()
        self._bytes_closed += self._file.tell()
        self._file.close()
        self._file = None

    def _split(self) -> None:
        self._finish_file()
        self._open_file()
        self._write_metadata()

    # --- public API ---

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Topics added so far (name → :class:`TopicInfo`, with running message counts)."""
        return self._topics

    @property
    def files(self) -> list[FileInfo]:
        """Files written so far (the last one is open)."""
        return self._files

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(f.message_count for f in self._files)

    @property
    def bytes_written(self) -> int:
        """Bytes handed to the operating system so far, over all files."""
        return self._bytes_closed + (self._file.tell() if self._file is not None else 0)

    def add_topic(self, name: str, type_name: str, offered_qos_profiles: Sequence[Any] = (),
                  type_description_hash: str | None = None, definition: str | None = None,
                  definition_encoding: str = 'ros2msg') -> TopicInfo:
        """Add a topic (a channel, and its type's schema if new).

        Args:
            name: Topic name; a leading ``/`` is added when missing.
            type_name: ``pkg/msg/Type`` (or ``pkg/Type``).
            offered_qos_profiles: The publishers' QoS profiles (rclpy ``QoSProfile`` or dicts).
            type_description_hash: ``RIHS01_...``; default: from the installed ``.json``.
            definition: ``ros2msg`` schema text; default: from the installed ``.msg`` files.
            definition_encoding: Schema encoding of ``definition`` (``ros2msg``, ``ros2idl``).

        Raises:
            UnknownTypeError: the type is not installed (and no definition/hash was given).
            BagWriteError: the writer is closed, or the topic exists with another type.
        """
        self._check_open()
        name = name if name.startswith('/') else '/' + name
        type_name = normalize_type_name(type_name)
        if name in self._topics:
            if self._topics[name].type != type_name:
                raise BagWriteError(f'topic {name!r} already added with type {self._topics[name].type!r}')
            return self._topics[name]
        if definition is None:
            if type_name not in self._schema_text:
                try:
                    self._schema_text[type_name] = message_definition(type_name)
                except UnknownTypeError as exc:
                    raise UnknownTypeError(type_name, str(exc).split(': ', 1)[-1], topic=name) from None
            definition = self._schema_text[type_name]
        if type_description_hash is None:
            type_description_hash = type_hash(type_name)
        topic = TopicInfo(name=name, type=type_name, offered_qos_profiles=[qos_dict(q) for q in offered_qos_profiles],
                          type_description_hash=type_description_hash, schema=definition,
                          schema_encoding=definition_encoding)
        self._topics[name] = topic
        self._register(topic)
        return topic

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Write one serialized (CDR) message.

        Args:
            topic: A topic added with :meth:`add_topic` (leading ``/`` optional).
            data: Exactly ``rclpy.serialization.serialize_message(msg)``.
            log_time_ns: Receive time [ns since the Unix epoch].
            publish_time_ns: Publisher's send time [ns]; default ``log_time_ns``.

        Raises:
            BagWriteError: closed writer, or a topic never added.
        """
        cid = self._channel_ids.get(topic)
        if cid is None:
            self._check_open()
            cid = self._channel_ids.get('/' + topic)
            if cid is None:
                raise BagWriteError(f'topic {topic!r} was not added (add_topic first)')
            topic = '/' + topic
        info = self._files[-1]
        if info.message_count == 0:
            info.starting_time_ns = log_time_ns
            self._file_end_ns = log_time_ns
        elif ((self._max_bag_size and self._file.tell() >= self._max_bag_size)  # type: ignore[union-attr]
              or (self._max_bag_duration_ns and log_time_ns - info.starting_time_ns >= self._max_bag_duration_ns)):
            self._split()
            cid = self._channel_ids[topic]
            info = self._files[-1]
            info.starting_time_ns = log_time_ns
            self._file_end_ns = log_time_ns
        self._mcap.add_message(cid, log_time_ns, data, log_time_ns if publish_time_ns is None else publish_time_ns, 0)
        info.message_count += 1
        if log_time_ns > self._file_end_ns:
            self._file_end_ns = log_time_ns
        if log_time_ns < info.starting_time_ns:
            info.starting_time_ns = log_time_ns
        info.duration_ns = self._file_end_ns - info.starting_time_ns
        self._topics[topic].message_count += 1
        self._pending += 1
        if self._max_chunk_interval:
            self.flush_if_due()

    def write_message(self, topic: str, msg: Any, log_time_ns: int | None = None,
                      publish_time_ns: int | None = None) -> None:
        """Serialize an rclpy message and :meth:`write` it (log time default: now [ns]).

        The data written are ``serialize_message(msg)`` cut to :func:`serialized_bytes`'s exact CDR
        length, i.e. the bytes a raw subscription receives for ``msg``.
        """
        self.write(topic, serialized_bytes(msg), time.time_ns() if log_time_ns is None else log_time_ns,
                   publish_time_ns)

    def flush_if_due(self) -> bool:
        """Flush if messages have waited ``max_chunk_interval`` in the open chunk; True if it did."""
        if self._pending and self._max_chunk_interval and \
                time.monotonic() - self._last_flush >= self._max_chunk_interval:
            self.flush()
            return True
        return False

    def flush(self) -> None:
        """Close the open chunk, write it to the OS and ``fsync`` (if enabled)."""
        self._check_open()
        self._mcap.flush()
        if self._fsync:
            self._file.fsync()  # type: ignore[union-attr]
        self._last_flush = time.monotonic()
        self._pending = 0

    def close(self) -> BagSummary:
        """Finish the last file (summary, indexes, footer) and write ``metadata.yaml``. Idempotent."""
        if not self._closed:
            self._finish_file()
            self._closed = True
            self._write_metadata()
        return self.summary()

    def summary(self) -> BagSummary:
        """Counts and times written so far."""
        counted = [f for f in self._files if f.message_count]
        start = min((f.starting_time_ns for f in counted), default=0)
        end = max((f.starting_time_ns + f.duration_ns for f in counted), default=0)
        return BagSummary(path=str(self.path), files=[dataclasses.replace(f) for f in self._files],
                          topics=[dataclasses.replace(t) for t in self._topics.values()],
                          message_count=self.message_count, bytes_written=self.bytes_written,
                          starting_time_ns=start, duration_ns=max(0, end - start))

    def _write_metadata(self) -> None:
        meta = metadata_dict(self.path, self._files, list(self._topics.values()), self.ros_distro, self._custom_data)
        tmp = self.path / 'metadata.yaml.tmp'
        tmp.write_text(yaml.dump(meta, Dumper=_YAML_DUMPER, default_flow_style=False, sort_keys=False))
        tmp.replace(self.path / 'metadata.yaml')

    def _check_open(self) -> None:
        if self._closed:
            raise BagWriteError(f'bag {str(self.path)!r} is closed')

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()


def _mcap_version() -> str:
    from importlib.metadata import version

    return version('mcap')


# --- reader --------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class RawMessage:
    """One message as stored: topic, serialized CDR bytes, times [ns since the Unix epoch]."""

    topic: str
    type: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int


@dataclasses.dataclass
class _FileScan:
    path: Path
    schemas: dict[int, Any]
    channels: dict[int, Any]
    counts: dict[int, int]
    start_ns: int
    end_ns: int
    ros_distro: str | None
    profile: str
    library: str
    complete: bool
    recovered_bytes: int
    error: str = ''


def _natural_key(p: Path) -> tuple:
    return tuple(int(t) if t.isdigit() else t for t in re.split(r'(\d+)', p.name))


class BagReader:
    """Read a rosbag2 MCAP bag: ours, one made by rosbag2 or by ``rosbags``, or a lone ``.mcap``.

    Args:
        path: A bag folder (with ``metadata.yaml``, or just ``*.mcap`` files), or one ``.mcap`` file.
        recover: Read files that were never finished (recorder killed, power loss) up to their
            last complete chunk, by scanning them from the start instead of using their summary.
            :attr:`truncated` then says whether anything was cut off.

    Raises:
        BagNotFoundError: the path does not exist or holds no ``.mcap`` file.
        BagFormatError: a file is not MCAP, not profile ``ros2``, or (without ``recover``)
            incomplete or corrupt.
    """

    def __init__(self, path: str | os.PathLike, recover: bool = False) -> None:
        self.path = Path(path)
        self.recover = recover
        if not self.path.exists():
            raise BagNotFoundError(f'no such bag: {str(self.path)!r}')
        self.metadata: dict[str, Any] | None = None
        if self.path.is_dir():
            meta_path = self.path / 'metadata.yaml'
            files: list[Path] = []
            if meta_path.is_file():
                try:
                    self.metadata = yaml.safe_load(meta_path.read_text())['rosbag2_bagfile_information']
                except (yaml.YAMLError, KeyError, TypeError) as exc:
                    raise BagFormatError(f'{meta_path}: not a rosbag2 metadata.yaml ({exc!r})') from None
                if self.metadata.get('storage_identifier', 'mcap') != 'mcap':
                    raise BagFormatError(f'{self.path}: storage {self.metadata["storage_identifier"]!r} '
                                         'is not supported (only mcap)')
                files = [self.path / p for p in self.metadata.get('relative_file_paths', [])]
                files = [p if p.exists() else self.path / p.name for p in files]
                missing = [str(p) for p in files if not p.exists()]
                if missing and not recover:
                    raise BagNotFoundError(f'{self.path}: files listed in metadata.yaml are missing: {missing}')
                files = [p for p in files if p.exists()]
                # A recorder killed after a split leaves files that metadata.yaml does not list yet.
                if recover:
                    files += [p for p in sorted(self.path.glob('*.mcap'), key=_natural_key) if p not in files]
            else:
                files = sorted(self.path.glob('*.mcap'), key=_natural_key)
            if not files:
                raise BagNotFoundError(f'{str(self.path)!r} holds no .mcap file')
        else:
            if self.path.suffix != '.mcap':
                raise BagFormatError(f'{str(self.path)!r} is not an MCAP file (expected a .mcap file or a bag folder)')
            files = [self.path]
        self._scans = [self._scan(p) for p in files]
        self._topics = self._collect_topics()

    # --- scanning ---

    def _scan(self, path: Path) -> _FileScan:
        from mcap.reader import SeekingReader

        with open(path, 'rb') as f:
            head = f.read(8)
            if head != b'\x89MCAP0\r\n':
                raise BagFormatError(f'{path}: not an MCAP file (bad magic {head!r})')
            if self.recover:
                return self._scan_stream(path)
            f.seek(0)
            try:
                reader = SeekingReader(f, validate_crcs=True)
                header = reader.get_header()
                summary = reader.get_summary()
                if summary is None:
                    return self._scan_stream(path, strict=True)
                distro = None
                for md in reader.iter_metadata():
                    if md.name == 'rosbag2' and 'ROS_DISTRO' in md.metadata:
                        distro = md.metadata['ROS_DISTRO']
                stats = summary.statistics
            except _READ_ERRORS as exc:
                raise BagFormatError(f'{path}: not a complete MCAP file ({type(exc).__name__}: {exc}); '
                                     'a recording that was killed can be read with recover=True') from None
        self._check_profile(path, header.profile)
        counts = dict(stats.channel_message_counts) if stats else {}
        return _FileScan(path, dict(summary.schemas), dict(summary.channels), counts,
                         stats.message_start_time if stats else 0, stats.message_end_time if stats else 0,
                         distro, header.profile, header.library, True, path.stat().st_size)

    @staticmethod
    def _check_profile(path: Path, profile: str) -> None:
        if profile != 'ros2':
            raise BagFormatError(f'{path}: MCAP profile is {profile!r}, not ros2')

    def _scan_stream(self, path: Path, strict: bool = False) -> _FileScan:
        """Read a file record by record (no summary needed); stop at the first damaged record."""
        scan = _FileScan(path, {}, {}, {}, 0, 0, None, '', '', False, 0)
        first = True
        for record, end, error in self._records(path):
            if error:
                if strict:
                    raise BagFormatError(f'{path}: corrupt or truncated MCAP ({error}); '
                                         'a recording that was killed can be read with recover=True')
                scan.error = error
                break
            scan.recovered_bytes = end
            self._note(scan, record, first)
            first = False
        else:
            scan.complete = True
            scan.recovered_bytes = path.stat().st_size
        if first:
            raise BagFormatError(f'{path}: no MCAP header')
        self._check_profile(path, scan.profile)
        return scan

    @staticmethod
    def _note(scan: _FileScan, record: Any, first: bool) -> None:
        from mcap.records import Channel, Header, Message, Metadata, Schema

        if isinstance(record, Header):
            scan.profile, scan.library = record.profile, record.library
        elif isinstance(record, Schema):
            scan.schemas[record.id] = record
        elif isinstance(record, Channel):
            scan.channels[record.id] = record
        elif isinstance(record, Message):
            scan.counts[record.channel_id] = scan.counts.get(record.channel_id, 0) + 1
            if not scan.start_ns or record.log_time < scan.start_ns:
                scan.start_ns = record.log_time
            scan.end_ns = max(scan.end_ns, record.log_time)
        elif isinstance(record, Metadata) and record.name == 'rosbag2':
            scan.ros_distro = record.metadata.get('ROS_DISTRO', scan.ros_distro)

    @staticmethod
    def _records(path: Path) -> Iterator[tuple[Any, int, str]]:
        """(record, file offset after it, '' or an error) for every record of a file, chunks expanded.

        A damaged record (truncated, bad CRC, bad compression) ends the iteration with an error
        entry; every record before it has been yielded.
        """
        from mcap.records import Chunk
        from mcap.stream_reader import StreamReader, breakup_chunk

        with open(path, 'rb') as f:
            reader = StreamReader(f, emit_chunks=True, validate_crcs=True)
            it = reader.records
            while True:
                try:
                    record = next(it)
                    if isinstance(record, Chunk):
                        inner = breakup_chunk(record, validate_crc=True)
                except StopIteration:
                    return
                except _READ_ERRORS as exc:
                    yield None, f.tell(), f'{type(exc).__name__}: {exc}'.rstrip(': ') + \
                        f' at byte {f.tell()} of {path.stat().st_size}'
                    return
                if isinstance(record, Chunk):
                    for r in inner:
                        yield r, f.tell(), ''
                else:
                    yield record, f.tell(), ''

    def _collect_topics(self) -> dict[str, TopicInfo]:
        topics: dict[str, TopicInfo] = {}
        for scan in self._scans:
            for cid, ch in scan.channels.items():
                schema = scan.schemas.get(ch.schema_id)
                type_name = schema.name if schema is not None else ''
                if ch.topic not in topics:
                    topics[ch.topic] = TopicInfo(
                        name=ch.topic, type=type_name, serialization_format=ch.message_encoding,
                        offered_qos_profiles=parse_qos_profiles(ch.metadata.get('offered_qos_profiles', '')),
                        type_description_hash=ch.metadata.get('topic_type_hash', ''),
                        schema_encoding=schema.encoding if schema is not None else '',
                        schema=schema.data.decode(errors='replace') if schema is not None else '')
                topics[ch.topic].message_count += scan.counts.get(cid, 0)
        if self.metadata:  # bags from elsewhere may carry QoS / hashes only in metadata.yaml
            for entry in self.metadata.get('topics_with_message_count') or []:
                tm = entry.get('topic_metadata', {})
                t = topics.get(tm.get('name'))
                if t is None:
                    continue
                if not t.offered_qos_profiles:
                    t.offered_qos_profiles = parse_qos_profiles(tm.get('offered_qos_profiles'))
                if not t.type_description_hash:
                    t.type_description_hash = tm.get('type_description_hash', '') or ''
        return topics

    # --- information ---

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Topic name → :class:`TopicInfo` (counts summed over files)."""
        return self._topics

    @property
    def files(self) -> list[Path]:
        """The ``.mcap`` files read, in order."""
        return [s.path for s in self._scans]

    @property
    def message_count(self) -> int:
        """Messages in the bag (in the readable part, when recovering)."""
        return sum(t.message_count for t in self._topics.values())

    @property
    def start_time_ns(self) -> int:
        """Log time of the first message [ns since the Unix epoch] (0 for an empty bag)."""
        starts = [s.start_ns for s in self._scans if sum(s.counts.values())]
        return min(starts, default=0)

    @property
    def end_time_ns(self) -> int:
        """Log time of the last message [ns]."""
        return max((s.end_ns for s in self._scans if sum(s.counts.values())), default=0)

    @property
    def duration_ns(self) -> int:
        """``end_time_ns - start_time_ns`` [ns]."""
        return self.end_time_ns - self.start_time_ns

    @property
    def ros_distro(self) -> str | None:
        """``ROS_DISTRO`` of the ``rosbag2`` metadata record (or metadata.yaml)."""
        for s in self._scans:
            if s.ros_distro:
                return s.ros_distro
        return (self.metadata or {}).get('ros_distro')

    @property
    def truncated(self) -> bool:
        """True when a file was incomplete (only meaningful with ``recover=True``)."""
        return any(not s.complete for s in self._scans)

    @property
    def recovery_report(self) -> list[tuple[str, int, int, str]]:
        """Per file: (path, readable bytes, file size, error or '')."""
        return [(str(s.path), s.recovered_bytes, s.path.stat().st_size, s.error) for s in self._scans]

    def resolve_topics(self, topics: Iterable[str] | str | None) -> set[str] | None:
        """Topic names as stored (leading ``/`` added when needed); None stays None (all).

        Raises:
            UnknownTopicError: a topic not in the bag.
        """
        if topics is None:
            return None
        if isinstance(topics, str):
            topics = [topics]
        out = set()
        for t in topics:
            name = t if t.startswith('/') or t in self._topics else '/' + t
            if name not in self._topics:
                raise UnknownTopicError(t, self._topics)
            out.add(name)
        return out

    # --- messages ---

    def raw_messages(self, topics: Iterable[str] | str | None = None, start_ns: int | None = None,
                     end_ns: int | None = None) -> Iterator[RawMessage]:
        """Stored messages in log-time order (file by file; in file order when recovering).

        Args:
            topics: Only these topics (leading ``/`` optional); default all.
            start_ns: First log time included [ns].
            end_ns: Log times before this are included [ns].

        Raises:
            UnknownTopicError: a topic not in the bag.
            BagFormatError: a damaged record (without ``recover``).
        """
        wanted = self.resolve_topics(topics)
        for scan in self._scans:
            if scan.complete and not self.recover:
                yield from self._iter_seeking(scan, wanted, start_ns, end_ns)
            else:
                yield from self._iter_stream(scan, wanted, start_ns, end_ns)

    def _iter_seeking(self, scan: _FileScan, wanted: set[str] | None, start_ns: int | None,
                      end_ns: int | None) -> Iterator[RawMessage]:
        from mcap.reader import SeekingReader

        with open(scan.path, 'rb') as f:
            reader = SeekingReader(f, validate_crcs=True)
            try:
                for schema, channel, message in reader.iter_messages(
                        topics=list(wanted) if wanted is not None else None, start_time=start_ns,
                        end_time=end_ns, log_time_order=True):
                    yield RawMessage(channel.topic, schema.name if schema else '', message.data,
                                     message.log_time, message.publish_time)
            except _READ_ERRORS as exc:
                raise BagFormatError(f'{scan.path}: corrupt MCAP data ({type(exc).__name__}: {exc}); '
                                     'try recover=True to read up to the damage') from None

    def _iter_stream(self, scan: _FileScan, wanted: set[str] | None, start_ns: int | None,
                     end_ns: int | None) -> Iterator[RawMessage]:
        from mcap.records import Message

        for record, _end, error in self._records(scan.path):
            if error:
                return
            if isinstance(record, Message):
                ch = scan.channels.get(record.channel_id)
                if ch is None:
                    continue
                if wanted is not None and ch.topic not in wanted:
                    continue
                if (start_ns is not None and record.log_time < start_ns) or \
                        (end_ns is not None and record.log_time >= end_ns):
                    continue
                schema = scan.schemas.get(ch.schema_id)
                yield RawMessage(ch.topic, schema.name if schema else '', record.data, record.log_time,
                                 record.publish_time)

    def messages(self, topics: Iterable[str] | str | None = None, start_ns: int | None = None,
                 end_ns: int | None = None, dynamic: bool = False) -> Iterator[tuple[str, Any, int]]:
        """``(topic, message, log_time_ns)`` in log-time order, deserialized.

        Args:
            topics, start_ns, end_ns: As :meth:`raw_messages`.
            dynamic: Decode from the bag's own schemas with ``mcap_ros2`` (objects with the message's
                attributes) instead of the installed rclpy types, for bags with types not installed here.

        Raises:
            UnknownTypeError: a selected topic's type is not installed (and ``dynamic`` is False).
        """
        wanted = self.resolve_topics(topics)
        selected = [t for t in self._topics.values() if wanted is None or t.name in wanted]
        if dynamic:
            decode = self._dynamic_decoder()
        else:
            from rclpy.serialization import deserialize_message

            classes = {}
            for t in selected:
                try:
                    classes[t.name] = message_class(t.type)
                except UnknownTypeError as exc:
                    raise UnknownTypeError(t.type, str(exc).split(': ', 1)[-1] +
                                           '; read it with dynamic=True or raw_messages()', topic=t.name) from None

            def decode(raw: RawMessage) -> Any:
                return deserialize_message(raw.data, classes[raw.topic])

        for raw in self.raw_messages(wanted, start_ns, end_ns):
            yield raw.topic, decode(raw), raw.log_time_ns

    def _dynamic_decoder(self):
        from mcap.records import Schema
        from mcap_ros2.decoder import DecoderFactory

        factory = DecoderFactory()
        decoders: dict[str, Any] = {}
        for t in self._topics.values():
            schema = Schema(id=0, name=t.type, encoding=t.schema_encoding, data=t.schema.encode())
            decoders[t.name] = factory.decoder_for(t.serialization_format, schema)

        def decode(raw: RawMessage) -> Any:
            dec = decoders.get(raw.topic)
            if dec is None:
                raise UnknownTypeError(self._topics[raw.topic].type, 'no ros2msg schema in the bag', raw.topic)
            return dec(raw.data)

        return decode

    def close(self) -> None:
        """Nothing stays open between calls; kept for the context-manager protocol."""

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()


def recover_bag(src: str | os.PathLike, dst: str | os.PathLike, **writer_options: Any) -> BagSummary:
    """Rewrite a bag whose recorder was killed into a complete one (what ``ros2 bag reindex`` is for).

    Reads ``src`` with ``recover=True`` (every file up to its last complete chunk) and writes every
    readable message, with its topics' schemas, hashes and QoS, into a new bag folder ``dst`` with
    summary, indexes and ``metadata.yaml``, so that any reader (rosbags, ``ros2 bag play``) opens it.

    Args:
        src: The damaged bag folder or ``.mcap`` file.
        dst: The bag folder to create.
        **writer_options: :class:`BagWriter` options (compression, splitting, ...).

    Returns:
        The summary of ``dst``.
    """
    reader = BagReader(src, recover=True)
    with BagWriter(dst, ros_distro=reader.ros_distro, **writer_options) as w:
        for t in reader.topics.values():
            w.add_topic(t.name, t.type, t.offered_qos_profiles, type_description_hash=t.type_description_hash,
                        definition=t.schema, definition_encoding=t.schema_encoding)
        for raw in reader.raw_messages():
            w.write(raw.topic, raw.data, raw.log_time_ns, raw.publish_time_ns)
    return w.summary()


# --- numpy arrays for analysis -------------------------------------------------------------------

@dataclasses.dataclass
class BagArrays:
    """Fields of one topic as numpy arrays, one row per message.

    Attributes:
        topic: The topic.
        log_time: Receive times, ``(N,)`` int64 [ns since the Unix epoch].
        stamp: ``header.stamp`` as ``(N,)`` float64 [s] (NaN when the type has no header).
        fields: Field path → array, ``(N,)`` for scalars, ``(N, k)`` for fixed-length or equal-length
            numeric sequences and for nested messages (their numeric leaves, in declaration order).
    """

    topic: str
    log_time: np.ndarray
    stamp: np.ndarray
    fields: dict[str, np.ndarray]

    def __getitem__(self, field: str) -> np.ndarray:
        return self.fields[field]

    @property
    def time(self) -> np.ndarray:
        """Receive time relative to the first message, ``(N,)`` float64 [s]."""
        return (self.log_time - self.log_time[0]) * 1e-9 if len(self.log_time) else np.zeros(0)


def _leaves(value: Any) -> list[float]:
    if hasattr(value, 'get_fields_and_field_types'):
        out: list[float] = []
        for name in value.get_fields_and_field_types():
            out.extend(_leaves(getattr(value, name)))
        return out
    if isinstance(value, (str, bytes)):
        raise TypeError('non-numeric')
    if isinstance(value, (list, tuple)) or hasattr(value, '__len__'):
        out = []
        for v in value:
            out.extend(_leaves(v))
        return out
    return [float(value)]


def _field_value(msg: Any, path: str) -> Any:
    v = msg
    for part in path.split('.'):
        if not hasattr(v, part):
            raise BagError(f'{type(msg).__name__} has no field {path!r}')
        v = getattr(v, part)
    return v


def read_arrays(bag: str | os.PathLike | BagReader, topic: str, fields: Sequence[str], *,
                recover: bool = False, dynamic: bool = False) -> BagArrays:
    """Read fields of one topic into numpy arrays.

    Example:
        >>> a = read_arrays('session', 'joint_states', ['position', 'velocity'])
        >>> a['position'].shape          # (N, 7) [rad]
        >>> a.stamp, a.log_time          # (N,) header stamps [s], receive times [ns]

    Args:
        bag: A bag path or an open :class:`BagReader`.
        topic: Topic (leading ``/`` optional).
        fields: Dotted field paths (``position``, ``pose.position.x``, ``twist``).
        recover: As :class:`BagReader` (when ``bag`` is a path).
        dynamic: As :meth:`BagReader.messages`.

    Raises:
        UnknownTopicError, UnknownTypeError, BagFormatError: as the reader.
        BagError: a field that does not exist, is not numeric, or changes length between messages.
    """
    reader = bag if isinstance(bag, BagReader) else BagReader(bag, recover=recover)
    log_times: list[int] = []
    stamps: list[float] = []
    columns: dict[str, list[Any]] = {f: [] for f in fields}
    for _topic, msg, t in reader.messages(topic, dynamic=dynamic):
        log_times.append(t)
        header = getattr(msg, 'header', None)
        stamp = getattr(header, 'stamp', None)
        stamps.append(stamp.sec + stamp.nanosec * 1e-9 if stamp is not None else float('nan'))
        for f in fields:
            v = _field_value(msg, f)
            if isinstance(v, (int, float, bool)):
                columns[f].append(v)
            else:
                try:
                    columns[f].append(_leaves(v))
                except TypeError:
                    raise BagError(f'field {f!r} of {topic!r} is not numeric') from None
    out = {}
    for f, rows in columns.items():
        try:
            out[f] = np.asarray(rows, dtype=float)
        except ValueError:
            lengths = sorted({len(r) for r in rows})
            raise BagError(f'field {f!r} of {topic!r} changes length between messages ({lengths})') from None
        if out[f].ndim == 1 and len(rows) == 0:
            out[f] = out[f].reshape(0)
    return BagArrays(topic=topic, log_time=np.asarray(log_times, dtype=np.int64),
                     stamp=np.asarray(stamps, dtype=float), fields=out)


__all__ = [
    'BagArrays', 'BagError', 'BagFormatError', 'BagNotFoundError', 'BagReader', 'BagSummary', 'BagWriteError',
    'BagWriter', 'FileInfo', 'RawMessage', 'TopicInfo', 'UnknownTopicError', 'UnknownTypeError',
    'dump_qos_profiles', 'message_class', 'message_definition', 'normalize_type_name', 'parse_qos_profiles',
    'qos_dict', 'read_arrays', 'recover_bag', 'serialized_bytes', 'type_hash',
]
