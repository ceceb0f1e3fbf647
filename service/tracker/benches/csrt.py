"""OpenCV's CSRT tracker timed as `ibri bench` times the presets.

The speed targets are stated against CSRT measured on the same host: one
thread, frames decoded first, only the update calls timed, each sequence's
fastest of --rounds runs, the median over the sequences. Needs
opencv-contrib-python-headless; pin the process to one core with taskset.

    taskset -c 1 python3 service/tracker/benches/csrt.py $IBRI_DATA/sequences
"""

import argparse
import os
import statistics
import time
from pathlib import Path

import cv2


def first_box(sequence: Path) -> tuple[int, int, int, int]:
    line = (sequence / "groundtruth.txt").read_text().splitlines()[0]
    x, y, w, h = (float(v) for v in line.replace("\t", ",").split(",")[:4])
    # The toolkits' boxes are 1-based; OpenCV's 0-based.
    return round(x - 1), round(y - 1), round(w), round(h)


def host() -> str:
    """The processor as `ibri bench` names it."""
    fields = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            fields.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    cpu = fields.get("model name", "unknown processor")
    if "cpu family" in fields and "model" in fields:
        cpu += f" (family {fields['cpu family']}, model {fields['model']})"
    cpus = os.cpu_count() or 1
    return f"{cpu}, {cpus} CPU{'s' if cpus > 1 else ''}"


def fastest_fps(sequence: Path, rounds: int) -> tuple[int, float]:
    frames = [cv2.imread(str(p)) for p in sorted((sequence / "img").glob("*.jpg"))]
    box = first_box(sequence)
    best = 0.0
    for _ in range(rounds):
        tracker = cv2.TrackerCSRT_create()
        tracker.init(frames[0], box)
        start = time.perf_counter()
        for frame in frames[1:]:
            tracker.update(frame)
        best = max(best, (len(frames) - 1) / (time.perf_counter() - start))
    return len(frames) - 1, best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path, help="folder of sequence folders")
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    if not args.root.is_dir():
        parser.error(f"{args.root}: not a folder")
    cv2.setNumThreads(1)
    sequences = sorted(p for p in args.root.iterdir() if (p / "img").is_dir())
    if not sequences:
        parser.error(f"{args.root}: no sequence folders (with img/) in it")
    print(f"host: {host()}")
    print(f"OpenCV {cv2.__version__} CSRT, one thread, fastest of {args.rounds} runs")
    print(f"{'sequence':12} {'updates':>8} {'fps':>8}")
    fps = []
    for sequence in sequences:
        updates, best = fastest_fps(sequence, args.rounds)
        fps.append(best)
        print(f"{sequence.name:12} {updates:8} {best:8.1f}", flush=True)
    print(f"median {statistics.median(fps):.1f} fps over {len(fps)} sequences")


if __name__ == "__main__":
    main()
