"""A camera process in Python: publishes a sequence folder (img/*.jpg), or a
synthetic moving scene, into a camera stream at a frame rate.

    python camera.py SEQUENCE_DIR --name cam0 --fps 30
    python camera.py --synthetic 1280x720 --name cam0 --fps 30 --duration 10

It takes the options of ``ibri camera`` (``--wait-targets``, ``--lockstep``,
``--duration`` replaying forwards then backwards), so either can feed the
daemon, and prints the same final line. Frames go straight into loaned
shared memory: a decoded frame is copied once into the loan (`loan.write`,
whose streaming stores leave the caches to the daemon), a synthetic one is
drawn in the loan's array.
"""

import argparse
import os
import sys
import time

import numpy as np

import ibri


def parse_size(text):
    w, _, h = text.partition("x")
    return int(w), int(h)


def sequence_frames(folder):
    img = os.path.join(folder, "img")
    names = sorted(
        n for n in os.listdir(img) if n.lower().endswith((".jpg", ".jpeg", ".png"))
    )
    if not names:
        sys.exit(f"{img}: no frames")
    return [os.path.join(img, n) for n in names]


class Scene:
    """A textured square crossing a textured background: frame k drawn
    straight into an array (the loan's)."""

    def __init__(self, width, height, frames):
        rng = np.random.default_rng(7)
        self.background = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
        self.target = rng.integers(0, 256, (40, 40, 3), dtype=np.uint8)
        self.frames = frames
        self.width, self.height = width, height

    def box(self, k):
        """The target's (x, y, width, height) in frame k."""
        span = self.width - 40 - 2 * 20
        x = 20 + span * (k % self.frames) / max(self.frames - 1, 1)
        return (round(x), self.height // 2 - 20, 40, 40)

    def draw(self, k, out):
        out[...] = self.background
        x, y, w, h = self.box(k)
        out[y : y + h, x : x + w] = self.target


def looped(k, frames):
    """Frame index of the k-th published frame: forwards, then backwards."""
    if frames < 2:
        return 0
    period = 2 * (frames - 1)
    at = k % period
    return min(at, period - at)


def wait_until(timeout, what, ok):
    deadline = time.monotonic() + timeout
    while not ok():
        if time.monotonic() >= deadline:
            sys.exit(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.005)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("sequence", nargs="?", help="sequence folder (img/ inside)")
    p.add_argument("--synthetic", metavar="WxH", help="a synthetic scene instead")
    p.add_argument("--frames", type=int, default=90, help="frames of the synthetic scene")
    p.add_argument("--instance", help="daemon instance (the default one if not given)")
    p.add_argument("--name", default="camera0")
    p.add_argument("--fps", type=float, default=30.0, help="0: as fast as possible")
    p.add_argument("--wait-targets", type=int, default=0)
    p.add_argument("--lockstep", action="store_true")
    p.add_argument("--no-wait", action="store_true")
    p.add_argument("--timeout", type=float, default=30.0)
    p.add_argument("--duration", type=float)
    a = p.parse_args()
    if (a.sequence is None) == (a.synthetic is None):
        p.error("give a sequence folder or --synthetic WxH")
    if a.lockstep and a.wait_targets == 0:
        p.error("--lockstep needs --wait-targets")

    if a.synthetic:
        width, height = parse_size(a.synthetic)
        scene = Scene(width, height, a.frames)
        frames = None
        count, fmt = a.frames, "rgb8"
    else:
        paths = sequence_frames(a.sequence)
        # Decoded once up front when looping, else frame by frame.
        frames = [ibri.read_image(q) for q in paths] if a.duration else None
        first = frames[0] if frames else ibri.read_image(paths[0])
        height, width, channels = first.shape
        count, fmt = len(paths), "rgb8" if channels == 3 else "gray8"

    connection = ibri.Connection(a.instance)
    camera = connection.camera(a.name, width * height * 3)
    updates = connection.updates() if a.lockstep else None
    if a.wait_targets > 0:
        control = connection.control()
        readers = [1]

        def targets_started():
            mine = [t for t in control.list_targets() if t.camera == a.name]
            readers[0] = len({t.worker for t in mine})
            return len(mine) >= a.wait_targets

        wait_until(a.timeout, "the targets to start", targets_started)
        wait_until(a.timeout, "the daemon to subscribe", lambda: camera.subscribers() >= readers[0])
    elif not a.no_wait:
        wait_until(a.timeout, "a reader", lambda: camera.subscribers() >= 1)
    camera.connect_readers()

    period = 1.0 / a.fps if a.fps > 0 else 0.0
    start = time.monotonic()
    published = 0
    k = 0
    while True:
        if a.duration is None and k == count:
            break
        due = start + period * k
        # Write the frame half a period ahead, publish it at its due time.
        time.sleep(max(0.0, due - period / 2 - time.monotonic()))
        if a.duration is not None and time.monotonic() - start >= a.duration:
            break
        index = looped(k, count) if a.duration is not None else k
        loan = camera.loan(width, height, fmt)
        if a.synthetic:
            scene.draw(index, loan.array)
        else:
            loan.write(frames[index] if frames else ibri.read_image(paths[index]))
        time.sleep(max(0.0, due - time.monotonic()))
        sequence = loan.publish()
        published += 1
        k += 1
        if updates is not None:
            seen = 0
            deadline = time.monotonic() + a.timeout
            while seen < a.wait_targets:
                u = updates.next(timeout=max(0.0, deadline - time.monotonic()))
                if u is None:
                    sys.exit("timed out waiting for the targets to process a frame")
                if u.camera == a.name and u.frame_sequence == sequence:
                    seen += 1
    source = a.synthetic or os.path.basename(os.path.normpath(a.sequence))
    print(f"camera {a.name}: published {published} frames of {source}", file=sys.stderr)


if __name__ == "__main__":
    main()
