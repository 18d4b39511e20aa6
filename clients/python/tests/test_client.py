"""The Client over real iceoryx2 shared memory, against a fake control written here.

Each test runs in a private iceoryx2 domain and plays the daemon's side with iceoryx2's own
Python ports (events and bag-metrics publishers, the episode server, the status blackboard),
so the client's behaviour — replies, refusals, timeouts, invalid samples, filtering — is
tested without the Rust processes. The end-to-end test against the real ones is
``tests/harness/tests/python_client.rs``.

Needs the ``iceoryx2`` package at the daemon's version; without it these tests are skipped
with the reason, except under ``CI=true``, where they fail.
"""

import ctypes
import itertools
import os
import threading
import time
import unittest

from bilbo_client import Client, codes, wire
from bilbo_client.client import load_iceoryx2
from bilbo_client.errors import (
    BilboError,
    CommandRejected,
    IncompatibleIceoryx2,
    StackUnavailable,
    WireError,
)

from . import samples

try:
    iox2 = load_iceoryx2()
    MISSING = None
except IncompatibleIceoryx2 as e:
    iox2 = None
    MISSING = str(e)
    if os.environ.get("CI") == "true":
        raise
    print("SKIPPED test_client: {}".format(MISSING))

_domains = itertools.count()


def make_node(domain):
    config = iox2.config.default()
    config.global_cfg.prefix = iox2.FileName.new(domain)
    return (
        iox2.NodeBuilder.new()
        .config(config)
        .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
        .create(iox2.ServiceType.Ipc)
    )


class FakeControl:
    """The daemon's side of the services the client uses, with iceoryx2's Python ports."""

    def __init__(self, domain, prefix="bilbo", events_type=None):
        self.node = make_node(domain)
        base = prefix + "/v1/"

        def builder(name):
            return self.node.service_builder(iox2.ServiceName.new(base + name))

        self.events_service = (
            builder("events").publish_subscribe(events_type or wire.EpisodeEvent)
            .history_size(4).subscriber_max_buffer_size(16).create()
        )
        self.events = self.events_service.publisher_builder().create()
        self.metrics_service = (
            builder("bag_metrics").publish_subscribe(wire.BagMetricsMsg)
            .subscriber_max_buffer_size(8).create()
        )
        self.metrics = self.metrics_service.publisher_builder().create()
        self.episode_service = builder("episode").request_response(
            wire.EpisodeCommand, wire.EpisodeReply
        ).create()
        self.server = self.episode_service.server_builder().create()
        self.status_board = builder("status").blackboard_creator(wire.BlackboardKey).add(
            wire.BlackboardKey(wire.BLACKBOARD_KEY), samples.status(seq=0)
        ).create()
        self.status_writer = self.status_board.writer_builder().create()
        self.status_entry = self.status_writer.entry(
            wire.BlackboardKey(wire.BLACKBOARD_KEY), wire.ControlStatus
        )

    def serve_one(self, answer, timeout=5.0):
        """Receives one command and answers with ``answer(command)`` (None: no answer)."""
        deadline = time.monotonic() + timeout
        while True:
            active = self.server.receive()
            if active is not None:
                break
            if time.monotonic() > deadline:
                raise AssertionError("the client sent no command")
            time.sleep(0.001)
        cmd = wire.copy_from_address(wire.EpisodeCommand, active.payload_ptr)
        reply = answer(cmd)
        if reply is not None:
            active.send_copy(reply)
        active.delete()
        return cmd

    def close(self):
        for p in (self.events, self.metrics, self.server, self.status_writer):
            p.delete()
        self.status_board.delete()
        self.node = None


def in_thread(fn):
    """Runs ``fn`` in a thread; returns a function that joins it and returns (value, error)."""
    box = {}

    def run():
        try:
            box["value"] = fn()
        except BaseException as e:  # noqa: BLE001 - handed back to the test
            box["error"] = e

    t = threading.Thread(target=run)
    t.start()

    def join():
        t.join(30)
        return box.get("value"), box.get("error")

    return join


@unittest.skipIf(iox2 is None, "iceoryx2 {} is needed: {}".format("0.10.0", MISSING))
class ClientAgainstAFakeControl(unittest.TestCase):
    def setUp(self):
        self.domain = "bilbo_py{}_{}_".format(os.getpid(), next(_domains))
        self.clients = []
        self.fake = None

    def tearDown(self):
        for c in self.clients:
            c.close()
        if self.fake is not None:
            self.fake.close()
        self.fake = None
        self.clients = []
        for f in os.listdir("/dev/shm"):
            if f.startswith(self.domain):
                os.remove(os.path.join("/dev/shm", f))

    def client(self, **kw):
        kw.setdefault("open_timeout", 2.0)
        kw.setdefault("reply_timeout", 5.0)
        c = Client(domain=self.domain, **kw)
        self.clients.append(c)
        return c

    def control(self, **kw):
        self.fake = FakeControl(self.domain, **kw)
        return self.fake

    def test_start_episode_sends_the_command_and_sees_the_episode_from_its_start(self):
        fake = self.control()
        c = self.client()
        join = in_thread(lambda: c.start_episode("B", "easy", "dynamic-only", "tau"))

        def answer(cmd):
            # The episode's first event goes out before the reply, as in the daemon.
            fake.events.send_copy(samples.event("episode_started", seq=1, episode_id=5,
                                                with_metrics=False))
            return samples.reply(episode_id=5, request_id=cmd.request_id, text="started")

        cmd = fake.serve_one(answer)
        reply, error = join()
        self.assertIsNone(error)
        self.assertEqual(codes.COMMAND.name(cmd.command), "start")
        self.assertEqual(codes.EPISODE_MODE.name(cmd.mode), "dynamic_only")
        self.assertEqual(codes.METHOD.name(cmd.method), "tau")
        self.assertEqual(codes.INITIAL_STATE.name(cmd.state), "easy")
        self.assertEqual(bytes(cmd.bag.bytes[: cmd.bag.len]), b"B")
        self.assertTrue(reply.accepted)
        self.assertEqual((reply.episode_id, reply.phase, reply.text), (5, "running", "started"))
        events = c.poll_events()
        self.assertEqual([(e.kind, e.episode_id) for e in events], [("episode_started", 5)])

    def test_a_refusal_raises_with_the_reason_unless_unchecked(self):
        fake = self.control()
        c = self.client()
        refuse = lambda cmd: samples.reply(  # noqa: E731
            "rejected", "idle", 0, cmd.request_id, "refused: unknown bag \"Q\"")
        join = in_thread(lambda: c.start_episode("Q"))
        fake.serve_one(refuse)
        _, error = join()
        self.assertIsInstance(error, CommandRejected)
        self.assertIn("refused: unknown bag", str(error))
        self.assertFalse(error.reply.accepted)
        join = in_thread(lambda: c.start_episode("Q", check=False))
        fake.serve_one(refuse)
        reply, error = join()
        self.assertIsNone(error)
        self.assertEqual(reply.status, "rejected")

    def test_abort_and_status_commands(self):
        fake = self.control()
        c = self.client()
        join = in_thread(c.abort)
        cmd = fake.serve_one(lambda cmd: samples.reply(
            "accepted", "aborted", 2, cmd.request_id, "aborting"))
        reply, error = join()
        self.assertIsNone(error)
        self.assertEqual(codes.COMMAND.name(cmd.command), "abort")
        self.assertEqual(reply.phase, "aborted")
        join = in_thread(c.episode_status)
        first = cmd.request_id
        cmd = fake.serve_one(lambda cmd: samples.reply(
            "accepted", "aborted", 2, cmd.request_id, "episode 2 aborted"))
        reply, error = join()
        self.assertEqual(codes.COMMAND.name(cmd.command), "status")
        self.assertNotEqual(cmd.request_id, first, "every command has its own id")
        self.assertEqual(reply.text, "episode 2 aborted")

    def test_a_reply_to_another_request_or_an_invalid_reply_is_an_error(self):
        fake = self.control()
        c = self.client()
        join = in_thread(c.abort)
        fake.serve_one(lambda cmd: samples.reply(request_id=cmd.request_id + 1))
        _, error = join()
        self.assertIsInstance(error, WireError)
        self.assertIn("EpisodeReply.request_id", str(error))
        join = in_thread(c.abort)

        def broken(cmd):
            r = samples.reply(request_id=cmd.request_id)
            r.phase = 0
            return r

        fake.serve_one(broken)
        _, error = join()
        self.assertIsInstance(error, WireError)
        self.assertIn("EpisodeReply.phase = 0 is not a known episode phase code", str(error))

    def test_no_answer_is_a_timeout_naming_the_stack(self):
        fake = self.control()
        c = self.client(reply_timeout=0.2)
        join = in_thread(c.abort)
        fake.serve_one(lambda cmd: None)
        _, error = join()
        self.assertIsInstance(error, StackUnavailable)
        self.assertIn("did not answer within 0.2 s", str(error))
        self.assertIn(repr(self.domain), str(error))

    def test_events_are_filtered_by_episode_and_end_with_it(self):
        fake = self.control()
        c = self.client()
        c.poll_events()  # subscribe
        kinds = ["episode_started", "action_planned", "episode_aborted", "episode_started"]
        fake.events.send_copy(samples.event("action_started", seq=1, episode_id=3,
                                            with_metrics=False))
        fake.events.send_copy(samples.event("fault", seq=2, episode_id=0, with_metrics=False))
        for i, kind in enumerate(kinds):
            fake.events.send_copy(samples.event(kind, seq=3 + i, episode_id=4,
                                                with_metrics=False))
        got = list(c.events(episode_id=4, until_end=True, timeout=5))
        self.assertEqual([e.kind for e in got], kinds[:3])
        self.assertEqual([e.seq for e in got], [3, 4, 5])
        self.assertEqual(got[-1].outcome, "aborted")
        # wait_for_end: the ending event, each event to the callback, or a timeout.
        fake.events.send_copy(samples.event("metrics_measured", seq=7, episode_id=4))
        fake.events.send_copy(samples.event("episode_succeeded", seq=8, episode_id=4,
                                            with_metrics=False))
        seen = []
        end = c.wait_for_end(4, timeout=5, on_event=seen.append)
        self.assertEqual(end.outcome, "succeeded")
        self.assertEqual([e.seq for e in seen], [6, 7, 8])
        self.assertEqual(seen[1].metrics.volume_l, 4.5)
        with self.assertRaises(TimeoutError) as cm:
            c.wait_for_end(4, timeout=0.05)
        self.assertIn("episode 4 did not end within 0.05 s", str(cm.exception))

    def test_an_invalid_event_raises_or_is_skipped_and_counted(self):
        fake = self.control()
        strict = self.client()
        lenient = self.client(on_invalid="skip")
        strict.poll_events()
        lenient.poll_events()
        bad = samples.event(seq=1)
        bad.metrics.area_ratio = float("inf")
        fake.events.send_copy(bad)
        fake.events.send_copy(samples.event(seq=2))
        with self.assertRaises(WireError) as cm:
            strict.poll_events()
        self.assertIn("EpisodeEvent.metrics → BagMetricsMsg.area_ratio = inf", str(cm.exception))
        good = lenient.poll_events()
        self.assertEqual([e.seq for e in good], [2])
        self.assertEqual(lenient.invalid_received, 1)
        self.assertEqual(lenient.last_invalid.kind, "not_finite")

    def test_metrics_arrive_in_order_and_the_latest_is_kept(self):
        fake = self.control()
        c = self.client()
        self.assertIsNone(c.latest_metrics(timeout=0.01))
        for frame in (10, 11, 12):
            fake.metrics.send_copy(samples.metrics(frame))
        self.assertEqual([m.frame_number for m in c.poll_metrics()], [10, 11, 12])
        self.assertEqual(c.poll_metrics(), [])
        fake.metrics.send_copy(samples.metrics(13))
        fake.metrics.send_copy(samples.metrics(14))
        self.assertEqual(c.latest_metrics().frame_number, 14)
        fake.metrics.send_copy(samples.metrics(15))
        got = list(itertools.islice(c.metrics(timeout=5), 1))
        self.assertEqual(got[0].frame_number, 15)
        self.assertEqual(got[0].area_ratio, 0.92)
        self.assertEqual(list(c.metrics(timeout=0.02)), [])

    def test_status_blackboard(self):
        fake = self.control()
        c = self.client()
        with self.assertRaises(StackUnavailable) as cm:
            c.status()
        self.assertIn("has not reported yet", str(cm.exception))
        s = samples.status(seq=9)
        samples.set_text(s.last_fault, "left arm state is stale")
        fake.status_entry.update_with_copy(s)
        st = c.status()
        self.assertEqual((st.seq, st.pid), (9, 4242))
        self.assertEqual(st.last_fault, "left arm state is stale")
        s.arms[0].mode = 42
        fake.status_entry.update_with_copy(s)
        with self.assertRaises(WireError) as cm:
            c.status()
        self.assertIn("ControlStatus.arms.mode[0] = 42", str(cm.exception))

    def test_no_stack_is_a_clear_error_after_the_open_timeout(self):
        c = self.client(open_timeout=0.1)
        for call, service in (
            (c.poll_events, "bilbo/v1/events"),
            (c.poll_metrics, "bilbo/v1/bag_metrics"),
            (c.status, "bilbo/v1/status"),
            (c.abort, "bilbo/v1/episode"),
        ):
            with self.assertRaises(StackUnavailable) as cm:
                call()
            text = str(cm.exception)
            self.assertIn(repr(service), text)
            self.assertIn("does not exist after 0.1 s", text)
            self.assertIn("bilboctl up", text)

    def test_a_service_with_another_layout_is_named(self):
        class OtherEvent(ctypes.Structure):
            _fields_ = [("version", ctypes.c_uint32), ("kind", ctypes.c_uint32)]

            @staticmethod
            def type_name():
                return "bilbo::v1::EpisodeEvent"

        self.control(events_type=OtherEvent)
        c = self.client()
        with self.assertRaises(StackUnavailable) as cm:
            c.poll_events()
        self.assertIn("IncompatibleTypes", str(cm.exception))
        self.assertIn("another layout", str(cm.exception))

    def test_a_closed_client_says_so(self):
        self.control()
        c = self.client()
        c.poll_metrics()
        c.close()
        c.close()
        with self.assertRaises(BilboError) as cm:
            c.poll_events()
        self.assertIn("closed", str(cm.exception))


if __name__ == "__main__":
    unittest.main()
