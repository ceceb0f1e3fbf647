"""The Python client against a real daemon process, with Python camera
processes (examples/camera.py) publishing into shared memory."""

import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import ibri
from service_fixtures import (
    EXAMPLES,
    read_boxes,
    sequence,
    start_when_camera_exists,
    track_boxes,
)

PRESET = "ibri-reference"


def collect(updates, target, frames, timeout=60):
    """The first `frames` boxes of processed frames of `target`."""
    got = []
    while len(got) < frames:
        u = updates.next(timeout=timeout)
        assert u is not None, f"updates stopped after {len(got)} of {frames}"
        if u.target == target and u.status.carries_frame:
            got.append(u)
    return got


def groundtruth_first(seq):
    return read_boxes(seq / "groundtruth.txt")[0]


def test_read_image_warns_of_a_jpeg_cut_short(tmp_path):
    frame = sorted((sequence("S0601") / "img").iterdir())[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        whole = ibri.read_image(frame)
    cut = tmp_path / "cut.jpg"
    cut.write_bytes(frame.read_bytes()[: frame.stat().st_size // 2])
    with pytest.warns(UserWarning, match="JPEG data ends early"):
        image = ibri.read_image(cut)
    assert image.shape == whole.shape


def test_boxes_equal_ibri_track_frame_for_frame(instance):
    seq = sequence("S0601")
    frames = len(os.listdir(seq / "img"))
    instance.daemon("--workers", "1")
    connection = ibri.Connection(instance.name)
    updates = connection.updates()
    control = connection.control(timeout=60)
    camera = instance.python_camera(
        seq, "--name", "uavdt", "--fps", "0", "--wait-targets", "1", "--lockstep"
    )
    target = start_when_camera_exists(control, "uavdt", groundtruth_first(seq), preset=PRESET)
    got = collect(updates, target, frames)
    assert f"published {frames} frames" in camera.finish(60)

    track = track_boxes(seq, PRESET)
    assert len(track) == frames
    for k, (u, r) in enumerate(zip(got, track)):
        assert u.frame_sequence == k + 1, "frame order"
        assert u.telemetry.skipped_frames == 0, "lock-step skips nothing"
        assert u.rect == r, f"frame {k + 1}"
        t = u.telemetry
        assert (
            t.capture_ns
            <= t.publish_ns
            <= t.receive_ns
            <= t.processing_start_ns
            <= t.processing_end_ns
            <= t.box_publish_ns
        )
        assert t.latency_ns == t.box_publish_ns - t.capture_ns


def test_a_target_drawn_into_loans_is_followed(instance):
    # The camera draws each frame straight into the loan's array: what the
    # daemon tracks is what Python wrote there.
    instance.daemon()
    connection = ibri.Connection(instance.name)
    updates = connection.updates()
    control = connection.control(timeout=20)
    frames = 60
    camera = instance.python_camera(
        "--synthetic", "320x240", "--frames", str(frames), "--fps", "0",
        "--wait-targets", "1", "--lockstep",
    )
    sys.path.insert(0, str(EXAMPLES))
    from camera import Scene

    scene = Scene(320, 240, frames)
    target = start_when_camera_exists(control, "camera0", scene.box(0))
    got = collect(updates, target, frames)
    camera.finish(60)
    errors = []
    for u in got:
        x, y, w, h = u.rect
        tx, ty, tw, th = scene.box(u.frame_sequence - 1)
        errors.append(np.hypot(x + w / 2 - tx - tw / 2, y + h / 2 - ty - th / 2))
    assert np.median(errors) < 2.0, errors
    assert max(errors) < 8.0, errors
    assert all(u.status == ibri.Status.TRACKING for u in got[1:])
    assert all((u.frame_width, u.frame_height) == (320, 240) for u in got)


def shm_mapping_of(address, instance_name):
    """The /dev/shm file of this instance mapped at `address`, if any."""
    for line in Path("/proc/self/maps").read_text().splitlines():
        fields = line.split()
        lo, hi = (int(v, 16) for v in fields[0].split("-"))
        if lo <= address < hi and len(fields) >= 6:
            return fields[5] if fields[5].startswith(f"/dev/shm/ibri_{instance_name}_") else None
    return None


def test_the_loan_array_is_the_shared_memory(instance):
    connection = ibri.Connection(instance.name)
    camera = connection.camera("cam0", 640 * 480 * 3)
    loan = camera.loan(640, 480, "rgb8", stride=640 * 3 + 64)
    array = loan.array
    assert array.shape == (480, 640, 3)
    assert array.strides == (640 * 3 + 64, 3, 1)
    assert not array.flags.owndata and array.flags.writeable
    assert array.base is camera
    first, last = array.ctypes.data, array[-1, -1, -1:].ctypes.data
    assert shm_mapping_of(first, instance.name) is not None
    assert shm_mapping_of(first, instance.name) == shm_mapping_of(last, instance.name)
    assert loan.array is array, "one view per loan"
    array[:] = 9
    assert loan.publish() == 1
    # The buffer now belongs to the daemon's readers and later frames.
    assert not array.flags.writeable
    with pytest.raises(ValueError):
        array[0, 0, 0] = 1
    with pytest.raises(ibri.FrameError):
        loan.publish()
    with pytest.raises(ibri.FrameError):
        _ = loan.array
    # Nothing written: refused, and the buffer goes back to the pool.
    with pytest.raises(ibri.FrameError):
        camera.loan(640, 480, "rgb8").publish()
    loan = camera.loan(64, 48, "gray8")
    assert loan.array.shape == (48, 64, 1)
    loan.discard()
    assert camera.publish_array(np.zeros((48, 64), np.uint8)) == 2
    # A frame held elsewhere, copied in by the loan itself.
    loan = camera.loan(64, 48, "rgb8", stride=64 * 3 + 8)
    with pytest.raises(ibri.FrameError, match="64x48"):
        loan.write(np.zeros((48, 63, 3), np.uint8))
    with pytest.raises(ibri.FrameError, match="channels"):
        loan.write(np.zeros((48, 64), np.uint8))
    frame = np.arange(48 * 64 * 3, dtype=np.uint32).astype(np.uint8).reshape(48, 64, 3)
    loan.write(frame)
    assert np.array_equal(loan.array, frame)
    assert loan.publish() == 3


def test_statuses_are_the_protocols():
    names = [str(s) for s in (ibri.Status.TRACKING, ibri.Status.UNCERTAIN, ibri.Status.LOST,
                              ibri.Status.SOURCE_LOST, ibri.Status.STOPPED, ibri.Status.STARTING)]
    assert names == ["tracking", "uncertain", "lost", "source-lost", "stopped", "starting"]
    assert [int(s) for s in (ibri.Status.TRACKING, ibri.Status.STARTING)] == [1, 6]
    assert ibri.Status.LOST.carries_frame and not ibri.Status.STOPPED.carries_frame
    assert ibri.Status.LOST != ibri.Status.TRACKING


def test_frame_errors_are_typed(instance):
    camera = ibri.Connection(instance.name).camera("cam0")
    with pytest.raises(ibri.FrameError, match="unknown pixel format"):
        camera.loan(64, 48, "yuv420")
    with pytest.raises(ibri.FrameError):
        camera.loan(0, 48, "rgb8")
    with pytest.raises(ibri.FrameError):
        camera.loan(64, 48, "rgb8", stride=100)
    with pytest.raises(ibri.FrameError, match="channels"):
        camera.publish_array(np.zeros((48, 64, 3), np.uint8), format="gray8")
    with pytest.raises(ibri.FrameError, match="shape"):
        camera.publish_array(np.zeros(10, np.uint8))
    with pytest.raises(ibri.FrameError, match="empty"):
        camera.publish_array(np.zeros((0, 64, 3), np.uint8))
    with pytest.raises(ibri.FrameError):
        camera.publish_array(np.zeros((48, 64, 2), np.uint8))
    # A frame taken out of a larger array (rows apart, pixels not contiguous) is fine.
    big = np.zeros((96, 128, 3), np.uint8)
    assert camera.publish_array(big[::2, ::2]) == 1
    assert camera.publish_array(big[10:58, 20:84]) == 2
    with pytest.raises(ibri.InvalidNameError):
        ibri.Connection(instance.name).camera("bad name!")
    with pytest.raises(ibri.InvalidNameError):
        ibri.Connection("x" * 40)


def test_no_daemon_is_a_timeout(instance):
    control = ibri.Connection(instance.name).control(timeout=0.1)
    started = time.monotonic()
    with pytest.raises(ibri.TimeoutError) as e:
        control.status()
    assert isinstance(e.value, TimeoutError)
    with pytest.raises(ibri.TimeoutError):
        control.list_targets(timeout=0.3)
    assert 0.35 < time.monotonic() - started < 5
    assert control.timeout == pytest.approx(0.1), "a call's own timeout is its own"
    with pytest.raises(ValueError):
        control.timeout = -1


def test_control_errors_are_typed_and_leave_the_daemon_serving(instance):
    instance.daemon()
    connection = ibri.Connection(instance.name)
    control = connection.control(timeout=10)
    instance.python_camera("--synthetic", "320x240", "--fps", "30", "--duration", "60")
    good = (140.0, 20.0, 40.0, 40.0)
    target = start_when_camera_exists(control, "camera0", good, name="good")

    with pytest.raises(ibri.UnknownCameraError, match="no-such-camera"):
        control.start("no-such-camera", good)
    for bad in [(float("nan"), 1, 10, 10), (1, 1, float("inf"), 10), (1, 1, 0, 10), (1, 1, -5, 10)]:
        with pytest.raises(ibri.InvalidBoxError):
            control.start("camera0", bad)
    with pytest.raises(ibri.InvalidBoxError, match="outside"):
        control.start("camera0", (5000, 100, 40, 40))
    with pytest.raises(ValueError):
        control.start("camera0", (5000, 100, 40, 40))
    with pytest.raises(ibri.BadPresetError):
        control.start("camera0", good, preset="no-such-preset")
    with pytest.raises(ibri.BadPresetError):
        control.start("camera0", good, overrides={"no_such_parameter": 1})
    with pytest.raises(ibri.BadPresetError):
        control.start("camera0", good, overrides={"learning_rate": "fast"})
    with pytest.raises(ibri.InvalidNameError):
        control.start("bad name!", good)
    with pytest.raises(ibri.UnknownTargetError):
        control.stop(987654)
    with pytest.raises(ibri.UnknownTargetError):
        control.reinitialise(987654, good)
    with pytest.raises(ibri.RejectedError):
        control.renew(987654)

    # Overrides that are right start a target with them.
    tuned = control.start("camera0", good, preset="ibri", overrides={"learning_rate": 0.02})
    listed = {t.target: t for t in control.list_targets()}
    assert set(listed) == {target, tuned}
    assert listed[target].name == "good" and listed[target].camera == "camera0"
    assert listed[tuned].preset == "ibri"
    control.reinitialise(tuned, good)
    control.stop(tuned)
    status = control.status()
    assert status.targets == 1
    assert [c.name for c in status.cameras] == ["camera0"]
    assert status.request_errors >= 10
    updates = connection.updates(target, timeout=5)
    u = next(iter(updates))
    assert u.target == target and u.status in (ibri.Status.TRACKING, ibri.Status.UNCERTAIN)


CLIENT = textwrap.dedent(
    """
    import sys, time, ibri
    control = ibri.Connection(sys.argv[1]).control(timeout=10)
    target = control.start("camera0", (140.0, 20.0, 40.0, 40.0), name="doomed", lease=0.5)
    updates = ibri.Connection(sys.argv[1]).updates(target)
    updates.next(timeout=5)
    print(target, flush=True)
    while True:
        control.renew(target)
        time.sleep(0.1)
    """
)


def test_a_killed_python_client_disturbs_nothing(instance):
    instance.daemon()
    connection = ibri.Connection(instance.name)
    control = connection.control(timeout=10)
    instance.python_camera("--synthetic", "320x240", "--fps", "30", "--duration", "60")
    steady = start_when_camera_exists(control, "camera0", (140.0, 20.0, 40.0, 40.0))
    client = instance.spawn([sys.executable, "-c", CLIENT, instance.name], stdout=subprocess.PIPE)
    doomed = int(client.p.stdout.readline())
    assert {t.target for t in control.list_targets()} == {steady, doomed}
    time.sleep(1.0)
    assert doomed in {t.target for t in control.list_targets()}, "renewed, it lives"
    client.p.send_signal(signal.SIGKILL)
    client.p.wait()

    # Its lease runs out: the daemon stops its target, and only its target.
    deadline = time.monotonic() + 5
    while doomed in {t.target for t in control.list_targets()}:
        assert time.monotonic() < deadline, "the dead client's target outlived its lease"
        time.sleep(0.05)
    updates = connection.updates(steady, timeout=5)
    seen = [next(iter(updates)) for _ in range(10)]
    assert [u.target for u in seen] == [steady] * 10
    assert all(u.status == ibri.Status.TRACKING for u in seen)
    again = control.start("camera0", (140.0, 20.0, 40.0, 40.0))
    assert {t.target for t in control.list_targets()} == {steady, again}
