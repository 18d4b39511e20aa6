"""The codes and flag sets of the bilbo wire, with checked decoding.

Enums travel as ``u8`` codes and flag sets as unsigned bits (``shm-types/src/codes.rs``): a
peer can put any byte in shared memory, so every code read is checked against its table, and
code 0 is never assigned (a zeroed field is always rejected). The names are the Rust side's
stable snake_case ``name()`` strings; this client hands them to scripts as plain strings. The
harness test ``tests/harness/tests/python_client.rs`` compares every table here with the Rust
enum's ``ALL``, ``code()`` and ``name()``.
"""

from .errors import WireError


class CodeTable:
    """One wire enum: names ↔ codes."""

    def __init__(self, rust_name, what, entries):
        self.rust_name = rust_name
        #: What the enum is, for errors ("event kind").
        self.what = what
        self.entries = tuple(entries)
        self._by_code = {code: name for name, code in self.entries}
        self._by_name = {name: code for name, code in self.entries}

    def names(self):
        """Every name, in code order."""
        return tuple(name for name, _ in self.entries)

    def code(self, name):
        """The code of ``name``; ``ValueError`` naming the known ones if there is none."""
        try:
            return self._by_name[name]
        except KeyError:
            raise ValueError(
                "{!r} is not a known {}; expected one of {}".format(
                    name, self.what, ", ".join(self.names())
                )
            ) from None

    def name(self, code):
        """The name of ``code``, or ``None``."""
        return self._by_code.get(code)

    def decode(self, code, at):
        """The name of the code in field ``at``; ``WireError`` if it names nothing."""
        name = self._by_code.get(code)
        if name is None:
            raise WireError(
                at, "unknown_code", "{} = {} is not a known {} code".format(at, code, self.what)
            )
        return name


class FlagTable:
    """One wire flag set: names ↔ bit positions."""

    def __init__(self, rust_name, entries):
        self.rust_name = rust_name
        self.entries = tuple(entries)
        self.known_bits = 0
        for _, bit in self.entries:
            self.known_bits |= 1 << bit

    def decode(self, bits, at):
        """The names of the set bits, in bit order; ``WireError`` on an unassigned bit."""
        unknown = bits & ~self.known_bits
        if unknown:
            raise WireError(
                at,
                "unknown_flags",
                "{} = {:#x} has unassigned bits {:#x}".format(at, bits, unknown),
            )
        return tuple(name for name, bit in self.entries if bits & (1 << bit))

    def bit(self, name):
        """The mask of flag ``name``."""
        for n, bit in self.entries:
            if n == name:
                return 1 << bit
        raise ValueError("{!r} is not a {} flag".format(name, self.rust_name))


COMMAND = CodeTable(
    "CommandCode",
    "episode command",
    [("start", 1), ("abort", 2), ("status", 3), ("execute", 4), ("recover", 5)],
)

INITIAL_STATE = CodeTable("InitialState", "initial state", [("easy", 1), ("hard", 2)])

EPISODE_MODE = CodeTable(
    "EpisodeMode",
    "episode mode",
    [("dynamic_only", 1), ("refinement_only", 2), ("bilbo", 3)],
)

EPISODE_STAGE = CodeTable(
    "EpisodeStage",
    "episode stage",
    [("not_running", 1), ("dynamic", 2), ("refinement", 3)],
)

EPISODE_PHASE = CodeTable(
    "EpisodePhase",
    "episode phase",
    [("idle", 1), ("running", 2), ("succeeded", 3), ("failed", 4), ("aborted", 5)],
)

REPLY_STATUS = CodeTable("ReplyStatus", "reply status", [("accepted", 1), ("rejected", 2)])

EVENT_KIND = CodeTable(
    "EventKind",
    "event kind",
    [
        ("episode_started", 1),
        ("action_planned", 2),
        ("action_started", 3),
        ("action_finished", 4),
        ("metrics_measured", 5),
        ("decision", 6),
        ("action_reversed", 7),
        ("episode_succeeded", 8),
        ("episode_failed", 9),
        ("episode_aborted", 10),
        ("fault", 11),
    ],
)

#: The event kinds that end an episode, with the phase each ends it in.
ENDING_KINDS = {
    "episode_succeeded": "succeeded",
    "episode_failed": "failed",
    "episode_aborted": "aborted",
}

METHOD = CodeTable(
    "MethodCode",
    "method",
    [("none", 1), ("tau", 2), ("tc", 3), ("opt", 4), ("linear", 5)],
)

METRICS_MODE = CodeTable(
    "MetricsModeCode", "metrics mode", [("bilbo_compatible", 1), ("robust", 2)]
)

LOOP_MODE = CodeTable(
    "LoopMode",
    "loop mode",
    [
        ("starting", 1),
        ("holding", 2),
        ("streaming", 3),
        ("stopping", 4),
        ("faulted", 5),
        ("ended", 6),
    ],
)

METRICS_STATUS = FlagTable(
    "MetricsStatus",
    [
        ("non_finite_dropped", 0),
        ("out_of_range_dropped", 1),
        ("too_few_points", 2),
        ("box_outliers_dropped", 3),
        ("duplicates_dropped", 4),
        ("duplicates_merged", 5),
        ("outliers_removed", 6),
        ("flat_all_rim", 7),
        ("degenerate_volume", 8),
        ("degenerate_rim", 9),
        ("few_rim_points_convex_fallback", 10),
        ("alpha_non_positive_convex_fallback", 11),
        ("empty_alpha_shape", 12),
        ("elongation_undefined", 13),
        ("triangulation_failed", 14),
        ("hull_algorithm_error", 15),
    ],
)

METRIC_VALIDITY = FlagTable(
    "MetricValidity",
    [
        ("volume_l", 0),
        ("area_ch_cm2", 1),
        ("alpha", 2),
        ("area_alpha_cm2", 3),
        ("elongation", 4),
        ("delta_elongation", 5),
        ("area_ratio", 6),
        ("volume_ratio", 7),
        ("autobag_area_cm2", 8),
        ("autobag_elongation", 9),
        ("open", 10),
        ("refine", 11),
    ],
)

#: Every table (what the layout check compares).
ALL_CODES = (
    COMMAND,
    INITIAL_STATE,
    EPISODE_MODE,
    EPISODE_STAGE,
    EPISODE_PHASE,
    REPLY_STATUS,
    EVENT_KIND,
    METHOD,
    METRICS_MODE,
    LOOP_MODE,
)
ALL_FLAGS = (METRICS_STATUS, METRIC_VALIDITY)
