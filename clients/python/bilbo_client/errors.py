"""What can go wrong, each with a message that names what, where and why."""


class BilboError(Exception):
    """Base of every error this client raises."""


class Field:
    """Where in a wire message a bad value sits, printed like the Rust side's
    ``bilbo_shm_types::Field``: ``EpisodeEvent.metrics → BagMetricsMsg.volume_l``,
    ``ControlStatus.arms.mode[1]``."""

    __slots__ = ("ty", "name", "index", "within")

    def __init__(self, ty, name, index=None, within=None):
        self.ty = ty
        self.name = name
        self.index = index
        self.within = within

    def at(self, index):
        """The same field at an array index."""
        return Field(self.ty, self.name, index, self.within)

    def inside(self, outer_ty, outer_field):
        """The same field, as part of ``outer_ty.outer_field``."""
        return Field(self.ty, self.name, self.index, (outer_ty, outer_field))

    def __str__(self):
        s = ""
        if self.within is not None:
            s = "{}.{} → ".format(*self.within)
        s += "{}.{}".format(self.ty, self.name)
        if self.index is not None:
            s += "[{}]".format(self.index)
        return s

    def __repr__(self):
        return "Field({!r})".format(str(self))


class WireError(BilboError):
    """A value received from shared memory that must not be used.

    ``at`` is the :class:`Field`, ``kind`` one of ``version``, ``not_finite``,
    ``out_of_range``, ``int_out_of_range``, ``unknown_code``, ``unknown_flags``,
    ``over_capacity``, ``not_utf8``, ``inconsistent`` (the Rust ``WireError`` variants).
    """

    def __init__(self, at, kind, message):
        super().__init__(message)
        self.at = at
        self.kind = kind

    def inside(self, outer_ty, outer_field):
        """The same error, reported as part of ``outer_ty.outer_field``."""
        at = self.at.inside(outer_ty, outer_field)
        inner = str(self.at)
        message = str(self)
        if message.startswith(inner):
            message = str(at) + message[len(inner) :]
        return WireError(at, self.kind, message)


class StackUnavailable(BilboError):
    """No bilbo stack answered: a service does not exist, or the control did not reply."""


class CommandRejected(BilboError):
    """bilbo-control refused a command; ``reply`` holds its answer (``reply.text`` says why)."""

    def __init__(self, reply):
        super().__init__("bilbo-control refused the command: {}".format(reply.text))
        self.reply = reply


class IncompatibleIceoryx2(BilboError):
    """The iceoryx2 Python package is missing or not the daemon's version."""
