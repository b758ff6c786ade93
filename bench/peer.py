"""What the two PyTorch peers share: the timing loop, the command line and the report, as the Rust bench has them."""

import argparse
import json
import time

import torch


def timed(repeats, f):
    """Mean seconds of `f` over repeats = (warm-up, timed) runs."""
    warmup, runs = repeats
    for _ in range(warmup):
        f()
    start = time.perf_counter()
    for _ in range(runs):
        f()
    return (time.perf_counter() - start) / runs


def parser(doc):
    """--threads, --quick and --json; a script adds its own options."""
    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("--threads", type=int, default=2, help="torch intra-op threads (the Rust side uses every core)")
    p.add_argument("--quick", action="store_true", help="one repetition each: checks the script only")
    p.add_argument("--json", help="write the results here")
    return p


def start(args, full):
    """Applies --threads; returns the (warm-up, timed) repetitions: `full`, or (0, 1) with --quick."""
    torch.set_num_threads(args.threads)
    return (0, 1) if args.quick else full


def report(args, results):
    """Prints one Markdown row per case and writes --json, each result tagged with the torch build and threads."""
    for r in results:
        r["device"] = f"pytorch-cpu ({args.threads} threads, torch {torch.__version__})"
        print(f"| {r['case']} | {r['shape']} | {r['value']:.1f} {r['unit']} |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)
