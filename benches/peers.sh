#!/usr/bin/env bash
# Side-by-side with VTK on this machine (../shared/peers): the chest CT, same
# camera, image size, step and transfer function for every renderer.
# Needs the peers' venv (see ../shared/peers/README.md) at $PEERS/venv.
#   PEERS=/tmp/peers benches/peers.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PEERS=${PEERS:?set PEERS to the peers scratch folder}
PY=$PEERS/venv/bin/python
export VK_DRIVER_FILES=${VK_DRIVER_FILES:-/usr/share/vulkan/icd.d/lvp_icd.x86_64.json}
RAW=$PEERS/lung_u16.raw
# The peers read uint16 raw: HU + 1024 (0 … 4095), x fastest.
python3 - "$RAW" <<'PY'
import array, gzip, sys
b = open("../shared/data/ct_lung1_pyradiomics/lung1_image.nrrd", "rb").read()
a = array.array("h"); a.frombytes(gzip.decompress(b[b.index(b"\n\n") + 2:]))
open(sys.argv[1], "wb").write(array.array("H", [v + 1024 for v in a]).tobytes())
PY
# The peers' TF: s = v/4095, opacity 0 below 0.3, ramp to 0.1 at 0.6, grey = s.
cat > $PEERS/lung_tf.json <<'JSON'
{"points": [{"value": 0, "rgba": [0, 0, 0, 0]}, {"value": 1228.5, "rgba": [0.3, 0.3, 0.3, 0]},
            {"value": 2457, "rgba": [0.6, 0.6, 0.6, 0.1]}, {"value": 4095, "rgba": [1, 1, 1, 0.1]}]}
JSON
VIEW="--zoom 1.3 --azimuth 30 --elevation 20 --fov 30"
PEER="--volume $RAW --dims 512,512,48 --dtype uint16 --spacing 0.5703125,0.5703125,5 --range 0,4095
      --width 512 --height 512 --mode composite --sample-distance 0.5 --projection perspective
      $VIEW --tf-lo 0.3 --tf-hi 0.6 --tf-max-opacity 0.1 --cmap gray --repeats 5"
cargo build --release -q
for shade in "" "--shade"; do
  for peer in vtk-fixedpoint vtk-gpu; do
    $PY ../shared/peers/render_peer.py --peer $peer $PEER $shade --out $PEERS/$peer$shade.png 2>/dev/null |
      python3 -c "import json,sys; d=json.load(sys.stdin); print('$peer ${shade:-(unshaded)}: frame', d['frame_s'], 's, min', d['frame_min_s'])"
  done
  on=$([ -n "$shade" ] && echo on || echo off)
  ./target/release/voxray bench $RAW --dims 512,512,48 --dtype u16 --spacing 0.5703125,0.5703125,5 \
      --tf $PEERS/lung_tf.json $VIEW --size 512x512 --steps 0.5 --repeat 5 --shading $on
done
