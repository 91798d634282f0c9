"""Type stubs of voxray's native core (see the package docstring)."""

import os
from typing import Any, Sequence, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, os.PathLike[str]]
_Points = Sequence[tuple[float, tuple[float, float, float, float]]]

class Volume:
    """A scalar grid, x fastest, in LPS when its source gives a frame."""

    def __init__(
        self,
        array: npt.ArrayLike,
        spacing: Sequence[float] | None = None,
        origin: Sequence[float] | None = None,
        directions: npt.ArrayLike | None = None,
        affine: npt.ArrayLike | None = None,
        axes: str = "zyx",
    ) -> None:
        """``array[z, y, x]`` (or ``[x, y, z]`` with ``axes="xyz"``) of uint8,
        int8, uint16, int16, uint32, int32, float32 or float64; ``spacing``
        and ``origin`` along x, y, z; ``directions`` a row per index axis
        i, j, k, in LPS (SimpleITK's direction reshaped to 3x3, transposed), or a 4x4 RAS ``affine`` (nibabel's) instead of all three.
        Raises ValueError on NaN/Inf, a non-3D array or a bad geometry."""
    @property
    def dims(self) -> tuple[int, int, int]: ...
    @property
    def spacing(self) -> tuple[float, float, float]: ...
    @property
    def origin(self) -> tuple[float, float, float]: ...
    @property
    def dtype(self) -> str: ...
    @property
    def orientation(self) -> str | None: ...
    @property
    def value_range(self) -> tuple[float, float]: ...
    @property
    def warnings(self) -> list[str]: ...
    def to_numpy(self) -> npt.NDArray[np.float32]:
        """The voxels as rendered, ``[z, y, x]`` float32."""

class Renderer:
    """A volume uploaded once; frames rendered from it (one at a time).
    With ``device_memory`` (bytes, or a size such as ``"256MiB"``, as
    ``--device-memory``), or when the device cannot hold the volume, each
    frame renders it in pieces that fit, the image of the whole volume."""

    def __init__(
        self,
        volume: Volume,
        device: int | str | None = None,
        format: str | None = None,
        validate: bool = False,
        device_memory: int | str | None = None,
    ) -> None: ...
    def render(self, **options: Any) -> npt.NDArray[np.float32]:
        """An ``(H, W, 4)`` float32 frame: premultiplied linear RGBA (opaque
        over ``background`` when given). ``tf`` may be a preset name, a TF
        file or a list of ``(value, (r, g, b, a))``. ``tolerance=E`` picks
        the cheapest step, classification and early exit whose RMSE,
        estimated on a sparse subset of this frame's rays, is at most E
        (``last_stats()`` reports the estimate and the choice)."""
    def render_many(self, cameras: Sequence[dict[str, Any]], **options: Any) -> npt.NDArray[np.float32]:
        """An ``(N, H, W, 4)`` stack, a frame per camera dict."""
    def reference(self, **options: Any) -> npt.NDArray[np.float64]:
        """The f64 CPU reference of ``render(**options)`` on the same texels
        (slow; post-classified 1D TFs along rays, no shadows: the head
        preset's default is pre-integration, so pass ``classification="post"``)."""
    def last_stats(self) -> list[str]:
        """The last call's frame statistics, one JSON object per frame."""
    @property
    def device(self) -> str: ...
    @property
    def format(self) -> str: ...
    @property
    def volume(self) -> Volume: ...

def load(path: _Path, **options: Any) -> Volume:
    """Reads a volume file; keywords are the read options (``dims``,
    ``dtype``, ``spacing``, ``header_bytes``, ``big_endian``, ``components``,
    ``component``, ``nan``, ``series``, ``confine_data``, ``downsample``)."""

def phantom(name: str = "head", size: int | None = None) -> Volume: ...
def presets() -> list[tuple[str, str]]: ...
def devices() -> list[dict[str, Any]]: ...
