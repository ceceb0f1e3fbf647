"""A detector hands a target over to the tracker: start it from the
detector's box, then follow its boxes and their latency.

    python follow.py --camera cam0 --box 560,124,20,23 --frames 100

The box stands in for a detection (x, y, width, height in pixels, 0-based
top-left). The target is leased: if this process dies, the daemon stops it
within the lease. Ctrl-C stops it at once.
"""

import argparse
import sys
import time

import ibri


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--instance", help="daemon instance (the default one if not given)")
    p.add_argument("--camera", default="camera0")
    p.add_argument("--box", required=True, help="x,y,width,height of the detection")
    p.add_argument("--preset", help="a built-in preset (the daemon's default if not given)")
    p.add_argument("--frames", type=int, default=0, help="stop after this many boxes (0: never)")
    p.add_argument("--lease", type=float, default=2.0, help="seconds")
    a = p.parse_args()
    box = tuple(float(v) for v in a.box.split(","))
    if len(box) != 4:
        p.error("--box takes x,y,width,height")

    connection = ibri.Connection(a.instance)
    control = connection.control(timeout=5.0)
    updates = connection.updates(timeout=a.lease / 2)
    try:
        target = control.start(a.camera, box, preset=a.preset, name="follow", lease=a.lease)
    except ibri.RejectedError as e:
        sys.exit(f"the daemon refused the target: {e}")
    except ibri.TimeoutError as e:
        sys.exit(f"no daemon: {e}")
    print(f"target {target} started on {a.camera}", file=sys.stderr)
    renewed = time.monotonic()
    boxes = 0
    try:
        while a.frames == 0 or boxes < a.frames:
            # Renew well within the lease, whether or not updates come.
            if time.monotonic() - renewed > a.lease / 3:
                control.renew(target)
                renewed = time.monotonic()
            u = updates.next(timeout=a.lease / 3)
            if u is None or u.target != target:
                continue
            if u.status == ibri.Status.STOPPED:
                print("stopped by the daemon", file=sys.stderr)
                return
            if not u.status.carries_frame:
                print(f"frame {u.frame_sequence}: {u.status}", file=sys.stderr)
                continue
            boxes += 1
            x, y, w, h = u.rect
            latency_ms = u.telemetry.latency_ns / 1e6
            print(
                f"frame {u.frame_sequence:6d}  {u.status!s:10}  "
                f"box {x:7.1f} {y:7.1f} {w:6.1f} {h:6.1f}  "
                f"confidence {u.confidence:6.2f}  latency {latency_ms:6.2f} ms"
            )
    except KeyboardInterrupt:
        pass
    finally:
        try:
            control.stop(target)
        except ibri.IbriError:
            pass  # already stopped, or the daemon went away


if __name__ == "__main__":
    main()
