"""A Python client of a bilbo stack over iceoryx2 0.10.0 shared memory.

Subscribe to bag metrics and episode events, start and abort episodes through bilbo-control's
episode service, and read the control's status blackboard::

    from bilbo_client import Client

    with Client(domain=None, prefix="bilbo") as bilbo:
        reply = bilbo.start_episode(bag="A", state="hard", mode="bilbo", method="opt")
        end = bilbo.wait_for_end(reply.episode_id, on_event=lambda e: print(e.kind, e.text))
        print(end.outcome)

The wire types (``wire``), codes (``codes``), checks (``validate``) and decoded messages
(``messages``) need only the standard library; ``Client`` needs the ``iceoryx2`` package at
the daemon's version (``pip install -r clients/python/requirements.txt``).
"""

from .client import ICEORYX2_VERSION, Client
from .errors import (
    BilboError,
    CommandRejected,
    Field,
    IncompatibleIceoryx2,
    StackUnavailable,
    WireError,
)
from .messages import ArmLoop, Event, Latency, Metrics, Reply, Status
from .names import DEFAULT_PREFIX, ServiceNames
from .wire import WIRE_VERSION

__all__ = [
    "ArmLoop",
    "BilboError",
    "Client",
    "CommandRejected",
    "DEFAULT_PREFIX",
    "Event",
    "Field",
    "ICEORYX2_VERSION",
    "IncompatibleIceoryx2",
    "Latency",
    "Metrics",
    "Reply",
    "ServiceNames",
    "StackUnavailable",
    "Status",
    "WIRE_VERSION",
    "WireError",
]
