"""Valid wire messages to start tests from (each test breaks one rule)."""

import math

from bilbo_client import codes, wire


def set_text(t, s):
    data = s.encode("utf-8")
    t.len = len(data)
    for i in range(t.CAPACITY):
        t.bytes[i] = data[i] if i < len(data) else 0
    return t


def empty_metrics():
    """``BagMetricsMsg::default``: nothing measured."""
    m = wire.BagMetricsMsg()
    m.version = wire.WIRE_VERSION
    for f in wire.METRIC_FIELDS:
        setattr(m, f, math.nan)
    return m


def metrics(frame=7):
    """An open, round bag: every metric defined."""
    m = empty_metrics()
    m.frame_number = frame
    m.t_ns = 1_000_000 * frame
    m.mode = codes.METRICS_MODE.code("bilbo_compatible")
    m.status = codes.METRICS_STATUS.bit("box_outliers_dropped")
    values = {
        "volume_l": 4.5,
        "area_ch_cm2": 310.0,
        "alpha": 12.5,
        "area_alpha_cm2": 290.0,
        "elongation": 1.05,
        "delta_elongation": 0.05,
        "area_ratio": 0.92,
        "volume_ratio": 0.88,
        "autobag_area_cm2": 300.0,
        "autobag_elongation": 1.1,
    }
    validity = 0
    for f, v in values.items():
        setattr(m, f, v)
        validity |= codes.METRIC_VALIDITY.bit(f)
    m.open = 1
    m.refine = 0
    validity |= codes.METRIC_VALIDITY.bit("open") | codes.METRIC_VALIDITY.bit("refine")
    m.validity = validity
    m.n_in, m.n_valid, m.n_box_outliers, m.n_filtered, m.n_rim, m.hull2d_nverts = (
        40, 40, 2, 38, 20, 12)
    return m


def event(kind="metrics_measured", seq=3, episode_id=1, with_metrics=True):
    e = wire.EpisodeEvent()
    e.version = wire.WIRE_VERSION
    e.kind = codes.EVENT_KIND.code(kind)
    e.stage = codes.EPISODE_STAGE.code("dynamic")
    e.seq = seq
    e.t_ns = 5_000
    e.episode_id = episode_id
    e.action_index = 1
    if with_metrics:
        e.has_metrics = 1
        e.metrics = metrics()
    else:
        e.metrics = empty_metrics()
    set_text(e.text, "after action 1")
    return e


def reply(status="accepted", phase="running", episode_id=1, request_id=9, text="ok"):
    r = wire.EpisodeReply()
    r.version = wire.WIRE_VERSION
    r.status = codes.REPLY_STATUS.code(status)
    r.phase = codes.EPISODE_PHASE.code(phase)
    r.stage = codes.EPISODE_STAGE.code("dynamic" if phase == "running" else "not_running")
    r.request_id = request_id
    r.episode_id = episode_id
    set_text(r.text, text)
    return r


def status(seq=4):
    s = wire.ControlStatus()
    s.version = wire.WIRE_VERSION
    s.seq = seq
    s.pid = 4242 if seq else 0
    s.uptime_ns = 2_500_000_000
    for a in s.arms:
        a.mode = codes.LOOP_MODE.code("holding") if seq else 0
        a.cycles = 2500
    return s
