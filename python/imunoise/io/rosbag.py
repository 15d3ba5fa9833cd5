"""ROS bags: ROS 1 ``.bag``, ROS 2 sqlite3 (``.db3``) and MCAP, read with ``rosbags``.

The ``sensor_msgs/Imu`` messages of one topic become the channels gx, gy,
gz (``angular_velocity``, rad/s by the message's definition) and ax, ay, az
(``linear_acceleration``, m/s^2), timed by their header stamps (the bag's
receive times if every stamp is zero), counted from the first message's
(whose epoch time is ``meta["start_time_s"]``), so that no nanosecond is
lost to float64 rounding. The topic is the one given, or the
only Imu topic of the bag; otherwise the error lists the topics there are.
A ROS 2 bag is its folder (with ``metadata.yaml``), or the ``.db3`` or
``.mcap`` file in it; a lone ``.mcap`` file reads too.

>>> import tempfile, pathlib, numpy as np, imunoise
>>> from rosbags.rosbag1 import Writer
>>> from rosbags.typesys import Stores, get_typestore
>>> ts = get_typestore(Stores.ROS1_NOETIC)
>>> Imu, Header, Time = (ts.types[n] for n in (
...     "sensor_msgs/msg/Imu", "std_msgs/msg/Header", "builtin_interfaces/msg/Time"))
>>> V3, Q = ts.types["geometry_msgs/msg/Vector3"], ts.types["geometry_msgs/msg/Quaternion"]
>>> p = pathlib.Path(tempfile.mkdtemp()) / "imu.bag"
>>> with Writer(p) as w:
...     c = w.add_connection("/imu", Imu.__msgtype__, typestore=ts)
...     for k in range(20):
...         m = Imu(Header(k, Time(1, k * 10_000_000), "imu"), Q(0, 0, 0, 1), np.zeros(9),
...                 V3(0.01, 0, 0), np.zeros(9), V3(0, 0, 9.81), np.zeros(9))
...         w.write(c, k, ts.serialize_ros1(m, Imu.__msgtype__))
>>> rec = imunoise.read(p)
>>> rec.names, rec.rate, rec.meta["topic"]
(('gx', 'gy', 'gz', 'ax', 'ay', 'az'), 100.0, '/imu')
"""

from __future__ import annotations

import sqlite3
import struct
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag1 import ReaderError as Ros1Error
from rosbags.rosbag2 import ReaderError as Ros2Error
from rosbags.typesys import Stores, get_typestore

from imunoise.errors import CorruptFileError, MissingDataError, ReadError
from imunoise.io._common import Table

if TYPE_CHECKING:
    from collections.abc import Iterator
    from pathlib import Path

__all__ = ["IMU_TYPE", "ZERO_STAMPS", "imu_rows", "imu_table", "read_table"]

IMU_TYPE = "sensor_msgs/msg/Imu"
ZERO_STAMPS = "every header stamp is zero: the bag's receive times are used"
_NAMES = ["stamp", "angular_velocity.x", "angular_velocity.y", "angular_velocity.z"]
_NAMES += ["linear_acceleration.x", "linear_acceleration.y", "linear_acceleration.z"]


def _errors() -> tuple[type[BaseException], ...]:
    return (
        AnyReaderError,
        Ros1Error,
        Ros2Error,
        struct.error,
        sqlite3.DatabaseError,
        ValueError,
        KeyError,
        IndexError,
        EOFError,
        OSError,
    )


def _bag_path(path: Path) -> Path:
    if path.is_file() and path.suffix in (".db3", ".mcap"):
        if (path.parent / "metadata.yaml").is_file():
            return path.parent
        if path.suffix == ".db3":
            raise ReadError(
                f"{path}: a ROS 2 sqlite3 bag needs its metadata.yaml beside it; "
                "give the bag folder"
            )
    return path


def _topics(reader: Any) -> dict[str, tuple[str, int]]:
    out: dict[str, tuple[str, int]] = {}
    for c in reader.connections:
        typ, n = out.get(c.topic, (c.msgtype, 0))
        out[c.topic] = (typ, n + c.msgcount)
    return out


def _listing(topics: dict[str, tuple[str, int]]) -> str:
    return ", ".join(f"{t} ({typ}, {n} messages)" for t, (typ, n) in sorted(topics.items()))


def _choose(path: Path, topics: dict[str, tuple[str, int]], topic: str | None) -> str:
    imu = [t for t, (typ, _) in topics.items() if typ == IMU_TYPE]
    if topic is not None:
        if topic not in topics:
            raise MissingDataError(
                f"{path}: no topic {topic!r}; the bag holds {_listing(topics) or 'no topic'}"
            )
        if topics[topic][0] != IMU_TYPE:
            raise MissingDataError(
                f"{path}: topic {topic!r} holds {topics[topic][0]}, not {IMU_TYPE}; "
                f"Imu topics: {', '.join(imu) or 'none'}"
            )
        return topic
    if len(imu) == 1:
        return imu[0]
    if not imu:
        raise MissingDataError(
            f"{path}: no {IMU_TYPE} topic; the bag holds {_listing(topics) or 'no topic'}"
        )
    raise MissingDataError(
        f"{path}: {len(imu)} Imu topics ({', '.join(sorted(imu))}); choose one with "
        "topic= (--topic)"
    )


def imu_rows(path: Path, topic: str | None, info: dict[str, Any]) -> Iterator[tuple[Any, ...]]:
    """``(stamp ns, receive ns, wx, wy, wz, ax, ay, az)`` of each Imu message of one topic.

    In bag order; stamps are ints (header stamp and the bag's receive
    time). ``info`` gets ``topic``, ``format`` and ``topics`` once the bag
    is open. Errors are the reader's (topic not found, damaged bag).
    """
    errors = _errors()
    bag = _bag_path(path)
    try:
        with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            topics = _topics(reader)
            name = _choose(path, topics, topic)
            info.update(topic=name, format="rosbag2" if reader.is2 else "rosbag1", topics=topics)
            cons = [c for c in reader.connections if c.topic == name]
            for k, (con, stamp, raw) in enumerate(reader.messages(connections=cons)):
                try:
                    m: Any = reader.deserialize(raw, con.msgtype)
                except errors as e:
                    raise CorruptFileError(
                        f"{path}: message {k} on {name} does not decode ({e}); the bag is damaged"
                    ) from None
                s, w, a = m.header.stamp, m.angular_velocity, m.linear_acceleration
                yield s.sec * 1_000_000_000 + s.nanosec, stamp, w.x, w.y, w.z, a.x, a.y, a.z
    except ReadError:
        raise
    except errors as e:
        raise CorruptFileError(
            f"{path}: not a readable ROS bag ({type(e).__name__}: {e}); it looks truncated "
            "or damaged"
        ) from None


def imu_table(
    path: Path, info: dict[str, Any], data: npt.NDArray[np.float64], t0: int, notes: list[str]
) -> Table:
    """The table of the (n, 7) rows ``data`` (stamp ns from ``t0``, then the six axes)."""
    name = info["topic"]
    topics = info["topics"]
    return Table(
        path=f"{path}",
        format=info["format"],
        names=list(_NAMES),
        arrays=[np.ascontiguousarray(data[:, j]) for j in range(7)],
        units={n: ("rad/s" if n.startswith("ang") else "m/s^2") for n in _NAMES[1:]},
        canonical={n: ("g" if n.startswith("ang") else "a") + n[-1] for n in _NAMES[1:]},
        time_index=0,
        time_unit="ns",
        where=lambda i: f"message {i} on {name}",
        notes=notes,
        meta={
            "start_time_s": t0 * 1e-9,
            "topic": name,
            "topics": {t: {"type": v[0], "messages": v[1]} for t, v in topics.items()},
        },
    )


def read_table(path: Path, topic: str | None = None) -> Table:
    """The Imu messages of one topic of the bag ``path`` as a table (time in ns)."""
    info: dict[str, Any] = {}
    rows: list[tuple[float, ...]] = []
    received: list[int] = []
    t0: int | None = None  # stamps are kept relative to the first one, exact in int ns
    for ns, stamp, *axes in imu_rows(path, topic, info):
        if t0 is None:
            t0 = ns
        rows.append((ns - t0, *axes))
        received.append(stamp)
    if not rows:
        raise ReadError(f"{path}: topic {info['topic']} holds no message")
    data = np.array(rows, dtype=np.float64)
    notes = []
    if not np.any(data[:, 0]) and t0 == 0:
        t0 = received[0]
        data[:, 0] = np.asarray([r - t0 for r in received], dtype=np.float64)
        notes.append(ZERO_STAMPS)
    return imu_table(path, info, data, t0 or 0, notes)
