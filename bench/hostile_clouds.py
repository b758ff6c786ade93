"""Sends hostile scans through `decompose` and prints, for each, the outcome, the time and the peak memory.

    python bench/hostile_clouds.py [--run checkpoints/default] [--out /tmp/hostile] [--limit 20]

Each case must end in a decomposition or in a message with "error", with no panic and no signal, within --limit
seconds. Exits 1 when one does not. Build first: `cargo build --release --bin decompose`.
"""

import argparse
import os
import random
import re
import struct
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DECOMPOSE = os.path.join(ROOT, "target", "release", "decompose")


def ply(points, labels, label_type="int", count=None):
    """A binary little-endian PLY of float x/y/z and one integer label per vertex."""
    code = {"int": "<i", "uint": "<I", "int64": "<q"}[label_type]
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(points) if count is None else count}\n"
        "property float x\nproperty float y\nproperty float z\n"
        f"property {'int' if label_type == 'int64' else label_type} label\nend_header\n"
    )
    if label_type == "int64":
        header = header.replace("property int label", "property int64 label")
    body = bytearray()
    for (x, y, z), label in zip(points, labels):
        body += struct.pack("<fff", x, y, z) + struct.pack(code, label)
    return header.encode() + bytes(body)


def blob_cloud(parts, per_part, rng):
    points, labels = [], []
    for k in range(parts):
        cx, cy, cz = (k % 10) * 0.3, (k // 10 % 10) * 0.3, (k // 100) * 0.3
        for _ in range(per_part):
            points.append((cx + rng.gauss(0, 0.05), cy + rng.gauss(0, 0.05), cz + rng.gauss(0, 0.05)))
            labels.append(k)
    return points, labels


def cases(rng):
    base_points, base_labels = blob_cloud(4, 500, rng)
    nan_points = list(base_points)
    nan_points[7] = (float("nan"), 0.0, 0.0)
    inf_points = list(base_points)
    inf_points[9] = (0.0, float("inf"), 0.0)
    yield "NaN coordinates", ply(nan_points, base_labels)
    yield "infinite coordinates", ply(inf_points, base_labels)
    yield "every point identical", ply([(0.5, 0.5, 0.5)] * 2000, [i % 4 for i in range(2000)])
    yield "one part", ply(base_points, [3] * len(base_points))
    yield "one point per part", ply([p for p in base_points[:40]], list(range(40)))
    points, labels = blob_cloud(4, 250_000, rng)
    yield "a million points", ply(points, labels)
    points, labels = blob_cloud(300, 40, rng)
    yield "300 parts", ply(points, labels)
    yield "labels 0, 2^31 and 2^32-1", ply(base_points, [[0, 2**31, 2**32 - 1, 7][l] for l in base_labels], "uint")
    yield "negative labels", ply(base_points, [-5 - 1000 * l for l in base_labels])
    yield "vertex count 10^9, short body", ply(base_points[:100], base_labels[:100], count=10**9)
    yield "empty file", b""
    yield "random bytes", bytes(rng.getrandbits(8) for _ in range(65536))


def message(text):
    """The innermost cause of an `Error: ...` report (anyhow's chain), without the backtrace."""
    lines = text.splitlines()
    if "Caused by:" in lines:
        after = lines[lines.index("Caused by:") + 1:]
        if "Stack backtrace:" in after:
            after = after[:after.index("Stack backtrace:")]
        causes = [re.sub(r"^\d+: ", "", l.strip()) for l in after if l.strip()]
        if causes:
            return causes[-1]
    line = next((l for l in lines if "rror" in l), lines[0] if lines else "")
    return line.split("rror:", 1)[-1].strip()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", default=os.path.join(ROOT, "checkpoints", "default"))
    parser.add_argument("--out", default="/tmp/hostile")
    parser.add_argument("--limit", type=float, default=20.0)
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rng = random.Random(0)
    rows, failed = [], False
    for i, (name, data) in enumerate(cases(rng)):
        path = os.path.join(args.out, f"case{i}.ply")
        with open(path, "wb") as f:
            f.write(data)
        rss = os.path.join(args.out, f"case{i}.rss")
        start = time.time()
        try:
            proc = subprocess.run(
                ["/usr/bin/time", "-q", "-f", "%M", "-o", rss, DECOMPOSE, path, "--run", args.run, "--json", os.path.join(args.out, f"case{i}.json")],
                capture_output=True, text=True, timeout=args.limit,
            )
            seconds = time.time() - start
            text = proc.stdout + proc.stderr
            # GNU time reports a child killed by a signal as "Command terminated by signal N", exit 128 + N.
            if proc.returncode == 0:
                outcome = "decomposed"
            elif proc.returncode < 0 or "terminated by signal" in text:
                outcome, failed = f"signal ({text.strip().splitlines()[-1][:60]})", True
            elif "panicked" in text or "error" not in text.lower():
                outcome, failed = "no clear error: " + text.strip().splitlines()[-1][:80], True
            else:
                outcome = "error: " + message(text)[:110]
        except subprocess.TimeoutExpired:
            seconds, outcome, failed = args.limit, "timed out", True
        try:
            peak = f"{int(open(rss).read().split()[-1]) / 1024:.0f} MiB"
        except (OSError, ValueError, IndexError):
            peak = "?"
        rows.append((name, outcome, seconds, peak))
        print(f"{name}: {outcome} ({seconds:.2f} s)", file=sys.stderr, flush=True)
    print("| input | outcome | time (s) | peak memory |\n|---|---|---|---|")
    for name, outcome, seconds, peak in rows:
        print(f"| {name} | {outcome.replace('|', '/')} | {seconds:.2f} | {peak} |")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
