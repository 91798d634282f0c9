#!/usr/bin/env bash
# The GPU check (issue: "On a real GPU"), for a lent machine: the test suite on
# the machine's own Vulkan driver, then `voxray bench` at 1024² on the largest
# volume in ../shared/data. Writes everything under $OUT (default /tmp/gpu-out).
# Budget: < 10 minutes, most of it the first build (glslang from source).
#   OUT=/some/dir benches/gpu.sh
set -uo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-/tmp/gpu-out}
mkdir -p "$OUT"
(nvidia-smi || true) > "$OUT/nvidia-smi.txt" 2>&1
cargo build --release -q 2> "$OUT/build.txt" || { tail -20 "$OUT/build.txt"; exit 1; }
V=./target/release/voxray
$V devices > "$OUT/devices.txt" 2>&1
cat "$OUT/devices.txt"
# The tests pin lavapipe where it is installed (make test); here they run on
# whatever the loader finds first, the GPU: differences are the point.
timeout 240 cargo test --release -q > "$OUT/tests.txt" 2>&1
echo "tests: rc=$? ($(grep -c 'test result: ok' "$OUT/tests.txt") binaries ok)"
# Largest volume by voxel count.
best="" best_voxels=0
for f in ../shared/data/*/*.nrrd ../shared/data/*/*.nii* ../shared/data/*/*.json ../shared/data/*/series; do
    [ -e "$f" ] || continue
    v=$($V info "$f" 2>/dev/null | sed -n 's/.*"voxels": \([0-9]*\).*/\1/p')
    if [ -n "$v" ] && [ "$v" -gt "$best_voxels" ]; then best=$f best_voxels=$v; fi
done
echo "largest volume: $best ($best_voxels voxels)"
for shade in off on; do
    timeout 120 $V bench "$best" --tf ct-bone --size 1024x1024 --steps 0.25,0.5,1 --repeat 5 \
        --shading $shade --json "$OUT/bench_shading_$shade.json" 2>&1 | tee "$OUT/bench_shading_$shade.txt"
done
