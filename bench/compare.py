"""Runs the Rust bench and the PyTorch peers (PyG MPNN, plain-torch dVAE) back to back on this machine and prints ours / peer.

    python bench/compare.py [--threads 2] [--quick]

For a throughput (graphs/s) the ratio is ours / peer, above 1 when ours is faster; for a latency (ms/object) it
is peer / ours, so that above 1 means faster too. Cases the peer does not run are left out.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    quick = ["--quick"] if args.quick else []
    with tempfile.TemporaryDirectory() as tmp:
        ours_path, peer_path = os.path.join(tmp, "ours.json"), os.path.join(tmp, "peer.json")
        subprocess.run(
            ["cargo", "run", "--release", "--bin", "bench", "--", "--threads", str(args.threads), "--json", ours_path,
             *quick],
            cwd=ROOT,
            check=True,
        )
        dvae_path = os.path.join(tmp, "dvae.json")
        # The PyG peer runs the Rust bench's mpnn_train scaling rows too (artigraph::bench::TRAIN_SCALING_PARTS).
        scaling = ["--parts", "16", "--parts", "64"]
        for script, path, extra in [("pyg_reference.py", peer_path, scaling), ("dvae_reference.py", dvae_path, [])]:
            subprocess.run(
                [sys.executable, os.path.join(HERE, script), "--threads", str(args.threads), "--json", path, *quick,
                 *extra],
                check=True,
            )
        ours = json.load(open(ours_path))
        peer = {r["case"]: r for path in (peer_path, dvae_path) for r in json.load(open(path))}
    print(f"\n| case | device | ours ({args.threads} threads) | peer ({args.threads} threads) | speed-up |")
    print("|---|---|---|---|---|")
    for r in ours:
        p = peer.get(r["case"])
        if p is None:
            continue
        faster = r["value"] / p["value"] if r["unit"].endswith("/s") else p["value"] / r["value"]
        print(f"| {r['case']} | {r['device']} | {r['value']:.1f} {r['unit']} | {p['value']:.1f} {p['unit']} "
              f"| {faster:.2f}x |")


if __name__ == "__main__":
    main()
