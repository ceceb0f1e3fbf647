"""OpenCV's CSRT tracker timed as `ibri bench` times the presets.

The speed targets are stated against CSRT measured on the same host: one
thread, frames decoded first, only the update calls timed, each sequence's
fastest of --rounds runs, the median over the sequences. Needs
opencv-contrib-python-headless; pin the process to one core with taskset.

    taskset -c 1 python3 service/tracker/benches/csrt.py $IBRI_DATA/sequences

The host's speed drifts by up to 2x within hours, so a ratio is only
meaningful when both sides run together: with --ibri, each sequence is
timed by CSRT and then by `ibri bench` for every --preset in turn, and
the table gives each preset's frames per second over CSRT's. The targets
are a preset's median over the sequences against CSRT's figure on one of
them (--anchor: 300 fps fused, 600 each expert, where CSRT tracks S0601 at
62), so the last lines give that ratio too.

    taskset -c 1 python3 service/tracker/benches/csrt.py $IBRI_DATA/sequences \
        --ibri target/release/ibri --preset ibri-fused --preset ibri-reference
"""

import argparse
import json
import os
import statistics
import subprocess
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


def ibri_fps(ibri: Path, sequence: Path, preset: str, rounds: int) -> float:
    """`ibri bench`'s figure for one sequence (on the last core this process may use)."""
    command = [str(ibri), "bench", str(sequence), "--preset", preset, "--json"]
    command += ["--rounds", str(rounds)]
    run = subprocess.run(command, capture_output=True, text=True)
    if run.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed: {run.stderr.strip()}")
    return json.loads(run.stdout)["sequences"][sequence.name]["fps"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path, help="folder of sequence folders")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--ibri", type=Path, help="the ibri binary to time beside CSRT")
    parser.add_argument(
        "--preset", action="append", default=[], help="a preset for --ibri (repeatable)"
    )
    parser.add_argument(
        "--anchor",
        default="S0601",
        help="the sequence whose CSRT figure the medians are set against",
    )
    args = parser.parse_args()
    if not args.root.is_dir():
        parser.error(f"{args.root}: not a folder")
    if args.ibri and not args.preset:
        parser.error("--ibri needs at least one --preset")
    if args.preset and not args.ibri:
        parser.error("--preset needs --ibri")
    cv2.setNumThreads(1)
    sequences = sorted(p for p in args.root.iterdir() if (p / "img").is_dir())
    if not sequences:
        parser.error(f"{args.root}: no sequence folders (with img/) in it")
    print(f"host: {host()}")
    print(f"OpenCV {cv2.__version__} CSRT, one thread, fastest of {args.rounds} runs")
    heading = "".join(f" {p:>15} {'x CSRT':>7}" for p in args.preset)
    print(f"{'sequence':12} {'updates':>8} {'fps':>8}{heading}")
    fps, ours, anchor = [], {p: [] for p in args.preset}, None
    for sequence in sequences:
        updates, best = fastest_fps(sequence, args.rounds)
        fps.append(best)
        if sequence.name == args.anchor:
            anchor = best
        line = f"{sequence.name:12} {updates:8} {best:8.1f}"
        for preset in args.preset:
            theirs = ibri_fps(args.ibri, sequence, preset, args.rounds)
            ours[preset].append(theirs)
            line += f" {theirs:15.1f} {theirs / best:7.2f}"
        print(line, flush=True)
    print(f"median {statistics.median(fps):.1f} fps over {len(fps)} sequences")
    for preset, figures in ours.items():
        median = statistics.median(figures)
        ratio = statistics.median(f / c for f, c in zip(figures, fps))
        line = f"{preset}: median {median:.1f} fps, median ratio to CSRT {ratio:.2f}"
        if anchor:
            line += f", {median / anchor:.2f} x CSRT on {args.anchor}"
            line += f" ({median / anchor * 62:.0f} fps where CSRT tracks it at 62)"
        print(line)


if __name__ == "__main__":
    main()
