"""Every rule of ``validate.py`` rejects what the Rust side rejects, naming the field."""

import math
import unittest

from bilbo_client import codes, validate, wire
from bilbo_client.errors import Field, WireError

from . import samples


class Expect(unittest.TestCase):
    def rejects(self, check, value, kind, where, text=None):
        with self.assertRaises(WireError) as cm:
            check(value)
        e = cm.exception
        self.assertEqual(e.kind, kind, str(e))
        self.assertEqual(str(e.at), where, str(e))
        self.assertTrue(str(e).startswith(where), str(e))
        if text is not None:
            self.assertIn(text, str(e))
        return e


class MetricsRules(Expect):
    def test_valid_and_empty_snapshots_pass(self):
        validate.metrics(samples.metrics())
        m = samples.empty_metrics()
        m.mode = codes.METRICS_MODE.code("robust")
        validate.metrics(m)
        self.assertTrue(validate.metrics_is_empty(samples.empty_metrics()))
        self.assertFalse(validate.metrics_is_empty(samples.metrics()))

    def test_other_wire_version(self):
        m = samples.metrics()
        m.version = 2
        e = self.rejects(validate.metrics, m, "version", "BagMetricsMsg.version")
        self.assertIn("wire version 1", str(e))

    def test_defined_metric_must_be_finite_and_in_range(self):
        m = samples.metrics()
        m.volume_l = math.nan
        self.rejects(validate.metrics, m, "not_finite", "BagMetricsMsg.volume_l")
        m = samples.metrics()
        m.area_ratio = math.inf
        self.rejects(validate.metrics, m, "not_finite", "BagMetricsMsg.area_ratio")
        m = samples.metrics()
        m.area_alpha_cm2 = 1e300
        self.rejects(validate.metrics, m, "out_of_range", "BagMetricsMsg.area_alpha_cm2")
        m = samples.metrics()
        m.volume_l = -0.5
        self.rejects(validate.metrics, m, "out_of_range", "BagMetricsMsg.volume_l", "[0.0, 10000.0]")
        m = samples.metrics()
        m.alpha = -3.0  # alpha may be negative
        validate.metrics(m)

    def test_undefined_metric_must_be_nan(self):
        m = samples.metrics()
        m.validity &= ~codes.METRIC_VALIDITY.bit("elongation")
        self.rejects(validate.metrics, m, "inconsistent", "BagMetricsMsg.elongation", "must be NaN")

    def test_unknown_codes_and_flags(self):
        m = samples.metrics()
        m.mode = 0
        self.rejects(validate.metrics, m, "unknown_code", "BagMetricsMsg.mode", "metrics mode")
        m = samples.metrics()
        m.status |= 1 << 20
        self.rejects(validate.metrics, m, "unknown_flags", "BagMetricsMsg.status", "0x100000")
        m = samples.metrics()
        m.validity |= 1 << 12
        self.rejects(validate.metrics, m, "unknown_flags", "BagMetricsMsg.validity")

    def test_booleans_and_decisions(self):
        m = samples.metrics()
        m.open = 2
        self.rejects(validate.metrics, m, "unknown_code", "BagMetricsMsg.open", "boolean")
        m = samples.metrics()
        m.open, m.refine = 0, 1
        self.rejects(validate.metrics, m, "inconsistent", "BagMetricsMsg.refine", "refine implies open")
        m = samples.metrics()
        m.validity &= ~codes.METRIC_VALIDITY.bit("open")
        self.rejects(validate.metrics, m, "inconsistent", "BagMetricsMsg.open", "undefined decision")

    def test_reserved_and_counts(self):
        m = samples.metrics()
        m.reserved = 1
        self.rejects(validate.metrics, m, "inconsistent", "BagMetricsMsg.reserved")
        m = samples.metrics()
        m.n_rim = m.n_filtered + 1
        self.rejects(validate.metrics, m, "inconsistent", "BagMetricsMsg.n_rim", "n_rim > n_filtered")
        m = samples.metrics()
        m.hull2d_nverts = m.n_rim + 1
        self.rejects(validate.metrics, m, "inconsistent", "BagMetricsMsg.hull2d_nverts")


class TextRules(Expect):
    AT = "EpisodeEvent.text"

    def check(self, e):
        validate.event(e)

    def test_over_capacity(self):
        e = samples.event()
        e.text.len = wire.TEXT_CAPACITY + 1
        self.rejects(self.check, e, "over_capacity", self.AT, "capacity 256")

    def test_not_utf8(self):
        e = samples.event()
        samples.set_text(e.text, "ab")
        e.text.bytes[1] = 0xFF
        self.rejects(self.check, e, "not_utf8", self.AT, "valid up to byte 1")

    def test_padding_must_be_zero(self):
        e = samples.event()
        e.text.bytes[e.text.len + 3] = 1
        self.rejects(self.check, e, "inconsistent", self.AT, "past the text's length")

    def test_names(self):
        n = wire.Name()
        at = Field("EpisodeCommand", "bag")
        with self.assertRaises(WireError):
            validate.name(n, at)  # empty
        samples.set_text(n, "A\x07")
        with self.assertRaises(WireError) as cm:
            validate.name(n, at)
        self.assertIn("control characters", str(cm.exception))
        samples.set_text(n, "bag é")
        self.assertEqual(validate.name(n, at), "bag é")


class EventRules(Expect):
    def test_valid_events_pass(self):
        validate.event(samples.event())
        validate.event(samples.event("action_started", with_metrics=False))
        # A fault outside any episode has id 0.
        validate.event(samples.event("fault", episode_id=0, with_metrics=False))

    def test_episode_id_and_seq(self):
        e = samples.event("action_started", episode_id=0, with_metrics=False)
        self.rejects(validate.event, e, "int_out_of_range", "EpisodeEvent.episode_id")
        e = samples.event(seq=0)
        self.rejects(validate.event, e, "int_out_of_range", "EpisodeEvent.seq")

    def test_codes_and_reserved(self):
        e = samples.event()
        e.kind = 12
        self.rejects(validate.event, e, "unknown_code", "EpisodeEvent.kind", "event kind")
        e = samples.event()
        e.stage = 0
        self.rejects(validate.event, e, "unknown_code", "EpisodeEvent.stage")
        e = samples.event()
        e.reserved2[2] = 9
        self.rejects(validate.event, e, "inconsistent", "EpisodeEvent.reserved2")
        e = samples.event()
        e.reserved3[0] = 1
        self.rejects(validate.event, e, "inconsistent", "EpisodeEvent.reserved3")

    def test_embedded_metrics_are_checked_and_named(self):
        e = samples.event()
        e.metrics.volume_l = math.nan
        err = self.rejects(
            validate.event, e, "not_finite", "EpisodeEvent.metrics → BagMetricsMsg.volume_l"
        )
        self.assertIn("is not a finite number", str(err))

    def test_metrics_flag_and_snapshot_agree(self):
        e = samples.event()
        e.has_metrics = 0
        self.rejects(validate.event, e, "inconsistent", "EpisodeEvent.metrics", "empty BagMetricsMsg")
        e = samples.event(with_metrics=False)
        self.rejects(validate.event, e, "inconsistent", "EpisodeEvent.has_metrics", "carries metrics")
        e = samples.event()
        e.has_metrics = 3
        self.rejects(validate.event, e, "unknown_code", "EpisodeEvent.has_metrics")


class ReplyRules(Expect):
    def test_valid_replies_pass(self):
        validate.reply(samples.reply())
        validate.reply(samples.reply("rejected", "idle", episode_id=0, text="refused: x"))
        validate.reply(samples.reply("accepted", "aborted", episode_id=3))

    def test_rejection_must_say_why(self):
        r = samples.reply("rejected", "idle", episode_id=0, text="")
        self.rejects(validate.reply, r, "inconsistent", "EpisodeReply.text", "must say why")

    def test_phase_rules(self):
        r = samples.reply("accepted", "idle", episode_id=2)
        self.rejects(validate.reply, r, "inconsistent", "EpisodeReply.episode_id")
        r = samples.reply("accepted", "running", episode_id=0)
        self.rejects(validate.reply, r, "inconsistent", "EpisodeReply.episode_id")
        r = samples.reply("accepted", "running")
        r.stage = codes.EPISODE_STAGE.code("not_running")
        self.rejects(validate.reply, r, "inconsistent", "EpisodeReply.stage")
        r = samples.reply("accepted", "succeeded", episode_id=0)
        self.rejects(validate.reply, r, "inconsistent", "EpisodeReply.episode_id")
        r = samples.reply("accepted", "idle", episode_id=0)
        r.actions_done = 1
        self.rejects(validate.reply, r, "inconsistent", "EpisodeReply.actions_done")

    def test_request_id_and_codes(self):
        r = samples.reply(request_id=0)
        self.rejects(validate.reply, r, "int_out_of_range", "EpisodeReply.request_id")
        r = samples.reply()
        r.status = 3
        self.rejects(validate.reply, r, "unknown_code", "EpisodeReply.status", "reply status")
        r = samples.reply()
        r.phase = 0
        self.rejects(validate.reply, r, "unknown_code", "EpisodeReply.phase")


class StatusRules(Expect):
    def test_placeholder_and_report_pass(self):
        validate.status(samples.status(seq=0))
        validate.status(samples.status())

    def test_bad_loop_mode_names_the_arm(self):
        s = samples.status()
        s.arms[1].mode = 99
        self.rejects(validate.status, s, "unknown_code", "ControlStatus.arms.mode[1]", "loop mode")

    def test_pid_sample_and_reserved(self):
        s = samples.status()
        s.pid = 0
        self.rejects(validate.status, s, "int_out_of_range", "ControlStatus.pid")
        s = samples.status()
        s.arms[0].samples = 10
        s.arms[0].sample = 11
        self.rejects(validate.status, s, "int_out_of_range", "ControlStatus.arms.sample[0]")
        s = samples.status()
        s.arms[0].reserved[5] = 1
        self.rejects(validate.status, s, "inconsistent", "ControlStatus.arms.reserved[0]")
        s = samples.status()
        s.arms[1].realtime = 2
        self.rejects(validate.status, s, "unknown_code", "ControlStatus.arms.realtime[1]")


if __name__ == "__main__":
    unittest.main()
