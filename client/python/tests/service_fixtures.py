"""Helpers and fixtures for tests that run the service: the `ibri` binary,
a private daemon instance per test, Python camera processes, and the
development data."""

import itertools
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

import ibri

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
EXAMPLES = HERE.parent / "examples"
_counter = itertools.count()


def ibri_bin():
    """`IBRI_BIN`, else the workspace's debug build (`cargo build -p ibri-service`)."""
    path = Path(os.environ.get("IBRI_BIN", REPO / "target" / "debug" / "ibri"))
    if not path.exists():
        pytest.fail(f"{path} not found: build it with `cargo build -p ibri-service` or set IBRI_BIN")
    return path


def data_root():
    return Path(os.environ.get("IBRI_DATA", REPO.parent / "shared" / "data"))


def sequence(name):
    """A development sequence folder; the test is skipped without the data
    (failed where IBRI_REQUIRE_DATA is set, as in CI)."""
    path = data_root() / "sequences" / name
    if not path.is_dir():
        if os.environ.get("IBRI_REQUIRE_DATA"):
            pytest.fail(f"{path}: development data missing")
        pytest.skip(f"{path}: development data missing")
    return path


class Proc:
    """A child process, terminated (then killed) at the end of the test."""

    def __init__(self, args, **kw):
        self.p = subprocess.Popen(
            [str(a) for a in args], stdin=subprocess.DEVNULL, stderr=subprocess.PIPE, **kw
        )

    def stop(self):
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGTERM)
            try:
                self.p.wait(5)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()

    def kill(self):
        self.p.kill()
        self.p.wait()

    def finish(self, timeout):
        """Waits for the process to end; returns its stderr."""
        _, err = self.p.communicate(timeout=timeout)
        return err.decode()


class Instance:
    """A daemon instance of its own, and the processes of the test."""

    def __init__(self, test):
        test = "".join(c if c.isalnum() else "-" for c in test)
        self.name = f"py{os.getpid()}-{next(_counter)}-{test}"[:32]
        self.procs = []

    def spawn(self, args, **kw):
        p = Proc(args, **kw)
        self.procs.append(p)
        return p

    def daemon(self, *extra):
        p = self.ibri("daemon", *extra)
        control = ibri.Connection(self.name).control(timeout=0.2)
        deadline = time.monotonic() + 20
        while True:
            try:
                control.status()
                return p
            except ibri.TimeoutError:
                if time.monotonic() > deadline or p.p.poll() is not None:
                    pytest.fail("the daemon did not come up")

    def ibri(self, command, *args, **kw):
        """`ibri COMMAND --instance NAME ARGS...` as a process of this instance."""
        return self.spawn([ibri_bin(), command, "--instance", self.name, *args], **kw)

    def python_camera(self, *args):
        """examples/camera.py as a process of this instance."""
        return self.spawn(
            [sys.executable, EXAMPLES / "camera.py", "--instance", self.name, *args]
        )

    def close(self):
        for p in reversed(self.procs):
            p.stop()
        # iceoryx2 leaves one management file per instance behind.
        prefix = f"ibri_{self.name}_"
        for f in Path("/dev/shm").glob(prefix + "*"):
            f.unlink(missing_ok=True)


@pytest.fixture
def instance(request):
    t = Instance(request.node.name.removeprefix("test_"))
    yield t
    t.close()


def read_boxes(path):
    """A toolkit box file (groundtruth.txt, `ibri track`'s results: 1-based
    x,y,w,h lines) as 0-based (x, y, w, h) boxes."""
    boxes = []
    for line in Path(path).read_text().split("\n"):
        if line.strip():
            x, y, w, h = (float(v) for v in line.replace(",", " ").split())
            boxes.append((x - 1.0, y - 1.0, w, h))
    return boxes


def track_boxes(seq, preset):
    """The boxes `ibri track` writes for sequence folder `seq`."""
    with tempfile.TemporaryDirectory() as out:
        subprocess.run(
            [ibri_bin(), "track", seq, "--preset", preset, "--out", out],
            check=True,
            capture_output=True,
        )
        return read_boxes(Path(out) / f"{Path(seq).name}.txt")


def start_when_camera_exists(control, camera, rect, timeout=30, **kw):
    """Starts a target, waiting for its camera process to create the stream."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return control.start(camera, rect, **kw)
        except ibri.UnknownCameraError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.02)
