"""The README's picture: six views of the chest CT from one Renderer,
side by side (docs/python_orbit.png).

    target/python-venv/bin/python python/examples/orbit_strip.py docs/python_orbit.png
"""

import sys
from pathlib import Path

import numpy as np
from PIL import Image

import voxray

REPO = Path(__file__).resolve().parents[2]
CT = REPO.parent / "shared/data/ct_lung1_pyradiomics/lung1_image.nrrd"

renderer = voxray.Renderer(voxray.load(CT))
# Bone (CT-Bone, the default for a CT) around the patient, then two DRRs.
views = renderer.render_many(voxray.orbit(4, start=0, elevation=10), size=(160, 160), zoom=1.2)
drrs = renderer.render_many(
    [dict(view="anterior"), dict(view="left")], mode="average", size=(160, 160), zoom=1.2
)
frames = list(views) + list(drrs)
strip = np.concatenate([np.clip(f[..., :3], 0, 1) for f in frames], axis=1)
Image.fromarray((strip * 255).round().astype(np.uint8)).save(sys.argv[1] if len(sys.argv) > 1 else "python_orbit.png")
