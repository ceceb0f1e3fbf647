"""What publishing a frame from Python costs, against NumPy's own copy of it.

    python bench/publish.py [--width 1920 --height 1080 --rounds 300]

Times, per frame: NumPy copying the frame into another array (the floor
for any copy; once into the same array, whose memory stays cached, and
once into one of eight in turn, which, like the camera's pool of buffers,
are out of cache when their turn comes), `camera.loan()` + `np.copyto(loan.array, frame)` +
`publish()`, the loan's overhead without the fill (loan + publish), and
`camera.publish_array(frame)`. No daemon reads the frames (delivery to a
reader adds a few microseconds, measured in docs/service.md). Prints median
and 90th percentile in ms.
"""

import argparse
import os
import time

import numpy as np

import ibri


def timed(rounds, f):
    samples = []
    for _ in range(rounds):
        t = time.perf_counter_ns()
        f()
        samples.append(time.perf_counter_ns() - t)
    samples.sort()
    return samples[len(samples) // 2] / 1e6, samples[len(samples) * 9 // 10] / 1e6


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--width", type=int, default=1920)
    p.add_argument("--height", type=int, default=1080)
    p.add_argument("--rounds", type=int, default=300)
    a = p.parse_args()
    w, h = a.width, a.height
    instance = f"bench{os.getpid()}"
    connection = ibri.Connection(instance)
    camera = connection.camera("bench", w * h * 3)
    frame = np.random.default_rng(1).integers(0, 256, (h, w, 3), dtype=np.uint8)
    other = np.empty_like(frame)
    turns = [np.empty_like(frame) for _ in range(8)]
    turn = [0]

    def copy_in_turn():
        turn[0] = (turn[0] + 1) % len(turns)
        np.copyto(turns[turn[0]], frame)

    def loan_fill_publish():
        loan = camera.loan(w, h, "rgb8")
        np.copyto(loan.array, frame)
        loan.publish()

    def loan_publish():
        loan = camera.loan(w, h, "rgb8")
        _ = loan.array  # taken, not filled
        loan.publish()

    for f in (loan_fill_publish, lambda: np.copyto(other, frame), copy_in_turn):
        timed(20, f)  # touch every page once
    results = [
        ("numpy copy, same array", timed(a.rounds, lambda: np.copyto(other, frame))),
        ("numpy copy, 8 in turn", timed(a.rounds, copy_in_turn)),
        ("loan + fill + publish", timed(a.rounds, loan_fill_publish)),
        ("loan + publish, no fill", timed(a.rounds, loan_publish)),
        ("publish_array", timed(a.rounds, lambda: camera.publish_array(frame))),
    ]
    print(f"{w}x{h} RGB ({w * h * 3 / 1e6:.1f} MB), {a.rounds} rounds: median / p90 ms")
    for name, (median, p90) in results:
        print(f"  {name:26} {median:7.3f}  {p90:7.3f}")
    for f in os.listdir("/dev/shm"):
        if f.startswith(f"ibri_{instance}_"):
            os.unlink(os.path.join("/dev/shm", f))


if __name__ == "__main__":
    main()
