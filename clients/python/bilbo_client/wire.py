"""The bilbo wire types this client exchanges, as ctypes mirrors of the Rust ``#[repr(C)]``
structs in ``shm-types/src`` (crate ``bilbo-shm-types``).

iceoryx2 matches a service's payload by type name, size and alignment, so each structure here
has the Rust type's ``#[type_name("bilbo::v1::<Name>")]`` and the same fields, in the same order,
with the same widths. The Rust structs have no implicit padding (reserved bytes are explicit
fields), and ctypes lays out a ``Structure`` by the same C rules as ``#[repr(C)]``, so equal
field lists give equal offsets. The harness test ``tests/harness/tests/python_client.rs``
compares every size, alignment, offset and type name printed by ``python -m
bilbo_client.layout`` with ``size_of``/``align_of``/``offset_of`` on the Rust side, so a change
on either side that is not mirrored fails ``cargo test``.

Only plain data lives here: no IPC, no validation (``validate.py``), no decoding
(``messages.py``). Enums travel as ``u8`` codes and flag sets as ``u32`` bits
(``codes.py``), booleans as 0/1 bytes, text as a length plus zero-padded UTF-8 bytes.
"""

import ctypes

#: The wire version every message carries in ``version`` and every service name as ``v1``
#: (``bilbo_shm_types::WIRE_VERSION``).
WIRE_VERSION = 1

#: Capacity of a name field (bag names), bytes (``text::NAME_CAPACITY``).
NAME_CAPACITY = 32
#: Capacity of a free-text field, bytes (``text::TEXT_CAPACITY``).
TEXT_CAPACITY = 256

_u8 = ctypes.c_uint8
_u32 = ctypes.c_uint32
_u64 = ctypes.c_uint64
_f64 = ctypes.c_double


def _type_name(name):
    """The ``type_name`` static method iceoryx2's Python bindings look for."""
    return staticmethod(lambda: "bilbo::v1::" + name)


class Name(ctypes.Structure):
    """``FixedText<32>``: a bag name (non-empty, no control characters)."""

    _fields_ = [("len", _u32), ("bytes", _u8 * NAME_CAPACITY)]
    type_name = _type_name("FixedText")
    CAPACITY = NAME_CAPACITY


class Text(ctypes.Structure):
    """``FixedText<256>``: free text (a reason, an event's detail)."""

    _fields_ = [("len", _u32), ("bytes", _u8 * TEXT_CAPACITY)]
    type_name = _type_name("FixedText")
    CAPACITY = TEXT_CAPACITY


#: The ten numeric metrics of a ``BagMetricsMsg``, in field order (``metrics::Metric::ALL``).
METRIC_FIELDS = (
    "volume_l",
    "area_ch_cm2",
    "alpha",
    "area_alpha_cm2",
    "elongation",
    "delta_elongation",
    "area_ratio",
    "volume_ratio",
    "autobag_area_cm2",
    "autobag_elongation",
)

#: The point counts along the metrics pipeline, each at most the one before it.
COUNT_FIELDS = (
    "n_in",
    "n_valid",
    "n_box_outliers",
    "n_duplicates",
    "n_outliers",
    "n_filtered",
    "n_rim",
    "hull2d_nverts",
)


class BagMetricsMsg(ctypes.Structure):
    """The bag metrics of one marker frame (``<prefix>/v1/bag_metrics``, perception → all).

    A metric is defined when its bit in ``validity`` is set (then it is finite and in range);
    otherwise it is NaN.
    """

    _fields_ = (
        [
            ("version", _u32),
            ("status", _u32),
            ("frame_number", _u64),
            ("t_ns", _u64),
            ("validity", _u32),
            ("mode", _u8),
            ("open", _u8),
            ("refine", _u8),
            ("reserved", _u8),
        ]
        + [(name, _u32) for name in COUNT_FIELDS]
        + [(name, _f64) for name in METRIC_FIELDS]
    )
    type_name = _type_name("BagMetricsMsg")


class EpisodeCommand(ctypes.Structure):
    """A command to bilbo-control (``<prefix>/v1/episode`` request)."""

    _fields_ = [
        ("version", _u32),
        ("command", _u8),
        ("state", _u8),
        ("mode", _u8),
        ("method", _u8),
        ("request_id", _u64),
        ("bag", Name),
        ("reserved", _u8 * 4),
    ]
    type_name = _type_name("EpisodeCommand")


class EpisodeReply(ctypes.Structure):
    """bilbo-control's answer to one ``EpisodeCommand`` (``<prefix>/v1/episode`` response)."""

    _fields_ = [
        ("version", _u32),
        ("status", _u8),
        ("phase", _u8),
        ("stage", _u8),
        ("reserved", _u8),
        ("request_id", _u64),
        ("episode_id", _u64),
        ("actions_done", _u32),
        ("text", Text),
    ]
    type_name = _type_name("EpisodeReply")


class EpisodeEvent(ctypes.Structure):
    """One thing that happened in an episode (``<prefix>/v1/events``, control → all)."""

    _fields_ = [
        ("version", _u32),
        ("kind", _u8),
        ("stage", _u8),
        ("has_metrics", _u8),
        ("reserved", _u8),
        ("seq", _u64),
        ("t_ns", _u64),
        ("episode_id", _u64),
        ("action_index", _u32),
        ("reserved2", _u8 * 4),
        ("metrics", BagMetricsMsg),
        ("text", Text),
        ("reserved3", _u8 * 4),
    ]
    type_name = _type_name("EpisodeEvent")


class LatencySummary(ctypes.Structure):
    """Percentiles of one latency histogram, ns."""

    _fields_ = [
        ("count", _u64),
        ("p50_ns", _u64),
        ("p99_ns", _u64),
        ("p99_9_ns", _u64),
        ("max_ns", _u64),
    ]
    type_name = _type_name("LatencySummary")


class ArmLoopStatus(ctypes.Structure):
    """One arm loop's report inside ``ControlStatus``."""

    _fields_ = [
        ("mode", _u8),
        ("realtime", _u8),
        ("reserved", _u8 * 6),
        ("cycles", _u64),
        ("missed_deadlines", _u64),
        ("overruns", _u64),
        ("prevented", _u64),
        ("stops", _u64),
        ("plan_id", _u64),
        ("finished_plan_id", _u64),
        ("sample", _u32),
        ("samples", _u32),
        ("wakeup_latency", LatencySummary),
        ("period_error", LatencySummary),
        ("compute_time", LatencySummary),
    ]
    type_name = _type_name("ArmLoopStatus")


class ControlStatus(ctypes.Structure):
    """bilbo-control's report (``<prefix>/v1/status`` blackboard, key 0)."""

    _fields_ = [
        ("version", _u32),
        ("pid", _u32),
        ("seq", _u64),
        ("t_ns", _u64),
        ("uptime_ns", _u64),
        ("accepted", _u64),
        ("rejected", _u64),
        ("arms", ArmLoopStatus * 2),
        ("last_fault", Text),
    ]
    type_name = _type_name("ControlStatus")


#: The key type of every bilbo blackboard (Rust ``u32``, iceoryx2 type name ``"u32"``).
BlackboardKey = ctypes.c_uint32
#: The one key every bilbo blackboard has (``setpoint::BLACKBOARD_KEY``).
BLACKBOARD_KEY = 0

#: Every wire type mirrored here (what the layout check compares).
ALL_TYPES = (
    Name,
    Text,
    BagMetricsMsg,
    EpisodeCommand,
    EpisodeReply,
    EpisodeEvent,
    LatencySummary,
    ArmLoopStatus,
    ControlStatus,
)


def copy_from_address(wire_type, address):
    """A private copy of the ``wire_type`` at ``address`` (shared memory).

    The copy is what gets validated and used, so the sample can be released at once and a
    value can never change between its check and its use.
    """
    return wire_type.from_buffer_copy(ctypes.string_at(address, ctypes.sizeof(wire_type)))
