"""A bilbo stack seen from Python: bag metrics, episode events, episode commands and the
control's status, over iceoryx2 0.10.0's Python bindings.

The client only *opens* services (it never creates one): each exists once its owner runs
(perception: ``bag_metrics``; control: ``events``, ``episode``, ``status``), and opening is
retried for ``open_timeout`` seconds, so a script may start together with the stack. It opens
without QoS settings, so the limits the Rust processes created the services with apply
(``shm-types/src/qos.rs``: one of each service's reader slots is meant for an observer like
this one).

Every sample is copied out of shared memory, released at once and validated
(``validate.py``) before a script sees it: a script can keep results as long as it likes
without pinning the stack's borrow slots, and nothing invalid is ever returned.

Time outs and polling use ``time.monotonic``; there is no background thread. Ports are
released by :meth:`Client.close` (or the ``with`` block); a client that is only garbage
collected releases them too, but not at a predictable moment.
"""

import collections
import os
import random
import time

from . import commands, validate, wire
from .errors import (
    BilboError,
    CommandRejected,
    Field,
    IncompatibleIceoryx2,
    StackUnavailable,
    WireError,
)
from .messages import Event, Metrics, Reply, Status
from .names import ServiceNames, check_domain

#: The iceoryx2 version of the Rust processes (``iceoryx2 = "0.10.0"`` in their Cargo.toml).
#: iceoryx2 stamps its version into every shared-memory segment and refuses other versions.
ICEORYX2_VERSION = "0.10.0"

# Open errors worth retrying: the service is not there yet, or is being re-created.
_RETRY_OPEN = ("DoesNotExist", "IsMarkedForDestruction", "HangsInCreation")


def load_iceoryx2():
    """The ``iceoryx2`` module, checked to be the daemon's version."""
    try:
        from importlib.metadata import PackageNotFoundError, version
    except ImportError:  # pragma: no cover - Python < 3.8 has no importlib.metadata
        raise IncompatibleIceoryx2("bilbo_client needs Python 3.8 or newer") from None
    try:
        found = version("iceoryx2")
    except PackageNotFoundError:
        raise IncompatibleIceoryx2(
            "the iceoryx2 Python package is not installed; install the daemon's version with "
            "`pip install iceoryx2=={}` (clients/python/requirements.txt)".format(ICEORYX2_VERSION)
        ) from None
    if found != ICEORYX2_VERSION:
        raise IncompatibleIceoryx2(
            "iceoryx2 {} is installed, but the bilbo processes use {}: iceoryx2 refuses "
            "shared memory of another version; `pip install iceoryx2=={}`".format(
                found, ICEORYX2_VERSION, ICEORYX2_VERSION
            )
        )
    import iceoryx2

    return iceoryx2


class Client:
    """A connection to one bilbo stack.

    ``domain``: the iceoryx2 domain (``bilboctl --domain``); ``None`` is iceoryx2's default,
    where ``bilboctl up`` runs without ``--domain``. ``prefix``: the service prefix
    (``bilboctl --prefix``, default ``bilbo``).

    ``on_invalid``: what to do with a received metrics sample or event that fails validation —
    ``"raise"`` (default: :class:`WireError` naming the field and the rule) or ``"skip"``
    (count it in ``invalid_received`` and keep the newest error in ``last_invalid``).
    """

    def __init__(
        self,
        domain=None,
        prefix="bilbo",
        *,
        node_name="bilbo-python",
        open_timeout=5.0,
        reply_timeout=10.0,
        poll_interval=0.005,
        on_invalid="raise"
    ):
        if on_invalid not in ("raise", "skip"):
            raise ValueError("on_invalid {!r}: expected 'raise' or 'skip'".format(on_invalid))
        self.names = ServiceNames(prefix)
        self.domain = check_domain(domain)
        self.open_timeout = float(open_timeout)
        self.reply_timeout = float(reply_timeout)
        self.poll_interval = float(poll_interval)
        self.on_invalid = on_invalid
        #: Samples dropped as invalid (``on_invalid="skip"``).
        self.invalid_received = 0
        #: The newest of them, as its :class:`WireError`.
        self.last_invalid = None
        self._iox2 = iox2 = load_iceoryx2()
        config = iox2.config.default()
        if domain is not None:
            config.global_cfg.prefix = iox2.FileName.new(domain)
        try:
            self._node = (
                iox2.NodeBuilder.new()
                .name(iox2.NodeName.new(node_name))
                .config(config)
                # Python keeps its own SIGINT handling (KeyboardInterrupt).
                .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                .create(iox2.ServiceType.Ipc)
            )
        except Exception as e:
            raise StackUnavailable(
                "cannot create an iceoryx2 node {!r} in {}: {!r}".format(
                    node_name, self._where(), e
                )
            ) from None
        self._services = {}
        self._ports = {}
        self._queues = {"events": collections.deque(), "bag_metrics": collections.deque()}
        # Request ids: unique per client (pid and a random salt), +1 per command.
        self._request_id = (os.getpid() << 20) | random.getrandbits(16)

    # -- life cycle ----------------------------------------------------------------------

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        """Releases every port and the node (idempotent)."""
        for port in self._ports.values():
            try:
                port.delete()
            except Exception:
                pass
        self._ports = {}
        self._services = {}
        self._node = None

    def _live_node(self):
        if self._node is None:
            raise BilboError("this bilbo client is closed")
        return self._node

    def _where(self):
        domain = "the default iceoryx2 domain" if self.domain is None else (
            "iceoryx2 domain {!r}".format(self.domain)
        )
        return "{} (prefix {!r})".format(domain, self.names.prefix)

    # -- opening -------------------------------------------------------------------------

    def _service(self, key, service_name, owner, build):
        """The port factory of ``service_name``, opened once and kept under ``key``."""
        if key not in self._services:
            self._services[key] = self._open(service_name, owner, build)
        return self._services[key]

    def _open(self, service_name, owner, build):
        """Opens ``service_name`` with ``build(service_builder)``, retrying while it does not
        exist yet (``owner`` names the process that creates it, for the error)."""
        name = self._iox2.ServiceName.new(service_name)
        deadline = time.monotonic() + self.open_timeout
        while True:
            try:
                return build(self._live_node().service_builder(name))
            except BilboError:
                raise
            except Exception as e:
                reason = str(e)
                if reason not in _RETRY_OPEN:
                    hint = ""
                    if "Incompatible" in reason:
                        hint = (
                            "; the service exists with another layout: this client speaks "
                            "bilbo wire v{} (see clients/python/README.md)".format(
                                wire.WIRE_VERSION
                            )
                        )
                    raise StackUnavailable(
                        "{} {!r} in {}: {}{}".format(
                            owner, service_name, self._where(), reason, hint
                        )
                    ) from None
                if time.monotonic() > deadline:
                    raise StackUnavailable(
                        "no {} in {}: the service {!r} does not exist after {:g} s "
                        "(start the stack with `bilboctl up`)".format(
                            owner, self._where(), service_name, self.open_timeout
                        )
                    ) from None
            time.sleep(0.02)

    def _subscriber(self, key, service_name, owner, payload):
        if key not in self._ports:
            service = self._service(
                key,
                service_name,
                owner,
                lambda b: b.publish_subscribe(payload).open(),
            )
            self._ports[key] = service.subscriber_builder().create()
        return self._ports[key]

    def _metrics_subscriber(self):
        return self._subscriber(
            "bag_metrics", self.names.bag_metrics, "bilbo-perception", wire.BagMetricsMsg
        )

    def _events_subscriber(self):
        return self._subscriber(
            "events", self.names.events, "bilbo-control", wire.EpisodeEvent
        )

    def _episode_client(self):
        if "episode" not in self._ports:
            service = self._service(
                "episode",
                self.names.episode,
                "bilbo-control",
                lambda b: b.request_response(wire.EpisodeCommand, wire.EpisodeReply).open(),
            )
            self._ports["episode"] = service.client_builder().create()
        return self._ports["episode"]

    # -- receiving -----------------------------------------------------------------------

    def _fill(self, stream):
        """Moves every sample queued now into ``self._queues[stream]``: copied out of shared
        memory, released, validated and decoded. A sample that fails validation raises
        (``on_invalid="raise"``) after the ones before it were queued, or is counted and
        dropped (``"skip"``)."""
        if stream == "events":
            subscriber, wire_type, decode = (
                self._events_subscriber(), wire.EpisodeEvent, Event.from_wire)
        else:
            subscriber, wire_type, decode = (
                self._metrics_subscriber(), wire.BagMetricsMsg, Metrics.from_wire)
        queue = self._queues[stream]
        while True:
            try:
                sample = subscriber.receive()
            except Exception as e:
                raise StackUnavailable(
                    "receiving {} in {}: {!r}".format(wire_type.__name__, self._where(), e)
                ) from None
            if sample is None:
                return
            try:
                raw = wire.copy_from_address(wire_type, sample.payload_ptr)
            finally:
                sample.delete()
            try:
                queue.append(decode(raw))
            except WireError as e:
                if self.on_invalid == "raise":
                    raise
                self.invalid_received += 1
                self.last_invalid = e

    def _take_all(self, stream):
        self._fill(stream)
        queue = self._queues[stream]
        out = list(queue)
        queue.clear()
        return out

    def _stream(self, stream, timeout):
        """Yields the stream's messages one by one as they arrive, until ``timeout`` s; what
        a consumer does not take stays queued for the next call."""
        deadline = None if timeout is None else time.monotonic() + timeout
        queue = self._queues[stream]
        while True:
            if not queue:
                self._fill(stream)
            if queue:
                yield queue.popleft()
                continue
            if deadline is not None and time.monotonic() >= deadline:
                return
            time.sleep(self.poll_interval)

    def poll_metrics(self):
        """Every bag-metrics message received since the last call, oldest first (non-blocking).

        Perception publishes one per marker frame (~120 Hz) and the service buffers 8 per
        reader, so poll at least every ~50 ms to see them all.
        """
        return self._take_all("bag_metrics")

    def metrics(self, timeout=None):
        """Yields bag-metrics messages as they arrive; ends after ``timeout`` s (``None``: never)."""
        return self._stream("bag_metrics", timeout)

    def latest_metrics(self, timeout=1.0):
        """The newest bag-metrics message, waiting up to ``timeout`` s for one; None if none."""
        deadline = time.monotonic() + timeout
        while True:
            got = self.poll_metrics()
            if got:
                return got[-1]
            if time.monotonic() > deadline:
                return None
            time.sleep(self.poll_interval)

    def poll_events(self):
        """Every episode event received since the last call, oldest first (non-blocking).

        The first call opens the subscription; the control keeps its last 32 events as
        history, which a new subscription receives first (filter by ``episode_id``).
        """
        return self._take_all("events")

    def events(self, episode_id=None, until_end=False, timeout=None):
        """Yields episode events as they arrive.

        ``episode_id``: only that episode's events (faults outside any episode, id 0, are
        skipped too). ``until_end``: stop after the event that ends the episode. ``timeout``:
        stop after that many seconds (``None``: never). Events after the end stay queued.
        """
        for e in self._stream("events", timeout):
            if episode_id is not None and e.episode_id != episode_id:
                continue
            yield e
            if until_end and e.ends_episode:
                return

    def wait_for_end(self, episode_id, timeout=None, on_event=None):
        """Waits for the end of episode ``episode_id`` and returns the ending :class:`Event`
        (``outcome`` is ``succeeded``, ``failed`` or ``aborted``); ``on_event`` is called with
        each of its events. ``TimeoutError`` if it does not end within ``timeout`` s."""
        for e in self.events(episode_id=episode_id, until_end=True, timeout=timeout):
            if on_event is not None:
                on_event(e)
            if e.ends_episode:
                return e
        raise TimeoutError(
            "episode {} did not end within {:g} s".format(episode_id, timeout)
        )

    # -- commands ------------------------------------------------------------------------

    def _next_request_id(self):
        self._request_id = (self._request_id + 1) & ((1 << 64) - 1) or 1
        return self._request_id

    def _command(self, cmd, check):
        client = self._episode_client()
        try:
            pending = client.send_copy(cmd)
        except Exception as e:
            raise StackUnavailable(
                "episode command not sent to {}: {!r}".format(self._where(), e)
            ) from None
        deadline = time.monotonic() + self.reply_timeout
        try:
            while True:
                response = pending.receive()
                if response is not None:
                    try:
                        raw = wire.copy_from_address(wire.EpisodeReply, response.payload_ptr)
                    finally:
                        response.delete()
                    reply = Reply.from_wire(raw)
                    if reply.request_id != cmd.request_id:
                        at = Field("EpisodeReply", "request_id")
                        raise WireError(
                            at,
                            "inconsistent",
                            "{} = {}: the reply answers another command than {}".format(
                                at, reply.request_id, cmd.request_id
                            ),
                        )
                    if check and not reply.accepted:
                        raise CommandRejected(reply)
                    return reply
                if time.monotonic() > deadline:
                    raise StackUnavailable(
                        "bilbo-control in {} did not answer within {:g} s".format(
                            self._where(), self.reply_timeout
                        )
                    )
                time.sleep(self.poll_interval)
        finally:
            pending.delete()

    def start_episode(self, bag="A", state="hard", mode="bilbo", method="opt", *, check=True):
        """Starts an episode; returns the control's :class:`Reply` (``episode_id`` is the new
        episode's). With ``check`` (default) a refusal raises :class:`CommandRejected` with
        the reason (an episode already running, a latched fault, an arm not holding, an
        unknown bag); without, the rejected reply is returned.

        The event subscription is opened before the command is sent, so :meth:`events` sees
        the episode from its ``episode_started`` on.
        """
        cmd = commands.start(self._next_request_id(), bag, state, mode, method)
        self._events_subscriber()
        return self._command(cmd, check)

    def abort(self, *, check=True):
        """Aborts the running episode (both arms stop together); returns the :class:`Reply`."""
        return self._command(commands.simple(self._next_request_id(), "abort"), check)

    def episode_status(self):
        """The running or last episode, as the control's :class:`Reply` (``phase``, ...)."""
        return self._command(commands.simple(self._next_request_id(), "status"), True)

    # -- status blackboard ---------------------------------------------------------------

    def status(self):
        """The control's newest status report (:class:`Status`), read from its blackboard.

        Opens, reads and lets go each time (as ``bilboctl status`` does), so the client
        never keeps a stopped daemon's status service alive. :class:`StackUnavailable` when
        no control runs or it has not reported yet.
        """
        key = wire.BlackboardKey(wire.BLACKBOARD_KEY)
        board = self._open(
            self.names.status,
            "bilbo-control",
            lambda b: b.blackboard_opener(wire.BlackboardKey).open(),
        )
        reader = None
        try:
            reader = board.reader_builder().create()
            entry = reader.entry(key, wire.ControlStatus)
            # `get` copies a consistent snapshot; `decode_as` copies it into a ctypes value.
            raw = entry.get().decode_as(wire.ControlStatus)
        except BilboError:
            raise
        except Exception as e:
            raise StackUnavailable(
                "reading {!r} in {}: {!r}".format(self.names.status, self._where(), e)
            ) from None
        finally:
            if reader is not None:
                reader.delete()
            board.delete()
        if raw.seq == 0:
            validate.status(raw)  # the placeholder still has to be well-formed
            raise StackUnavailable(
                "bilbo-control in {} has not reported yet".format(self._where())
            )
        return Status.from_wire(raw)

