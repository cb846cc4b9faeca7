"""Exceptions raised by the MCAP layer (:mod:`auv_smc_ros.bag`)."""


class BagError(RuntimeError):
    """Base class of every error raised by :mod:`auv_smc_ros.bag`."""


class UnknownMessageType(BagError, LookupError):
    """A message type has no installed definition (.msg file or type description)."""


class BagFormatError(BagError, ValueError):
    """A file is not a readable MCAP file in the ``ros2`` profile (or is truncated)."""


class BagWriteError(BagError, OSError):
    """A bag file cannot be created or written."""


class UnknownTopic(BagError, KeyError):
    """A message was written to a topic that was never added to the bag."""

    def __str__(self) -> str:
        """Return the message without the quotes :class:`KeyError` adds."""
        return str(self.args[0]) if self.args else ''
