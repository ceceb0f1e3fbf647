"""Type hints of the compiled module `ibri._ibri` (see its docstrings)."""

import os
from typing import Iterator, Mapping, Optional, Tuple, TypeAlias, Union

import numpy as np
import numpy.typing as npt

Rect: TypeAlias = Tuple[float, float, float, float]
"""(x, y, width, height) in pixels; the top-left pixel spans [0, 1) x [0, 1)."""

Value: TypeAlias = Union[bool, int, float, str]

def monotonic_ns() -> int:
    """CLOCK_MONOTONIC in nanoseconds: the clock of capture times and telemetry."""

def read_image(path: Union[str, os.PathLike[str]]) -> npt.NDArray[np.uint8]:
    """A JPEG or PNG file as H x W x C uint8 (RGB, or one channel for grey),
    decoded as `ibri camera` and `ibri track` decode it; a JPEG cut short
    comes with a UserWarning."""

class Connection:
    """A process's connection to one daemon instance."""

    def __init__(self, instance: Optional[str] = None) -> None:
        """The daemon instance `instance` (the daemon's default, "ibri", if None)."""
    @property
    def instance(self) -> str: ...
    def camera(self, name: str, initial_frame_bytes: int = 1 << 20) -> Camera: ...
    def control(self, timeout: float = 2.0) -> Control: ...
    def updates(self, target: Optional[int] = None, timeout: Optional[float] = None) -> Updates: ...

class Camera:
    """One camera's frame stream."""

    @property
    def name(self) -> str: ...
    def subscribers(self) -> int: ...
    def connect_readers(self) -> None: ...
    def loan(
        self, width: int, height: int, format: str = "rgb8", stride: Optional[int] = None
    ) -> FrameLoan:
        """A shared-memory buffer for one frame; format is one of "rgb8",
        "bgr8", "rgba8", "bgra8", "gray8"."""
    def publish_array(
        self,
        pixels: npt.NDArray[np.uint8],
        format: Optional[str] = None,
        capture_ns: Optional[int] = None,
    ) -> int:
        """Copies an H x W (x C) uint8 array once into a loan and publishes it;
        returns the frame's sequence number."""

class FrameLoan:
    """A frame buffer in a camera's shared memory, to write, then publish."""

    width: int
    height: int
    stride: int
    @property
    def format(self) -> str: ...
    @property
    def array(self) -> npt.NDArray[np.uint8]:
        """The buffer itself as H x W x C uint8; read-only once published."""
    def write(self, pixels: npt.NDArray[np.uint8]) -> None:
        """Copies a frame of the loan's size into it (streaming stores)."""
    def publish(self, capture_ns: Optional[int] = None) -> int: ...
    def discard(self) -> None: ...

class Control:
    """The daemon's control calls; each raises an `ibri.IbriError` subclass."""

    timeout: float
    def start(
        self,
        camera: str,
        rect: Rect,
        *,
        preset: Optional[str] = None,
        name: Optional[str] = None,
        lease: Optional[float] = None,
        overrides: Optional[Mapping[str, Value]] = None,
        normalized: bool = False,
        timeout: Optional[float] = None,
    ) -> int: ...
    def stop(self, target: int, *, timeout: Optional[float] = None) -> None: ...
    def renew(self, target: int, *, timeout: Optional[float] = None) -> None: ...
    def reinitialise(self, target: int, rect: Rect, *, timeout: Optional[float] = None) -> None: ...
    def list_targets(self, *, timeout: Optional[float] = None) -> list[TargetInfo]: ...
    def status(self, *, timeout: Optional[float] = None) -> DaemonStatus: ...

class Status:
    """What a target's box means."""

    TRACKING: Status
    UNCERTAIN: Status
    LOST: Status
    SOURCE_LOST: Status
    STOPPED: Status
    STARTING: Status
    def __str__(self) -> str:
        """The name used in logs, the CLI and the docs: "tracking", "lost", ..."""
    @property
    def carries_frame(self) -> bool: ...
    def __int__(self) -> int: ...

class Telemetry:
    """CLOCK_MONOTONIC timestamps and stage times of one update, in ns."""

    capture_ns: int
    publish_ns: int
    receive_ns: int
    processing_start_ns: int
    processing_end_ns: int
    box_publish_ns: int
    features_ns: int
    fft_ns: int
    detection_ns: int
    scale_ns: int
    training_ns: int
    skipped_frames: int
    @property
    def latency_ns(self) -> int:
        """From capture to the update's publication."""

class Update:
    """One target's state after one frame."""

    target: int
    camera: str
    frame_sequence: int
    rect: Rect
    status: Status
    confidence: float
    peak: float
    frame_width: int
    frame_height: int
    scale: float
    telemetry: Telemetry

class Updates(Iterator[Update]):
    """Track updates; iteration ends once none came within `timeout` s."""

    timeout: Optional[float]
    def next(self, timeout: Optional[float] = None) -> Optional[Update]: ...
    def try_next(self) -> Optional[Update]: ...
    def __iter__(self) -> Updates: ...
    def __next__(self) -> Update: ...

class TargetInfo:
    target: int
    name: str
    camera: str
    preset: str
    worker: int
    status: Status
    rect: Rect
    confidence: float
    frames_processed: int
    frames_skipped: int
    last_frame_sequence: int
    frame_width: int
    frame_height: int

class CameraInfo:
    name: str
    targets: int
    frames_received: int
    frames_rejected: int

class DaemonStatus:
    instance: str
    pid: int
    workers: int
    uptime_ms: int
    cameras: list[CameraInfo]
    targets: int
    requests: int
    request_errors: int
    frames_received: int
    frames_rejected: int
    frames_out_of_order: int
    frames_bad_timestamp: int
    updates_published: int
