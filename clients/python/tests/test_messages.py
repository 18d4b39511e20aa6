"""Decoding: codes become names, undefined metrics None, copies are independent."""

import ctypes
import unittest

from bilbo_client import codes, wire
from bilbo_client.errors import WireError
from bilbo_client.messages import Event, Metrics, Reply, Status

from . import samples


class Decoding(unittest.TestCase):
    def test_metrics(self):
        m = samples.metrics(frame=11)
        m.validity &= ~codes.METRIC_VALIDITY.bit("autobag_elongation")
        m.autobag_elongation = float("nan")
        d = Metrics.from_wire(m)
        self.assertEqual(d.frame_number, 11)
        self.assertEqual(d.mode, "bilbo_compatible")
        self.assertEqual(d.status, ("box_outliers_dropped",))
        self.assertEqual(d.volume_l, 4.5)
        self.assertIsNone(d.autobag_elongation, "undefined is None, never NaN")
        self.assertIs(d.open, True)
        self.assertIs(d.refine, False)
        self.assertEqual(d.n_rim, 20)

    def test_undefined_decision_is_none(self):
        m = samples.metrics()
        m.validity &= ~(codes.METRIC_VALIDITY.bit("open") | codes.METRIC_VALIDITY.bit("refine"))
        m.open = 0
        self.assertIsNone(Metrics.from_wire(m).open)

    def test_event(self):
        e = Event.from_wire(samples.event())
        self.assertEqual(e.kind, "metrics_measured")
        self.assertEqual(e.stage, "dynamic")
        self.assertEqual(e.text, "after action 1")
        self.assertEqual(e.metrics.area_ratio, 0.92)
        self.assertFalse(e.ends_episode)
        self.assertIsNone(e.outcome)
        end = Event.from_wire(samples.event("episode_aborted", with_metrics=False))
        self.assertTrue(end.ends_episode)
        self.assertEqual(end.outcome, "aborted")
        self.assertIsNone(end.metrics)

    def test_invalid_is_never_decoded(self):
        e = samples.event()
        e.version = 0
        with self.assertRaises(WireError):
            Event.from_wire(e)

    def test_reply_and_status(self):
        r = Reply.from_wire(samples.reply("rejected", "idle", 0, 5, "refused: unknown bag"))
        self.assertFalse(r.accepted)
        self.assertEqual((r.phase, r.stage, r.request_id), ("idle", "not_running", 5))
        s = Status.from_wire(samples.status())
        self.assertEqual(s.pid, 4242)
        self.assertEqual(s.uptime_s, 2.5)
        self.assertEqual([a.mode for a in s.arms], ["holding", "holding"])
        self.assertIsNone(s.last_fault)

    def test_copy_from_address_is_a_private_copy(self):
        m = samples.metrics()
        c = wire.copy_from_address(wire.BagMetricsMsg, ctypes.addressof(m))
        m.volume_l = 1.0
        self.assertEqual(c.volume_l, 4.5)
        self.assertEqual(bytes(c)[:8], bytes(samples.metrics())[:8])


if __name__ == "__main__":
    unittest.main()
