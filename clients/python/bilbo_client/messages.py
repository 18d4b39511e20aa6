"""Validated messages as plain Python values for scripts.

Each ``from_wire`` takes a private copy of a wire struct, validates it (``validate.py``) and
returns a frozen dataclass: codes become their snake_case names, flag sets tuples of names,
undefined metrics ``None`` (never NaN), text ``str``. The checked copy stays available as
``raw`` for anyone who needs a field not surfaced here.
"""

from dataclasses import dataclass, field
from typing import Any, Optional, Tuple

from . import codes, validate
from .errors import Field
from .wire import COUNT_FIELDS, METRIC_FIELDS


@dataclass(frozen=True)
class Metrics:
    """The bag metrics of one marker frame (``BagMetricsMsg``).

    Every metric is ``None`` when perception could not compute it (too few points, a flat
    rim, ...); ``status`` lists what happened to the frame on its way.
    """

    frame_number: int
    t_ns: int
    mode: str
    status: Tuple[str, ...]
    open: Optional[bool]
    refine: Optional[bool]
    volume_l: Optional[float]
    area_ch_cm2: Optional[float]
    alpha: Optional[float]
    area_alpha_cm2: Optional[float]
    elongation: Optional[float]
    delta_elongation: Optional[float]
    area_ratio: Optional[float]
    volume_ratio: Optional[float]
    autobag_area_cm2: Optional[float]
    autobag_elongation: Optional[float]
    n_in: int
    n_valid: int
    n_box_outliers: int
    n_duplicates: int
    n_outliers: int
    n_filtered: int
    n_rim: int
    hull2d_nverts: int
    raw: Any = field(repr=False, compare=False)

    @staticmethod
    def from_wire(m):
        """Validates and decodes a ``BagMetricsMsg`` copy."""
        validate.metrics(m)
        validity = codes.METRIC_VALIDITY.decode(m.validity, Field("BagMetricsMsg", "validity"))
        values = {f: (getattr(m, f) if f in validity else None) for f in METRIC_FIELDS}
        return Metrics(
            frame_number=m.frame_number,
            t_ns=m.t_ns,
            mode=codes.METRICS_MODE.name(m.mode),
            status=codes.METRICS_STATUS.decode(m.status, Field("BagMetricsMsg", "status")),
            open=(m.open == 1) if "open" in validity else None,
            refine=(m.refine == 1) if "refine" in validity else None,
            raw=m,
            **values,
            **{f: getattr(m, f) for f in COUNT_FIELDS}
        )


@dataclass(frozen=True)
class Event:
    """One thing that happened in an episode (``EpisodeEvent``).

    ``kind`` is one of ``codes.EVENT_KIND.names()`` (``episode_started``, ``action_planned``,
    ``action_started``, ``action_finished``, ``metrics_measured``, ``decision``,
    ``action_reversed``, ``episode_succeeded``, ``episode_failed``, ``episode_aborted``,
    ``fault``). ``seq`` grows by one per event the control publishes: a gap means lost events.
    """

    seq: int
    t_ns: int
    kind: str
    stage: str
    episode_id: int
    action_index: int
    metrics: Optional[Metrics]
    text: str
    raw: Any = field(repr=False, compare=False)

    @property
    def ends_episode(self):
        """True for ``episode_succeeded``, ``episode_failed`` and ``episode_aborted``."""
        return self.kind in codes.ENDING_KINDS

    @property
    def outcome(self):
        """The phase the episode ended in (``succeeded``, ``failed``, ``aborted``), else None."""
        return codes.ENDING_KINDS.get(self.kind)

    @staticmethod
    def from_wire(e):
        """Validates and decodes an ``EpisodeEvent`` copy."""
        validate.event(e)
        return Event(
            seq=e.seq,
            t_ns=e.t_ns,
            kind=codes.EVENT_KIND.name(e.kind),
            stage=codes.EPISODE_STAGE.name(e.stage),
            episode_id=e.episode_id,
            action_index=e.action_index,
            metrics=Metrics.from_wire(e.metrics) if e.has_metrics == 1 else None,
            text=validate.text(e.text, Field("EpisodeEvent", "text")),
            raw=e,
        )


@dataclass(frozen=True)
class Reply:
    """bilbo-control's answer to a command (``EpisodeReply``); also the episode status.

    ``phase`` (``idle``, ``running``, ``succeeded``, ``failed``, ``aborted``), ``stage``,
    ``episode_id`` and ``actions_done`` describe the current (or last) episode.
    """

    status: str
    phase: str
    stage: str
    request_id: int
    episode_id: int
    actions_done: int
    text: str
    raw: Any = field(repr=False, compare=False)

    @property
    def accepted(self):
        """True when the control took the command."""
        return self.status == "accepted"

    @staticmethod
    def from_wire(r):
        """Validates and decodes an ``EpisodeReply`` copy."""
        validate.reply(r)
        return Reply(
            status=codes.REPLY_STATUS.name(r.status),
            phase=codes.EPISODE_PHASE.name(r.phase),
            stage=codes.EPISODE_STAGE.name(r.stage),
            request_id=r.request_id,
            episode_id=r.episode_id,
            actions_done=r.actions_done,
            text=validate.text(r.text, Field("EpisodeReply", "text")),
            raw=r,
        )


@dataclass(frozen=True)
class Latency:
    """Percentiles of one latency histogram, ns."""

    count: int
    p50_ns: int
    p99_ns: int
    p99_9_ns: int
    max_ns: int

    @staticmethod
    def from_wire(l):
        return Latency(l.count, l.p50_ns, l.p99_ns, l.p99_9_ns, l.max_ns)


@dataclass(frozen=True)
class ArmLoop:
    """One arm loop's report: its mode (``holding``, ``streaming``, ...), whether it runs
    SCHED_FIFO, its counters and the plan it streams (``sample`` of ``samples``)."""

    mode: str
    realtime: bool
    cycles: int
    missed_deadlines: int
    overruns: int
    prevented: int
    stops: int
    plan_id: int
    finished_plan_id: int
    sample: int
    samples: int
    wakeup_latency: Latency
    period_error: Latency
    compute_time: Latency


_ARM_COUNTERS = (
    "cycles",
    "missed_deadlines",
    "overruns",
    "prevented",
    "stops",
    "plan_id",
    "finished_plan_id",
    "sample",
    "samples",
)
_ARM_LATENCIES = ("wakeup_latency", "period_error", "compute_time")


@dataclass(frozen=True)
class Status:
    """bilbo-control's status report (``ControlStatus``): ``arms`` is (left, right)."""

    pid: int
    seq: int
    t_ns: int
    uptime_s: float
    accepted: int
    rejected: int
    arms: Tuple[ArmLoop, ArmLoop]
    last_fault: Optional[str]
    raw: Any = field(repr=False, compare=False)

    @staticmethod
    def from_wire(s):
        """Validates and decodes a ``ControlStatus`` copy with a report (``seq`` ≥ 1)."""
        validate.status(s)
        arms = tuple(
            ArmLoop(
                mode=codes.LOOP_MODE.name(a.mode),
                realtime=a.realtime == 1,
                **{f: getattr(a, f) for f in _ARM_COUNTERS},
                **{f: Latency.from_wire(getattr(a, f)) for f in _ARM_LATENCIES}
            )
            for a in s.arms
        )
        fault = validate.text(s.last_fault, Field("ControlStatus", "last_fault"))
        return Status(
            pid=s.pid,
            seq=s.seq,
            t_ns=s.t_ns,
            uptime_s=s.uptime_ns / 1e9,
            accepted=s.accepted,
            rejected=s.rejected,
            arms=arms,
            last_fault=fault or None,
            raw=s,
        )
