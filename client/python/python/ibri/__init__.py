"""Client of the IBRI tracking service.

Camera processes publish frames into shared memory; the daemon tracks
targets on them; perception modules start, stop and follow targets::

    import ibri

    connection = ibri.Connection()              # the daemon's default instance
    camera = connection.camera("front")
    loan = camera.loan(1920, 1080, "rgb8")
    loan.array[:] = frame                       # the shared memory itself
    loan.publish()

    control = connection.control(timeout=2.0)
    target = control.start("front", (900, 500, 60, 40), preset="ibri", lease=5.0)
    for update in connection.updates(target, timeout=1.0):
        print(update.rect, update.status, update.telemetry.latency_ns)

Every object belongs to the thread that made it; a program with several
threads opens a ``Connection`` in each.
"""

from ibri import errors
from ibri.errors import *  # noqa: F403
from ibri._ibri import (
    Camera,
    CameraInfo,
    Connection,
    Control,
    DaemonStatus,
    FrameLoan,
    Status,
    TargetInfo,
    Telemetry,
    Update,
    Updates,
    monotonic_ns,
    read_image,
)

__all__ = errors.__all__ + [
    "Camera",
    "CameraInfo",
    "Connection",
    "Control",
    "DaemonStatus",
    "FrameLoan",
    "Status",
    "TargetInfo",
    "Telemetry",
    "Update",
    "Updates",
    "monotonic_ns",
    "read_image",
]
