"""The exceptions of the ibri client: one class per cause, all under
``IbriError``. A daemon's refusal is a ``RejectedError``; a bad box or
frame is also a ``ValueError``, no answer also a ``TimeoutError``."""

import builtins

__all__ = [
    "IbriError",
    "TransportError",
    "TimeoutError",
    "ProtocolError",
    "FrameError",
    "RejectedError",
    "InvalidNameError",
    "UnknownCameraError",
    "UnknownTargetError",
    "InvalidBoxError",
    "BadPresetError",
    "LimitError",
    "NoFramesError",
    "TrackerFailedError",
    "BadRequestError",
    "ShuttingDownError",
]


class IbriError(Exception):
    """Any error of the ibri client."""


class TransportError(IbriError):
    """Shared memory could not be set up or used (iceoryx2)."""


class TimeoutError(IbriError, builtins.TimeoutError):
    """No daemon answered within the call's timeout: it is not running, or
    is restarting."""


class ProtocolError(IbriError):
    """The daemon's reply could not be decoded, or answered another request."""


class FrameError(IbriError, ValueError):
    """A frame's layout, format or array is unusable, or a loan was used
    after it was published."""


class RejectedError(IbriError):
    """The daemon refused the request; the subclass names why."""


class InvalidNameError(RejectedError, ValueError):
    """A camera, instance or target name is empty, too long, or has other
    characters than A-Z a-z 0-9 _ -."""


class UnknownCameraError(RejectedError):
    """No camera publishes under that name."""


class UnknownTargetError(RejectedError):
    """No such target (never started, or already stopped)."""


class InvalidBoxError(RejectedError, ValueError):
    """The box is not finite and positive, or lies outside the frame."""


class BadPresetError(RejectedError, ValueError):
    """Unknown preset, unknown parameter or bad value."""


class LimitError(RejectedError):
    """The daemon already serves its limit of targets or cameras."""


class NoFramesError(RejectedError):
    """The camera sent no usable frame within the wait."""


class TrackerFailedError(RejectedError):
    """The tracker could not start on the frame."""


class BadRequestError(RejectedError):
    """The daemon did not understand the request."""


class ShuttingDownError(RejectedError):
    """The daemon is shutting down."""
