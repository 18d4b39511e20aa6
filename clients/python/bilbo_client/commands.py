"""Building the commands a script sends, with its arguments checked first.

A bad argument (an unknown mode, a bag name that does not fit) is a ``ValueError`` naming the
argument, the value and what is accepted — raised here, before anything reaches the daemon.
The accepted spellings are those of ``bilboctl episode start`` (``dynamic-only``,
``refine-only``) and the wire names (``dynamic_only``, ``refinement_only``).
"""

import unicodedata

from . import codes, validate
from .wire import NAME_CAPACITY, WIRE_VERSION, EpisodeCommand, Name

#: bilboctl's spellings of the modes → wire names.
MODE_ALIASES = {
    "bilbo": "bilbo",
    "dynamic-only": "dynamic_only",
    "dynamic_only": "dynamic_only",
    "refine-only": "refinement_only",
    "refinement-only": "refinement_only",
    "refinement_only": "refinement_only",
}

#: The DMP methods a fling can use (``linear`` is implied by a refinement-only episode).
FLING_METHODS = ("opt", "tau", "tc")


def make_name(value, argument):
    """A wire ``Name`` holding ``value``; ``ValueError`` if it is not a usable name."""
    if not isinstance(value, str):
        raise ValueError("{}: expected a str, got {!r}".format(argument, value))
    if not value:
        raise ValueError("{}: a name must not be empty".format(argument))
    bad = [c for c in value if unicodedata.category(c) == "Cc"]
    if bad:
        raise ValueError(
            "{} {!r}: a name must not contain control characters (found U+{:04X})".format(
                argument, value, ord(bad[0])
            )
        )
    data = value.encode("utf-8")
    if len(data) > NAME_CAPACITY:
        raise ValueError(
            "{} {!r}: {} bytes of UTF-8 do not fit a name of {} bytes".format(
                argument, value, len(data), NAME_CAPACITY
            )
        )
    n = Name()
    n.len = len(data)
    for i, b in enumerate(data):
        n.bytes[i] = b
    return n


def _choice(argument, value, accepted):
    if value not in accepted:
        raise ValueError(
            "{} {!r}: expected one of {}".format(argument, value, ", ".join(accepted))
        )


def start(request_id, bag, state, mode, method):
    """A start command: ``bag`` (A–E or a configured name), ``state`` (``easy``/``hard``),
    ``mode`` (``bilbo``, ``dynamic-only``, ``refine-only``), ``method`` of the fling
    (``opt``, ``tau``, ``tc``; ignored for refine-only, which makes no fling)."""
    _choice("state", state, codes.INITIAL_STATE.names())
    _choice("mode", mode, tuple(MODE_ALIASES))
    _choice("method", method, FLING_METHODS)
    wire_mode = MODE_ALIASES[mode]
    # A refine-only episode never flings: its method on the wire is the linear one.
    wire_method = "linear" if wire_mode == "refinement_only" else method
    c = EpisodeCommand()
    c.version = WIRE_VERSION
    c.command = codes.COMMAND.code("start")
    c.state = codes.INITIAL_STATE.code(state)
    c.mode = codes.EPISODE_MODE.code(wire_mode)
    c.method = codes.METHOD.code(wire_method)
    c.request_id = request_id
    c.bag = make_name(bag, "bag")
    validate.command(c)
    return c


def simple(request_id, command):
    """An ``abort``, ``status``, ``execute`` or ``recover`` command (no parameters)."""
    _choice("command", command, ("abort", "status", "execute", "recover"))
    c = EpisodeCommand()
    c.version = WIRE_VERSION
    c.command = codes.COMMAND.code(command)
    c.request_id = request_id
    validate.command(c)
    return c
