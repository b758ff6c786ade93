"""Kills `train` with SIGKILL at seeded random moments, resumes it each time, and checks that the final
metrics.json equals, byte for byte, that of a run never interrupted.

    python bench/kill_resume.py [--config FILE] [--kills 3] [--seed 0] [--out /tmp/kill-resume] [--within 300]
                                [--reuse-whole]

Both runs get their own run folder and their own data root under --out, so the killed run also generates its data
while it is being killed. Each kill moment is drawn uniformly in (2, --within) seconds after that start; the table
names the stage the run was in (the last stage line it printed) and whether the result came out identical.
--reuse-whole keeps an uninterrupted run already under --out and starts the killed one afresh.
Build first: `cargo build --release --bin train`.
"""

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
TRAIN = os.path.join(ROOT, "target", "release", "train")

# The line that opens each stage, as `train` prints it.
STAGES = [
    ("generating", "data"),
    ("tokenizer: ", "tokenizer"),
    ("tokenizer  cd_l1", "part embeddings"),
    ("part embeddings  ", "GNN"),
    ("| lang acc", "test metrics"),
]


def config_for(base, out, name):
    config = json.loads(json.dumps(base))
    config["run_dir"] = os.path.join(out, name, "run")
    for data in ("tokenizer_data", "parts_data"):
        config[data]["root"] = os.path.join(out, name, "data")
    path = os.path.join(out, f"{name}.json")
    with open(path, "w") as f:
        json.dump(config, f)
    return config, path


def run(path, resume, kill_after=None):
    """Runs train; with kill_after, SIGKILLs it after that many seconds. Returns (finished, stage at the end)."""
    cmd = [TRAIN, "--config", path] + (["--resume"] if resume else [])
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
    stage = ["start"]
    epoch = [""]

    def read():
        for line in proc.stdout:
            for marker, name in STAGES:
                if marker in line:
                    stage[0] = name
            if line.startswith("epoch "):
                epoch[0] = line.split(":")[0]

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        proc.wait(timeout=kill_after)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    reader.join(timeout=5)
    where = stage[0] + (f" ({epoch[0]})" if stage[0] in ("tokenizer", "GNN") and epoch[0] else "")
    return proc.returncode == 0, where


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", help="a run config (default: the embedded configs/default.json)")
    parser.add_argument("--kills", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--within", type=float, default=300.0)
    parser.add_argument("--out", default="/tmp/kill-resume")
    parser.add_argument("--reuse-whole", action="store_true")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    if args.config:
        base = json.load(open(args.config))
    else:
        base = json.loads(subprocess.run([TRAIN, "--print-config"], capture_output=True, text=True, check=True).stdout)
    whole, whole_path = config_for(base, args.out, "whole")
    killed, killed_path = config_for(base, args.out, "killed")

    if args.reuse_whole and os.path.exists(os.path.join(whole["run_dir"], "metrics.json")):
        print("uninterrupted run: reused", flush=True)
    else:
        start = time.time()
        done, _ = run(whole_path, resume=False)
        if not done:
            sys.exit("the uninterrupted run failed")
        print(f"uninterrupted run: {time.time() - start:.0f} s", flush=True)
    shutil.rmtree(os.path.join(args.out, "killed"), ignore_errors=True)

    rng = random.Random(args.seed)
    rows = []
    start = time.time()
    for k in range(args.kills):
        moment = rng.uniform(2.0, args.within)
        done, where = run(killed_path, resume=k > 0, kill_after=moment)
        rows.append((k + 1, moment, where, done))
        print(f"kill {k + 1}: after {moment:.1f} s, in {where}{' (had already finished)' if done else ''}",
              flush=True)
    done, _ = run(killed_path, resume=True)
    if not done:
        sys.exit("the last resume failed")
    print(f"killed run, all attempts: {time.time() - start:.0f} s")

    def read(config):
        with open(os.path.join(config["run_dir"], "metrics.json"), "rb") as f:
            return f.read()

    same = read(whole) == read(killed)
    print("\n| kill | moment (s) | stage | metrics.json identical |\n|---|---|---|---|")
    for k, moment, where, finished in rows:
        print(f"| {k} | {moment:.1f} | {where}{' (finished first)' if finished else ''} | {'yes' if same else 'no'} |")
    print()
    print(read(killed).decode())
    sys.exit(0 if same else 1)


if __name__ == "__main__":
    main()
