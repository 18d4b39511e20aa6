"""Checks of every message received, the same rules as the Rust side's ``validate()``.

Shared memory is untrusted (docs/architecture.md, "Invariants"): a peer may be an older build, a
tool in another language, or a process that died half-way through writing. Each function takes a
private copy of a wire struct (``wire.copy_from_address``) and raises :class:`WireError` naming
the type, field and index of the first bad value, the value and the rule; nothing invalid is
ever handed to a script. The rules mirror ``shm-types/src/{metrics,episode,status,text}.rs``;
the unit tests check each one, and the end-to-end harness test checks that what the real
daemon sends passes.
"""

import math
import unicodedata

from . import codes
from .errors import Field, WireError
from .wire import COUNT_FIELDS, METRIC_FIELDS, WIRE_VERSION

# Plausibility bounds (``shm-types/src/bounds.rs``): garbage, not robot limits.
#: Largest bag volume, L.
MAX_BAG_VOLUME_L = 1.0e4
#: Largest rim area, cm².
MAX_BAG_AREA_CM2 = 1.0e5
#: Largest dimensionless metric and |alpha| (1/m).
MAX_METRIC_RATIO = 1.0e6

#: The accepted range of each defined metric (``metrics::Metric::range``).
METRIC_RANGES = {
    "volume_l": (0.0, MAX_BAG_VOLUME_L),
    "area_ch_cm2": (0.0, MAX_BAG_AREA_CM2),
    "alpha": (-MAX_METRIC_RATIO, MAX_METRIC_RATIO),
    "area_alpha_cm2": (0.0, MAX_BAG_AREA_CM2),
    "elongation": (0.0, MAX_METRIC_RATIO),
    "delta_elongation": (0.0, MAX_METRIC_RATIO),
    "area_ratio": (0.0, MAX_METRIC_RATIO),
    "volume_ratio": (0.0, MAX_METRIC_RATIO),
    "autobag_area_cm2": (0.0, MAX_BAG_AREA_CM2),
    "autobag_elongation": (0.0, MAX_METRIC_RATIO),
}

U64_MAX = (1 << 64) - 1
U32_MAX = (1 << 32) - 1


def version(ty, found):
    """The ``version`` field must be :data:`WIRE_VERSION`."""
    if found != WIRE_VERSION:
        at = Field(ty, "version")
        raise WireError(
            at,
            "version",
            "{} = {}: this client speaks wire version {}".format(at, found, WIRE_VERSION),
        )


def number(at, value, lo, hi):
    """Finite and inside ``[lo, hi]``."""
    if not math.isfinite(value):
        raise WireError(at, "not_finite", "{} = {} is not a finite number".format(at, value))
    if value < lo or value > hi:
        raise WireError(
            at, "out_of_range", "{} = {} is outside [{}, {}]".format(at, value, lo, hi)
        )


def integer(at, value, lo, hi):
    """An integer inside ``[lo, hi]``."""
    if value < lo or value > hi:
        raise WireError(
            at, "int_out_of_range", "{} = {} is outside [{}, {}]".format(at, value, lo, hi)
        )


def boolean(at, value):
    """A 0/1 byte standing for a boolean."""
    if value not in (0, 1):
        raise WireError(
            at, "unknown_code", "{} = {} is not a known boolean (0 or 1) code".format(at, value)
        )
    return value == 1


def reserved(at, data):
    """Reserved bytes must be zero, so a later version can give them a meaning."""
    if any(b != 0 for b in data):
        raise inconsistent(at, "reserved bytes must be zero")


def inconsistent(at, reason):
    """The error for values that are each fine but contradict each other."""
    return WireError(at, "inconsistent", "{}: {}".format(at, reason))


def text(t, at):
    """A ``FixedText`` field: length within capacity, UTF-8, zero padding. Returns the str."""
    n = t.len
    cap = t.CAPACITY
    if n > cap:
        raise WireError(
            at, "over_capacity", "{} = {} exceeds the capacity {}".format(at, n, cap)
        )
    raw = bytes(t.bytes)
    try:
        s = raw[:n].decode("utf-8")
    except UnicodeDecodeError as e:
        raise WireError(
            at, "not_utf8", "{} is not UTF-8 (valid up to byte {})".format(at, e.start)
        ) from None
    if any(b != 0 for b in raw[n:]):
        raise inconsistent(at, "bytes past the text's length are not zero")
    return s


def name(t, at):
    """A name field: :func:`text`, non-empty, no control characters. Returns the str."""
    s = text(t, at)
    if not s:
        raise inconsistent(at, "a name must not be empty")
    if any(unicodedata.category(c) == "Cc" for c in s):
        raise inconsistent(at, "a name must not contain control characters")
    return s


def metrics(m):
    """``BagMetricsMsg::validate``: version, codes, flags, every metric against its validity
    bit and range, the booleans, and that the point counts only shrink along the pipeline."""
    ty = "BagMetricsMsg"
    version(ty, m.version)
    codes.METRICS_MODE.decode(m.mode, Field(ty, "mode"))
    codes.METRICS_STATUS.decode(m.status, Field(ty, "status"))
    validity = codes.METRIC_VALIDITY.decode(m.validity, Field(ty, "validity"))
    reserved(Field(ty, "reserved"), [m.reserved])
    for metric in METRIC_FIELDS:
        at = Field(ty, metric)
        value = getattr(m, metric)
        if metric in validity:
            lo, hi = METRIC_RANGES[metric]
            number(at, value, lo, hi)
        elif not math.isnan(value):
            raise inconsistent(at, "an undefined metric (validity bit clear) must be NaN")
    for flag in ("open", "refine"):
        at = Field(ty, flag)
        value = getattr(m, flag)
        boolean(at, value)
        if flag not in validity and value != 0:
            raise inconsistent(at, "an undefined decision (validity bit clear) must be 0")
    if m.refine == 1 and m.open != 1:
        raise inconsistent(Field(ty, "refine"), "refine implies open")
    for before, after in zip(("n_in", "n_valid", "n_filtered", "n_rim"),
                             ("n_valid", "n_filtered", "n_rim", "hull2d_nverts")):
        if getattr(m, after) > getattr(m, before):
            raise inconsistent(Field(ty, after), "{} > {}".format(after, before))


def metrics_is_empty(m):
    """True for the empty snapshot (``BagMetricsMsg::default``): nothing measured."""
    zero = [m.status, m.validity, m.frame_number, m.t_ns, m.mode, m.open, m.refine, m.reserved]
    zero += [getattr(m, f) for f in COUNT_FIELDS]
    return (
        m.version == WIRE_VERSION
        and all(v == 0 for v in zero)
        and all(math.isnan(getattr(m, f)) for f in METRIC_FIELDS)
    )


def event(e):
    """``EpisodeEvent::validate``: version, codes, ids, the embedded metrics and the text."""
    ty = "EpisodeEvent"
    version(ty, e.version)
    kind = codes.EVENT_KIND.decode(e.kind, Field(ty, "kind"))
    codes.EPISODE_STAGE.decode(e.stage, Field(ty, "stage"))
    has_metrics = boolean(Field(ty, "has_metrics"), e.has_metrics)
    reserved(Field(ty, "reserved"), [e.reserved])
    reserved(Field(ty, "reserved2"), e.reserved2)
    reserved(Field(ty, "reserved3"), e.reserved3)
    integer(Field(ty, "seq"), e.seq, 1, U64_MAX)
    # A fault can happen outside any episode (id 0); everything else belongs to one.
    integer(Field(ty, "episode_id"), e.episode_id, 0 if kind == "fault" else 1, U64_MAX)
    text(e.text, Field(ty, "text"))
    if has_metrics:
        try:
            metrics(e.metrics)
        except WireError as err:
            raise err.inside(ty, "metrics") from None
    elif not metrics_is_empty(e.metrics):
        raise inconsistent(
            Field(ty, "metrics"),
            "without has_metrics the snapshot must be the empty BagMetricsMsg",
        )
    if kind == "metrics_measured" and not has_metrics:
        raise inconsistent(Field(ty, "has_metrics"), "a metrics_measured event carries metrics")


def _phase_rules(ty, phase, stage, episode_id, actions_done):
    """Idle ⇔ no episode (id 0, not running, no actions); running ⇒ a stage; ended ⇒ an id."""
    if phase == "idle":
        if episode_id != 0:
            raise inconsistent(Field(ty, "episode_id"), "phase idle means no episode has run (id 0)")
        if stage != "not_running":
            raise inconsistent(Field(ty, "stage"), "phase idle requires stage not_running")
        if actions_done != 0:
            raise inconsistent(Field(ty, "actions_done"), "phase idle means no actions were done")
    elif phase == "running":
        if episode_id == 0:
            raise inconsistent(Field(ty, "episode_id"), "a running episode has an id ≥ 1")
        if stage == "not_running":
            raise inconsistent(
                Field(ty, "stage"), "a running episode is in the dynamic or refinement stage"
            )
    elif episode_id == 0:
        raise inconsistent(Field(ty, "episode_id"), "an ended episode has an id ≥ 1")


def reply(r):
    """``EpisodeReply::validate``: version, codes, and that phase, stage and id agree."""
    ty = "EpisodeReply"
    version(ty, r.version)
    status = codes.REPLY_STATUS.decode(r.status, Field(ty, "status"))
    phase = codes.EPISODE_PHASE.decode(r.phase, Field(ty, "phase"))
    stage = codes.EPISODE_STAGE.decode(r.stage, Field(ty, "stage"))
    reserved(Field(ty, "reserved"), [r.reserved])
    integer(Field(ty, "request_id"), r.request_id, 1, U64_MAX)
    s = text(r.text, Field(ty, "text"))
    _phase_rules(ty, phase, stage, r.episode_id, r.actions_done)
    if status == "rejected" and not s:
        raise inconsistent(Field(ty, "text"), "a rejection must say why")


def status(s):
    """``ControlStatus::validate``: version, codes and text (``seq`` 0 = no report yet)."""
    ty = "ControlStatus"
    version(ty, s.version)
    if s.seq == 0:
        return
    integer(Field(ty, "pid"), s.pid, 1, U32_MAX)
    for i, arm in enumerate(s.arms):
        codes.LOOP_MODE.decode(arm.mode, Field(ty, "arms.mode").at(i))
        boolean(Field(ty, "arms.realtime").at(i), arm.realtime)
        reserved(Field(ty, "arms.reserved").at(i), arm.reserved)
        integer(Field(ty, "arms.sample").at(i), arm.sample, 0, max(arm.samples, 1))
    text(s.last_fault, Field(ty, "last_fault"))


def command(c):
    """``EpisodeCommand::validate``: what the daemon will check, checked before sending."""
    ty = "EpisodeCommand"
    version(ty, c.version)
    cmd = codes.COMMAND.decode(c.command, Field(ty, "command"))
    reserved(Field(ty, "reserved"), c.reserved)
    integer(Field(ty, "request_id"), c.request_id, 1, U64_MAX)
    if cmd == "start":
        codes.INITIAL_STATE.decode(c.state, Field(ty, "state"))
        mode = codes.EPISODE_MODE.decode(c.mode, Field(ty, "mode"))
        method = codes.METHOD.decode(c.method, Field(ty, "method"))
        if (method == "linear") != (mode == "refinement_only"):
            raise inconsistent(
                Field(ty, "method"),
                "refinement-only episodes use the linear method, the others a DMP method",
            )
        name(c.bag, Field(ty, "bag"))
    else:
        why = "abort, status, execute and recover commands take no parameters"
        for f in ("state", "mode", "method"):
            if getattr(c, f) != 0:
                raise inconsistent(Field(ty, f), why)
        if text(c.bag, Field(ty, "bag")):
            raise inconsistent(Field(ty, "bag"), why)
