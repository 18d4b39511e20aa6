"""Service names under a prefix, and the iceoryx2 domain, by the Rust side's rules
(``shm-types/src/services.rs``, ``domain.rs``).

- The **service prefix** (default ``bilbo``) separates stacks that share one iceoryx2 domain:
  ``bilbo/v1/events``. The ``v1`` is the wire version, so a build that speaks another one does
  not even find the services.
- The **iceoryx2 domain** (``bilboctl --domain``, the ``global.prefix`` of iceoryx2's config)
  separates everything; ``None`` is iceoryx2's default domain, where ``bilboctl up`` without
  ``--domain`` runs.
"""

from .wire import WIRE_VERSION

#: Longest accepted prefix, bytes.
MAX_PREFIX_LEN = 64
#: The default prefix of a production stack.
DEFAULT_PREFIX = "bilbo"
#: iceoryx2's own default domain prefix.
ICEORYX2_DEFAULT_DOMAIN = "iox2_"

_ALLOWED = set("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_.-")


def check_prefix(prefix, allow_slash, what):
    """``services::check_prefix``: ``ValueError`` naming ``what`` when ``prefix`` breaks a rule."""
    if not isinstance(prefix, str):
        raise ValueError("the {} must be a str, got {!r}".format(what, prefix))
    if not prefix:
        raise ValueError("the {} must not be empty".format(what))
    n = len(prefix.encode("utf-8"))
    if n > MAX_PREFIX_LEN:
        raise ValueError(
            "the {} {!r} is {} bytes long; at most {} are allowed".format(
                what, prefix, n, MAX_PREFIX_LEN
            )
        )
    for c in prefix:
        if c not in _ALLOWED and not (allow_slash and c == "/"):
            allowed = "A-Z a-z 0-9 _ . -" + (" and / between segments" if allow_slash else "")
            raise ValueError(
                "the {} {!r} contains {!r}; allowed are {}".format(what, prefix, c, allowed)
            )
    if any(s in ("", ".", "..") for s in prefix.split("/")):
        raise ValueError(
            "the {} {!r} has an empty segment (leading, trailing or doubled '/')".format(
                what, prefix
            )
        )


def check_domain(domain):
    """An iceoryx2 domain prefix (no ``/``); ``None`` means iceoryx2's default domain."""
    if domain is not None:
        check_prefix(domain, False, "iceoryx2 domain prefix")
    return domain


class ServiceNames:
    """The names of the services this client uses, under ``prefix``."""

    def __init__(self, prefix=DEFAULT_PREFIX):
        check_prefix(prefix, True, "service prefix")
        self.prefix = prefix
        base = "{}/v{}/".format(prefix, WIRE_VERSION)
        #: Bag metrics (pub/sub, ``BagMetricsMsg``), from bilbo-perception.
        self.bag_metrics = base + "bag_metrics"
        #: Episode events (pub/sub, ``EpisodeEvent``), from bilbo-control.
        self.events = base + "events"
        #: Episode commands (request-response, ``EpisodeCommand`` → ``EpisodeReply``).
        self.episode = base + "episode"
        #: The control's status report (blackboard, key 0 → ``ControlStatus``).
        self.status = base + "status"

    def all(self):
        """(what, name) of every service, for listings and the layout check."""
        return (
            ("bag_metrics", self.bag_metrics),
            ("events", self.events),
            ("episode", self.episode),
            ("status", self.status),
        )
