"""`ibri mavlink` between a real daemon, a camera process and a simulated
ground station (pymavlink, MAVLink 2 over UDP)."""

import os
import signal
import socket
import time


os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

import ibri  # noqa: E402
from service_fixtures import ibri_bin, read_boxes, sequence, track_boxes  # noqa: E402

M = mavutil.mavlink
CAMERA_COMPONENT = 100
PRESET = "ibri-reference"


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class GroundStation:
    """A ground station listening on `port`, as QGroundControl does."""

    def __init__(self, port):
        self.link = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{port}", source_system=255, source_component=190, dialect="common"
        )

    def wait(self, kind, timeout=10.0, where=lambda m: True, component=CAMERA_COMPONENT):
        """The next `kind` message from the camera component that `where` accepts."""
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            m = self.link.recv_match(type=kind, blocking=True, timeout=left)
            if m is not None and m.get_srcComponent() == component and where(m):
                return m
        return None

    def statuses(self, seconds, component=CAMERA_COMPONENT):
        """Every CAMERA_TRACKING_IMAGE_STATUS of the next `seconds`."""
        out = []
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            m = self.link.recv_match(type="CAMERA_TRACKING_IMAGE_STATUS", blocking=True, timeout=left)
            if m is not None and m.get_srcComponent() == component:
                out.append(m)
        return out

    def command(self, cmd, *params, component=CAMERA_COMPONENT, timeout=8.0):
        """Sends COMMAND_LONG; returns the ACK's result (None if none came)."""
        p = list(params) + [0.0] * (7 - len(params))
        self.link.mav.command_long_send(1, component, cmd, 0, *p)
        ack = self.wait("COMMAND_ACK", timeout, lambda m: m.command == cmd, component)
        return None if ack is None else ack.result

    def text(self, timeout=2.0, component=CAMERA_COMPONENT):
        m = self.wait("STATUSTEXT", timeout, component=component)
        return None if m is None else m.text

    def close(self):
        self.link.close()


def bridge(instance, port, *args):
    return instance.ibri("mavlink", "--connect", f"udpout:127.0.0.1:{port}", *args)


def start_rectangle(gcs, corners, timeout=20):
    """TRACK_RECTANGLE, again while it fails: the camera may not publish yet."""
    deadline = time.monotonic() + timeout
    while True:
        result = gcs.command(M.MAV_CMD_CAMERA_TRACK_RECTANGLE, *corners)
        if result != M.MAV_RESULT_FAILED or time.monotonic() > deadline:
            return result
        time.sleep(0.1)


def centre(b):
    return (b[0] + b[2] / 2, b[1] + b[3] / 2)


def distance(a, b):
    (ax, ay), (bx, by) = centre(a), centre(b)
    return ((ax - bx) ** 2 + (ay - by) ** 2) ** 0.5


def test_a_ground_station_selects_follows_and_stops_a_target(instance):
    seq = sequence("S0601")
    frames = sorted((seq / "img").iterdir())
    height, width = ibri.read_image(frames[0]).shape[:2]
    truth = read_boxes(seq / "groundtruth.txt")
    instance.daemon("--workers", "1")
    port = free_port()
    gcs = GroundStation(port)
    link = bridge(instance, port, "--camera", "uavdt", "--preset", PRESET)

    heartbeat = gcs.wait("HEARTBEAT")
    assert heartbeat is not None and heartbeat.type == M.MAV_TYPE_CAMERA
    assert gcs.command(M.MAV_CMD_REQUEST_MESSAGE, 259) == M.MAV_RESULT_ACCEPTED
    info = gcs.wait("CAMERA_INFORMATION")
    assert info.flags & M.CAMERA_CAP_FLAGS_HAS_TRACKING_RECTANGLE
    assert info.flags & M.CAMERA_CAP_FLAGS_HAS_TRACKING_POINT

    updates = ibri.Connection(instance.name).updates()
    # Lock-step at 20 fps: every frame is tracked, as by `ibri track`.
    camera = instance.ibri(
        "camera", seq, "--name", "uavdt", "--fps", "20", "--wait-targets", "1", "--lockstep"
    )
    x, y, w, h = truth[0]
    corners = (x / width, y / height, (x + w) / width, (y + h) / height)
    assert start_rectangle(gcs, corners) == M.MAV_RESULT_ACCEPTED
    statuses = gcs.statuses(len(frames) / 20 + 1.5)
    camera.finish(30)
    got = []
    while (u := updates.next(timeout=0.5)) is not None:
        if u.status.carries_frame:
            got.append(u)

    active = [s for s in statuses if s.tracking_status == M.CAMERA_TRACKING_STATUS_FLAGS_ACTIVE]
    assert len(active) >= 0.6 * 10 * len(frames) / 20, "about 10 status messages a second"
    assert all(s.tracking_mode == M.CAMERA_TRACKING_MODE_RECTANGLE for s in active)
    # Each status box is one of the daemon's boxes, normalised to the frame.
    by_frame = {}
    for s in active:
        box = (
            s.rec_top_x * width,
            s.rec_top_y * height,
            (s.rec_bottom_x - s.rec_top_x) * width,
            (s.rec_bottom_y - s.rec_top_y) * height,
        )
        match = [u for u in got if max(abs(a - b) for a, b in zip(box, u.rect)) < 0.01]
        assert match, f"status box {box} is no update's box"
        by_frame[match[0].frame_sequence] = box
    assert len(by_frame) >= 0.5 * len(active)

    track = track_boxes(seq, PRESET)
    # MAVLink carries the corners as float32 fractions: the tracker starts a
    # hundred-thousandth of a pixel away from `ibri track`'s box, which
    # shows only where the response is ambiguous.
    sampled = sorted(by_frame)
    precision = sum(distance(by_frame[k], truth[k - 1]) <= 20 for k in sampled) / len(sampled)
    reference = sum(distance(track[k - 1], truth[k - 1]) <= 20 for k in sampled) / len(sampled)
    assert precision >= reference - 0.1, (precision, reference)
    gaps = sorted(distance(by_frame[k], track[k - 1]) for k in sampled)
    assert gaps[len(gaps) // 2] < 1.0, gaps

    assert gcs.command(M.MAV_CMD_CAMERA_STOP_TRACKING) == M.MAV_RESULT_ACCEPTED
    idle = gcs.wait(
        "CAMERA_TRACKING_IMAGE_STATUS",
        where=lambda m: m.tracking_status == M.CAMERA_TRACKING_STATUS_FLAGS_IDLE,
    )
    assert idle is not None
    assert ibri.Connection(instance.name).control().list_targets() == []
    link.p.send_signal(signal.SIGTERM)
    report = link.finish(10)
    assert "update to status message p50" in report, report
    print(report.strip().splitlines()[-1])
    gcs.close()


def test_bad_commands_are_denied_with_their_reason(instance):
    instance.daemon()
    instance.python_camera("--synthetic", "320x240", "--fps", "30", "--duration", "60", "--no-wait")
    port = free_port()
    gcs = GroundStation(port)
    bridge(instance, port)
    assert gcs.wait("HEARTBEAT") is not None
    denied = M.MAV_RESULT_DENIED
    assert gcs.command(M.MAV_CMD_CAMERA_TRACK_RECTANGLE, -0.1, 0.2, 0.5, 0.6) == denied
    assert "0..1" in gcs.text()
    assert gcs.command(M.MAV_CMD_CAMERA_TRACK_RECTANGLE, 0.5, 0.2, 0.5, 0.6) == denied
    assert gcs.command(M.MAV_CMD_CAMERA_TRACK_RECTANGLE, 0.6, 0.2, 0.5, 0.6) == denied
    assert gcs.command(M.MAV_CMD_CAMERA_TRACK_POINT, 0.5, 0.5, 0.0) == denied
    assert gcs.command(M.MAV_CMD_CAMERA_TRACK_POINT, 1.5, 0.5, 0.1) == denied
    assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 33, 100000) == denied
    assert gcs.command(31000) == M.MAV_RESULT_UNSUPPORTED
    # A box the daemon finds under one pixel on the frame.
    assert start_rectangle(gcs, (0.5, 0.5, 0.501, 0.501)) == denied

    # A bridge for a camera nobody publishes: the daemon's reason comes back.
    bridge(instance, port, "--camera", "nosuch", "--component-id", "101")
    assert gcs.wait("HEARTBEAT", component=101) is not None
    assert gcs.command(M.MAV_CMD_CAMERA_TRACK_RECTANGLE, 0.1, 0.1, 0.2, 0.2, component=101) == (
        M.MAV_RESULT_FAILED
    )
    assert "unknown camera" in gcs.text(component=101)
    # A bridge whose daemon does not run.
    other = f"{instance.name[:24]}-none"
    instance.spawn(
        [ibri_bin(), "mavlink", "--instance", other, "--connect", f"udpout:127.0.0.1:{port}",
         "--component-id", "102"]
    )
    assert gcs.wait("HEARTBEAT", component=102) is not None
    result = gcs.command(M.MAV_CMD_CAMERA_TRACK_RECTANGLE, 0.1, 0.1, 0.2, 0.2, component=102)
    assert result == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert "does not answer" in gcs.text(component=102)
    gcs.close()


def test_points_rates_a_vanishing_ground_station_and_a_dead_bridge(instance):
    instance.daemon()
    instance.python_camera("--synthetic", "320x240", "--fps", "30", "--duration", "60", "--no-wait")
    port = free_port()
    gcs = GroundStation(port)
    link = bridge(instance, port, "--lease", "1")
    assert gcs.wait("HEARTBEAT") is not None
    # A point on the static background, 20 px radius: a 40 x 40 px square.
    deadline = time.monotonic() + 20
    while (r := gcs.command(M.MAV_CMD_CAMERA_TRACK_POINT, 0.5, 0.15, 20 / 320)) == M.MAV_RESULT_FAILED:
        assert time.monotonic() < deadline
        time.sleep(0.1)
    assert r == M.MAV_RESULT_ACCEPTED
    # Started in fractions of the frame, the box is squared up in pixels
    # once the bridge knows the frame's size.
    s = gcs.wait(
        "CAMERA_TRACKING_IMAGE_STATUS",
        where=lambda m: m.tracking_status == M.CAMERA_TRACKING_STATUS_FLAGS_ACTIVE
        and abs((m.rec_bottom_x - m.rec_top_x) * 320 - (m.rec_bottom_y - m.rec_top_y) * 240) < 2,
    )
    assert s is not None and s.tracking_mode == M.CAMERA_TRACKING_MODE_POINT
    side_x = (s.rec_bottom_x - s.rec_top_x) * 320
    side_y = (s.rec_bottom_y - s.rec_top_y) * 240
    assert abs(side_x - 40) < 2 and abs(side_y - 40) < 2, (side_x, side_y)
    assert abs(s.point_x - 0.5) < 0.02 and abs(s.radius - 20 / 320) < 0.01

    # The status rate follows MAV_CMD_SET_MESSAGE_INTERVAL.
    assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 275, 200_000) == M.MAV_RESULT_ACCEPTED
    gcs.statuses(0.3)
    assert 7 <= len(gcs.statuses(2.0)) <= 13
    assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 275, 0) == M.MAV_RESULT_ACCEPTED
    gcs.statuses(0.3)
    assert 15 <= len(gcs.statuses(2.0)) <= 25
    assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 275, -1) == M.MAV_RESULT_ACCEPTED
    gcs.statuses(0.3)
    assert gcs.statuses(1.0) == []
    assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 275, 0) == M.MAV_RESULT_ACCEPTED

    # The ground station goes away and comes back: tracking went on.
    gcs.close()
    time.sleep(1.5)
    assert link.p.poll() is None
    gcs = GroundStation(port)
    s = gcs.wait(
        "CAMERA_TRACKING_IMAGE_STATUS",
        where=lambda m: m.tracking_status == M.CAMERA_TRACKING_STATUS_FLAGS_ACTIVE,
    )
    assert s is not None

    # A killed bridge's target stops within its lease.
    control = ibri.Connection(instance.name).control()
    assert len(control.list_targets()) == 1
    link.p.send_signal(signal.SIGKILL)
    deadline = time.monotonic() + 4
    while control.list_targets():
        assert time.monotonic() < deadline, "the dead bridge's target outlived its lease"
        time.sleep(0.05)
    gcs.close()


def test_the_daemon_restarting_under_the_bridge(instance):
    daemon = instance.daemon()
    instance.python_camera("--synthetic", "320x240", "--fps", "30", "--duration", "90", "--no-wait")
    port = free_port()
    gcs = GroundStation(port)
    bridge(instance, port, "--lease", "1")
    assert gcs.wait("HEARTBEAT") is not None
    assert start_rectangle(gcs, (140 / 320, 20 / 240, 180 / 320, 60 / 240)) == M.MAV_RESULT_ACCEPTED

    def status_is(flag, timeout=10, boxed=False):
        return gcs.wait(
            "CAMERA_TRACKING_IMAGE_STATUS",
            timeout,
            lambda m: m.tracking_status == flag and (not boxed or m.rec_top_x == m.rec_top_x),
        )

    assert status_is(M.CAMERA_TRACKING_STATUS_FLAGS_ACTIVE) is not None
    daemon.kill()
    assert status_is(M.CAMERA_TRACKING_STATUS_FLAGS_ERROR) is not None, "the loss is reported"
    instance.daemon()
    back = status_is(M.CAMERA_TRACKING_STATUS_FLAGS_ACTIVE, timeout=20, boxed=True)
    assert back is not None, "tracking resumed with a box"
    assert abs(back.rec_top_x * 320 - 140) < 5 and abs(back.rec_top_y * 240 - 20) < 5
    listed = ibri.Connection(instance.name).control().list_targets()
    assert [t.name for t in listed] == ["mavlink"]
    gcs.close()


def test_a_listening_bridge_answers_whoever_commands_it(instance):
    # `udpin`: the bridge listens (as on a router's endpoint) and answers the
    # last sender; a ground station that sends first is heard and answered.
    instance.daemon()
    port = free_port()
    instance.ibri("mavlink", "--connect", f"udpin:127.0.0.1:{port}")
    gcs = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{port}", source_system=255, source_component=190, dialect="common"
    )
    deadline = time.monotonic() + 10
    ack = None
    while ack is None and time.monotonic() < deadline:
        gcs.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        gcs.mav.command_long_send(1, CAMERA_COMPONENT, M.MAV_CMD_REQUEST_MESSAGE, 0, 259, 0, 0, 0, 0, 0, 0)
        ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
    info = gcs.recv_match(type="CAMERA_INFORMATION", blocking=True, timeout=5)
    assert info is not None and info.flags & M.CAMERA_CAP_FLAGS_HAS_TRACKING_RECTANGLE
    gcs.close()
