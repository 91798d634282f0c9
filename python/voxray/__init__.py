"""voxray: headless direct volume rendering in Vulkan compute.

numpy in, images out::

    import voxray
    volume = voxray.load("ct.nrrd")                 # or voxray.Volume(array, spacing=...)
    renderer = voxray.Renderer(volume)              # uploads once
    image = renderer.render(tf="ct-bone", azimuth=30, size=(512, 512))
    # image: (512, 512, 4) float32, premultiplied linear RGBA, row 0 the top

Keywords are ``voxray render``'s options with ``_`` for ``-``
(``early_exit=0.99`` is ``--early-exit 0.99``); they are checked, defaulted
and resolved by the same code, so the Python image equals the CLI's.

Axes: ``Volume(array)`` reads ``array[z, y, x]`` (C order, x fastest: the
order of a raw file and of SimpleITK's ``GetArrayFromImage``); pass
``axes="xyz"`` for ``array[x, y, z]`` (nibabel's ``get_fdata()``), and an
``affine`` (nibabel's, RAS) or ``directions`` (LPS, a row per index axis:
SimpleITK's ``np.reshape(img.GetDirection(), (3, 3)).T``) to turn the grid to
LPS as the file readers do. :func:`from_nibabel` and :func:`from_sitk` do both.
"""

from ._voxray import Renderer, Volume, devices, load, phantom, presets

__all__ = [
    "Renderer",
    "Volume",
    "devices",
    "from_nibabel",
    "from_sitk",
    "load",
    "orbit",
    "phantom",
    "presets",
    "stats",
]


def from_nibabel(image):
    """A :class:`Volume` of a nibabel image, turned by its affine as the
    NIfTI reader turns the file (sform when set, else qform). A file with
    neither (or an Analyze .hdr) gets nibabel's fallback affine here, which
    flips x, where ``voxray.load`` keeps the grid as stored."""
    import numpy as np

    proxy = image.dataobj
    slope, inter = getattr(proxy, "slope", 1.0), getattr(proxy, "inter", 0.0)
    scaled = slope not in (None, 1.0) or inter not in (None, 0.0)
    data = image.get_fdata(dtype=np.float32) if scaled else np.asanyarray(proxy)
    return Volume(data, affine=image.affine, axes="xyz")


def from_sitk(image):
    """A :class:`Volume` of a SimpleITK image (its direction is LPS)."""
    import numpy as np
    import SimpleITK as sitk  # noqa: N813

    data = sitk.GetArrayViewFromImage(image)
    d = np.asarray(image.GetDirection(), dtype=float).reshape(3, 3)
    return Volume(data, spacing=image.GetSpacing(), origin=image.GetOrigin(), directions=d.T)


def orbit(n, start=30.0, **camera):
    """``n`` cameras around the vertical axis, ``360/n`` degrees apart from
    azimuth ``start`` (``voxray render --orbit N`` from its default
    ``--azimuth 30``), for :meth:`Renderer.render_many`. The elevation and
    the rest are the call's unless given here (``elevation=10``, ...)."""
    if int(n) != n or n < 1:
        raise ValueError(f"an orbit has at least one frame, not {n}")
    return [dict(camera, azimuth=start + 360.0 * i / n) for i in range(int(n))]


def stats(renderer):
    """The last call's frame statistics, one dict each: ``--stats``' fields
    of a frame, ``resolved`` (every parameter after defaults, this frame's
    camera) and ``chose`` (the defaults voxray chose, as the CLI says them)."""
    import json

    return [json.loads(s) for s in renderer.last_stats()]
