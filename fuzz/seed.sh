#!/usr/bin/env bash
# Seeds each target's corpus under fuzz/corpus/ from the real objects in ../shared/partnet-mobility and from the
# synthetic generator. The corpora are never committed: the real objects are for research use only.
set -euo pipefail
cd "$(dirname "$0")/.."
shared=../shared/partnet-mobility
corpus=fuzz/corpus
mkdir -p "$corpus"/{urdf,semantics,obj,run_config,checkpoint,scan}
cargo build --release --bin dataset --bin train

# Synthetic objects: a few of each category, from the data the default run generates.
synthetic=$(mktemp -d)
trap 'rm -rf "$synthetic"' EXIT
data=datasets/synthetic
[ -d "$data" ] || ./target/release/train --stage data
n=0
for dir in "$data"/*/; do
  n=$((n + 1)); [ $((n % 97)) -eq 1 ] || continue
  id=$(basename "$dir")
  cp "$dir/mobility.urdf" "$corpus/urdf/syn-$id.urdf"
  cp "$dir/semantics.txt" "$corpus/semantics/syn-$id.txt"
  cp "$(ls "$dir"/textured_objs/*.obj | head -1)" "$corpus/obj/syn-$id.obj"
  ./target/release/dataset scan "$dir" "$corpus/scan/syn-$id.ply" --points 400 --seed "$n" >/dev/null
done

# Real objects: every URDF and semantics file, and the smallest mesh of each object.
if [ -d "$shared" ]; then
  for dir in "$shared"/*/; do
    id=$(basename "$dir")
    [ -f "$dir/mobility.urdf" ] || continue
    cp "$dir/mobility.urdf" "$corpus/urdf/pm-$id.urdf"
    [ -f "$dir/semantics.txt" ] && cp "$dir/semantics.txt" "$corpus/semantics/pm-$id.txt"
    obj=$(ls -S "$dir"/textured_objs/*.obj 2>/dev/null | tail -1 || true)
    [ -n "$obj" ] && cp "$obj" "$corpus/obj/pm-$id.obj"
  done
  i=0
  for dir in "$shared"/*/; do
    i=$((i + 1)); [ $((i % 25)) -eq 1 ] || continue
    ./target/release/dataset scan "$dir" "$corpus/scan/pm-$(basename "$dir").ply" --points 400 --seed "$i" >/dev/null || true
  done
fi

# Text scans beside the PLY ones: the first rows of a scan as `x y z label`.
printf '0 0 0 3\n1 0 0 3\n0 1 0 13\n0 0 1 13\n' > "$corpus/scan/lines.txt"
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty int label\nend_header\n0 0 0 1\n1 0 0 1\n0 1 0 2\n' > "$corpus/scan/ascii.ply"

cp configs/*.json "$corpus/run_config/"

# Checkpoint inputs: a selector byte (low bits: 0 config, 1 tokenizer, 2 GNN, 3 names; high bit: replace rather
# than patch) and a body. Patches of the run the target builds itself, a few real configs, and empty files.
for k in 0 1 2 3; do
  printf "\\x0$k" > "$corpus/checkpoint/as-is-$k"
  printf "\\x0$k\\x10\\x00\\x00\\x00\\xff" > "$corpus/checkpoint/one-byte-$k"
  printf "\\x0$k\\x40\\x00\\x00\\x00" > "$corpus/checkpoint/cut-$k"
  printf "\\x8$k" > "$corpus/checkpoint/empty-$k"
done
for c in configs/*.json; do
  { printf '\x80'; cat "$c"; } > "$corpus/checkpoint/config-$(basename "$c")"
done
for t in urdf semantics obj run_config checkpoint scan; do
  echo "$t: $(ls "$corpus/$t" | wc -l) seeds"
done
