"""The Python package against truths: numpy's reductions, the f64
reference, the CLI's image of the same file, and its own single frames."""

import json
import subprocess

import numpy as np
import pytest

import voxray

RNG = np.random.default_rng(7)
# A random field [z, y, x] with unequal sides, so a swapped axis shows.
FIELD = RNG.random((12, 10, 14), dtype=np.float32)


@pytest.fixture(scope="module")
def field():
    return voxray.Renderer(voxray.Volume(FIELD))


def axis_view(renderer, integration, **options):
    """`view="z"` through the whole box, one pixel per column. Sampled at
    δ = 1, the samples sit on the voxel centres (tests/exact.rs derives
    this); integrated exactly, the column's field is piecewise linear
    between the centres and constant in the half-voxel borders, so its max
    is the largest voxel and its integral Σ vᵢ·1: the mean is numpy's too.
    Over voxel boxes (`voxels`) the ray spends exactly 1 in each box."""
    lo, hi = renderer.volume.value_range
    nz, ny, nx = FIELD.shape
    how = dict(step=1) if integration == "sampled" else dict(integration=integration)
    return renderer.render(view="z", size=(nx, ny), tf="gray", window=(lo, hi), **how, **options), lo, hi


@pytest.mark.parametrize("integration", ["sampled", "exact", "voxels"])
def test_mip_along_z_is_the_column_maximum(field, integration):
    image, lo, hi = axis_view(field, integration, mode="mip")
    # Row 0 is the top of the image: +y.
    expected = (FIELD.max(axis=0)[::-1] - lo) / (hi - lo)
    assert np.abs(image[..., 0] - expected).max() < 1e-5
    assert np.all(image[..., 3] == 1.0)


@pytest.mark.parametrize("integration", ["sampled", "exact", "voxels"])
def test_average_along_z_is_the_column_mean(field, integration):
    image, lo, hi = axis_view(field, integration, mode="average")
    expected = (FIELD.astype(np.float64).mean(axis=0)[::-1] - lo) / (hi - lo)
    assert np.abs(image[..., 0] - expected).max() < 1e-5


@pytest.mark.parametrize("mode", ["composite", "mip", "average", "iso", "exact-mip", "exact-average"])
def test_agrees_with_the_f64_reference(mode):
    """The f64 CPU marcher on the same texels, rays and table: what is left
    is f32 arithmetic and the driver's filtering, within 1e-3 as in
    tests/reference.rs, on the same smooth phantom (a random field is not
    fair: a grazing ray's last sample, in or out by f32 rounding, moves a
    pixel by a voxel's jump). Early exit is a threshold f32 and f64 may
    cross a sample apart, so every sample counts here."""
    renderer = voxray.Renderer(voxray.phantom("blob", 24))
    exact = mode.startswith("exact-")
    mode = mode.removeprefix("exact-")
    options = dict(mode=mode, size=(48, 40), azimuth=30, elevation=20, zoom=1.3)
    if exact:
        # Cell by cell in closed form against the f64 closed forms: f32
        # rounding only (tests/integration.rs bounds it by 1e-5 off the
        # silhouette; the blob is near zero at its box's faces).
        options.update(integration="exact")
    if mode == "composite":
        options.update(tf="gray", shading=True, early_exit=1)
    if mode == "iso":
        options.update(iso=0.5, shading=True)
    image = renderer.render(**options)
    reference = renderer.reference(**options)
    assert image.shape == reference.shape == (40, 48, 4)
    assert np.abs(image - reference).max() < (2e-5 if exact else 1e-3)
    assert image[..., 3].max() > 0.1, "the scene shows something"


@pytest.mark.parametrize(
    "dtype, name",
    [(np.uint8, "u8"), (np.int8, "i8"), (np.int16, "i16"), (np.uint16, "u16"), (np.int32, "i32"), (np.uint32, "u32"), (np.float64, "f64")],
)
def test_every_dtype_gives_the_same_frame(dtype, name):
    values = (FIELD * 100).astype(dtype)
    volume = voxray.Volume(values)
    assert volume.dtype == name
    assert np.array_equal(volume.to_numpy(), values.astype(np.float32))
    frames = [voxray.Renderer(v).render(mode="mip", size=(24, 20)) for v in (volume, voxray.Volume(values.astype(np.float32)))]
    assert np.array_equal(frames[0], frames[1])


def test_directions_turn_a_permuted_grid_to_lps():
    """Index axes i, j, k along LPS z, x, y: the grid is permuted as the
    readers permute a file's, so to_numpy() (LPS [z, y, x]) is the array
    with its axes moved accordingly; an affine does the same in RAS."""
    # array[k, j, i] with i along +z, j along +x, k along +y.
    array = FIELD  # (12, 10, 14): k = 12, j = 10, i = 14
    directions = [[0, 0, 1], [1, 0, 0], [0, 1, 0]]
    volume = voxray.Volume(array, spacing=(1.0, 2.0, 3.0), directions=directions)
    assert volume.dims == (10, 12, 14)  # x = j, y = k, z = i
    assert volume.spacing == (2.0, 3.0, 1.0)
    # LPS [z, y, x] = [i, k, j] of array[k, j, i].
    assert np.array_equal(volume.to_numpy(), array.transpose(2, 0, 1))
    # nibabel's RAS: i toward R (LPS -x), j toward A (LPS -y), k toward S.
    flipped = voxray.Volume(array, affine=np.diag([1.0, 2.0, 3.0, 1.0]))
    assert flipped.orientation == "RAS" and flipped.spacing == (1.0, 2.0, 3.0)
    assert np.array_equal(flipped.to_numpy(), array[:, ::-1, ::-1])
    # Already LPS (i toward L = R's opposite): kept as stored.
    kept = voxray.Volume(array, affine=np.diag([-1.0, -2.0, 3.0, 1.0]))
    assert kept.orientation == "LPS" and np.array_equal(kept.to_numpy(), array)


def test_other_byte_orders_are_read():
    big = (FIELD * 1000).astype(">i2")
    assert np.array_equal(voxray.Volume(big).to_numpy(), big.astype(np.float32))


def test_axes_and_memory_order_give_the_same_grid():
    zyx = voxray.Volume(FIELD).to_numpy()
    xyz = voxray.Volume(np.ascontiguousarray(FIELD.transpose(2, 1, 0)), axes="xyz").to_numpy()
    fortran = voxray.Volume(np.asfortranarray(FIELD)).to_numpy()
    # A strided view (every other x, y reversed) is read, not refused.
    view = FIELD[:, ::-1, ::2]
    strided = voxray.Volume(view).to_numpy()
    assert np.array_equal(zyx, FIELD)
    assert np.array_equal(xyz, FIELD)
    assert np.array_equal(fortran, FIELD)
    assert np.array_equal(strided, view)
    assert voxray.Volume(FIELD).dims == (14, 10, 12)


def test_many_frames_equal_single_frames(field):
    cameras = voxray.orbit(4)
    stack = field.render_many(cameras, mode="composite", size=(32, 24), elevation=15)
    assert stack.shape == (4, 24, 32, 4)
    assert len(voxray.stats(field)) == 4
    assert [s["image"] for s in voxray.stats(field)] == [[32, 24]] * 4
    assert [s["resolved"]["camera"]["azimuth"] for s in voxray.stats(field)] == [30, 120, 210, 300]
    assert all(s["resolved"]["camera"]["elevation"] == 15 for s in voxray.stats(field))
    assert all(isinstance(s["chose"], list) for s in voxray.stats(field))
    fresh = voxray.Renderer(voxray.Volume(FIELD))
    for camera, frame in zip(cameras, stack):
        assert np.array_equal(frame, fresh.render(mode="composite", size=(32, 24), elevation=15, **camera))
    assert not np.array_equal(stack[0], stack[1]), "the cameras differ"


def test_pieces_render_the_whole_volume():
    """`device_memory` cuts the volume into pieces (the CLI's
    `--device-memory`): every mode's frames equal the whole volume's, bit
    for bit. 40 x 30 x 36 R32F and RGBA16F gradients are 518 400 bytes."""
    field = RNG.random((36, 30, 40), dtype=np.float32)
    whole = voxray.Renderer(voxray.Volume(field))
    cut = voxray.Renderer(voxray.Volume(field), device_memory="128KiB")
    options = dict(size=(32, 24), elevation=15, brick=4)
    for mode in ["composite", "mip", "average", "iso"]:
        stack = cut.render_many(voxray.orbit(2), mode=mode, **options)
        assert all(s["pieces"] > 1 for s in voxray.stats(cut)), mode
        assert np.array_equal(stack, whole.render_many(voxray.orbit(2), mode=mode, **options)), mode
    with pytest.raises(ValueError, match="does not take --shadows"):
        cut.render(shadows="ray", **options)
    with pytest.raises(ValueError, match="a size is digits"):
        voxray.Renderer(voxray.Volume(field), device_memory="12XB")
    with pytest.raises(TypeError, match="device_memory"):
        voxray.Renderer(voxray.Volume(field), device_memory=1.5)


def test_a_volume_past_the_device_goes_to_pieces():
    """4100 voxels along x, past lavapipe's maxImageDimension3D (4096): the
    Renderer renders it in pieces on its own (tests/past_the_device.rs),
    as the f64 reference does it whole; a scene pieces cannot take meets
    the device's refusal, not a device_memory the caller never gave."""
    x = np.arange(4100, dtype=np.float32)
    yz = np.exp(-((np.arange(6) - 2.5) ** 2) / 8.0).astype(np.float32)
    rod = (0.5 + 0.5 * np.sin(x / 150.0))[None, None, :] * yz[:, None, None] * yz[None, :, None]
    renderer = voxray.Renderer(voxray.Volume(rod, spacing=(0.005, 1, 1)))
    options = dict(mode="mip", size=(64, 24), azimuth=20, elevation=30, brick=(64, 2, 2))
    image = renderer.render(**options)
    assert voxray.stats(renderer)[0]["pieces"] == 2
    assert (image[..., 3] > 0).sum() > 100, "the rod is seen"
    assert np.abs(image - renderer.reference(**options)).max() < 1e-3
    with pytest.raises(RuntimeError, match="maxImageDimension3D.*does not take --shadows"):
        renderer.render(shadows="ray", **dict(options, mode="composite"))
    for bad in [True, -5, 0]:
        with pytest.raises((TypeError, ValueError), match="device_memory"):
            voxray.Renderer(voxray.Volume(rod), device_memory=bad)


def test_a_camera_replaces_every_camera_keyword_it_names(field):
    """`ortho=False` in a camera undoes the call's `ortho=True` (a false
    switch is no token: it must still drop the call's)."""
    perspective = field.render(mode="mip", size=(20, 20), azimuth=40)
    ortho = field.render(mode="mip", size=(20, 20), azimuth=40, ortho=True)
    stack = field.render_many([{"ortho": False}, {}], mode="mip", size=(20, 20), azimuth=40, ortho=True)
    assert np.array_equal(stack[0], perspective)
    assert np.array_equal(stack[1], ortho)
    assert not np.array_equal(perspective, ortho)


def test_a_cameras_view_replaces_the_calls_angles(field):
    """As `--cameras` does: a camera's view replaces the call's azimuth,
    its azimuth the call's view."""
    coronal = field.render(mode="mip", size=(16, 16), view="coronal")
    turned = field.render(mode="mip", size=(16, 16), azimuth=75)
    stack = field.render_many([{"view": "coronal"}, {}], mode="mip", size=(16, 16), azimuth=75)
    assert np.array_equal(stack[0], coronal) and np.array_equal(stack[1], turned)
    stack = field.render_many([{"azimuth": 75}], mode="mip", size=(16, 16), view="coronal")
    assert np.array_equal(stack[0], turned)
    # A position under the call's angles, a view under its ortho: replaced.
    placed = field.render(mode="mip", size=(16, 16), camera_position=(7.0, -30.0, 6.0))
    stack = field.render_many([{"camera_position": (7.0, -30.0, 6.0)}], mode="mip", size=(16, 16), azimuth=45, elevation=10)
    assert np.array_equal(stack[0], placed)
    stack = field.render_many([{"view": "coronal"}], mode="mip", size=(16, 16), ortho=True)
    assert np.array_equal(stack[0], coronal)
    with pytest.raises(TypeError, match="camera 0: 'mode' is not a camera keyword"):
        field.render_many([{"mode": None}])
    with pytest.raises(ValueError, match="camera 1: .*--zoom"):
        field.render_many([{}, {"zoom": -1}])
    with pytest.raises(TypeError, match="camera 1: unexpected keyword argument 'azimut'"):
        field.render_many([{}, {"azimut": 3}])
    with pytest.raises(ValueError, match="at least one camera"):
        field.render_many([])
    with pytest.raises(ValueError, match="at least one frame"):
        voxray.orbit(0)


def test_keywords_mean_what_their_flags_mean(field):
    # A crop per axis is the flat crop; corners would be another box: refused.
    lo, hi = (2.0, 3.0, 1.0), (12.0, 8.0, 10.0)
    flat = field.render(mode="mip", size=(16, 16), crop=(lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]))
    per_axis = field.render(mode="mip", size=(16, 16), crop=tuple(zip(lo, hi)))
    assert np.array_equal(flat, per_axis)
    assert not np.array_equal(flat, field.render(mode="mip", size=(16, 16)))
    with pytest.raises(ValueError, match="shape"):
        field.render(mode="mip", crop=(lo, hi))
    # Negative numbers, numpy scalars and None (the default).
    assert np.array_equal(
        field.render(mode="mip", size=(16, 16), azimuth=-30, elevation=np.float32(-10)),
        field.render(mode="mip", size=(16, 16), azimuth=330.0, elevation=-10, tf=None),
    )


def test_tf_as_points_equals_the_same_tf_from_a_file(field, tmp_path):
    points = [(0.2, (1.0, 0.5, 0.0, 0.0)), (0.8, (0.0, 0.5, 1.0, 0.6))]
    path = tmp_path / "tf.json"
    path.write_text(
        '{"points": [' + ",".join(f'{{"value": {v}, "rgba": {list(c)}}}' for v, c in points) + "]}"
    )
    by_points = field.render(tf=points, size=(20, 20))
    by_file = field.render(tf=path, size=(20, 20))
    assert np.array_equal(by_points, by_file)
    assert by_points[..., 3].max() > 0.05


def test_background_makes_the_frame_opaque(field):
    plain = field.render(mode="mip", size=(16, 16), azimuth=10)
    grey = field.render(mode="mip", size=(16, 16), azimuth=10, background=(0.5, 0.5, 0.5))
    a = plain[..., 3:]
    assert np.allclose(grey[..., :3], plain[..., :3] + (1 - a) * 0.5, atol=1e-6)
    assert np.all(grey[..., 3] == 1.0)


def test_the_same_file_renders_as_the_cli_renders_it(data, cli, tmp_path):
    """The MNI brain through voxray.load, through nibabel, and through the
    CLI's PNG (8-bit over black): the same image, the same way up."""
    nibabel = pytest.importorskip("nibabel")
    Image = pytest.importorskip("PIL.Image")
    path = data / "mri_mni152_2009a" / "mni_icbm152_t1_tal_nlin_sym_09a_converted.nii.gz"
    options = dict(size=(48, 40), view="anterior", mode="mip")
    loaded = voxray.load(path)
    by_nibabel = voxray.from_nibabel(nibabel.load(path))
    assert by_nibabel.dims == loaded.dims and by_nibabel.orientation == loaded.orientation
    assert np.allclose(by_nibabel.spacing, loaded.spacing) and np.allclose(by_nibabel.origin, loaded.origin, atol=1e-4)
    ours = voxray.Renderer(loaded).render(**options)
    theirs = voxray.Renderer(by_nibabel).render(**options)
    assert np.abs(ours - theirs).max() < 1e-5
    png = tmp_path / "cli.png"
    subprocess.run(
        [cli, "render", path, "-o", png, "--size", "48x40", "--view", "anterior", "--mode", "mip", "-q"],
        check=True,
    )
    cli_rgb = np.asarray(Image.open(png).convert("RGB"), dtype=np.int32)
    py_rgb = np.round(np.clip(ours[..., :3], 0, 1) * 255).astype(np.int32)
    assert np.abs(cli_rgb - py_rgb).max() <= 1
    assert py_rgb.max() > 100, "the brain is visible"


def test_errors_name_what_is_wrong(field, tmp_path):
    with pytest.raises(FileNotFoundError, match="no-such.nrrd"):
        voxray.load(tmp_path / "no-such.nrrd")
    bad = tmp_path / "bad.nrrd"
    bad.write_text("NRRD0004\nsizes: 2147483648 2147483648 2147483648\ntype: uint8\nencoding: raw\ndimension: 3\n\n")
    with pytest.raises(ValueError, match="voxels"):
        voxray.load(bad)
    with pytest.raises(TypeError, match="did you mean 'step'"):
        field.render(stepp=0.5)
    with pytest.raises(TypeError, match="voxray.load"):
        field.render(downsample=2)
    with pytest.raises(ValueError, match="--zoom"):
        field.render(zoom=-1)
    with pytest.raises(ValueError, match="--early-exit"):
        field.render(mode="mip", early_exit=0.5)
    with pytest.raises(ValueError, match="NaN"):
        voxray.Volume(np.full((4, 4, 4), np.nan, dtype=np.float32))
    with pytest.raises(ValueError, match="beyond the 32-bit float range"):
        voxray.Volume(np.full((2, 2, 2), 1e300))
    detached = tmp_path / "detached.nhdr"
    detached.write_text("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\ndata file: gone.raw\n")
    with pytest.raises(FileNotFoundError, match="gone.raw"):
        voxray.load(detached)
    with pytest.raises(ValueError, match="3D"):
        voxray.Volume(np.zeros((4, 4), dtype=np.float32))
    with pytest.raises(TypeError, match="complex"):
        voxray.Volume(np.zeros((4, 4, 4), dtype=np.complex64))
    with pytest.raises(ValueError, match="tf"):
        field.render(tf=[(0.5, (1, 1, 1))])
    with pytest.raises(TypeError, match="camera keyword"):
        field.render_many([{"mode": "mip"}])


def test_phantom_and_presets():
    head = voxray.phantom("head", 32)
    assert head.dims == (32, 32, 32)
    names = [name for name, _ in voxray.presets()]
    assert "ct-bone" in names and "gray" in names
    image = voxray.Renderer(head).render(size=(24, 24))
    assert image[..., 3].max() > 0.5, "the head's own TF shows it"
    with pytest.raises(ValueError, match="no phantom"):
        voxray.phantom("teapot")


def test_a_tolerance_chooses_the_settings(field):
    image = field.render(size=(32, 32), tolerance=3e-3)
    stats = json.loads(field.last_stats()[0])
    choice = stats["tolerance"]
    assert choice["estimate"] * 1.1 <= 3e-3
    assert stats["step"] == choice["step"] or choice["step"] is None
    assert np.array_equal(
        image, field.render(size=(32, 32), step=choice["step"], early_exit=choice["early_exit"],
                            classification=choice["classification"])
    )
    with pytest.raises(ValueError, match="--tolerance chooses it"):
        field.render(size=(32, 32), tolerance=1e-3, step=0.5)


def test_the_head_reference_asks_for_post():
    head = voxray.Renderer(voxray.phantom("head", 24))
    with pytest.raises(ValueError, match="classification='post'"):
        head.reference(size=(8, 8))
    assert head.reference(size=(8, 8), classification="post").shape == (8, 8, 4)


def test_the_gil_is_released_while_the_device_works():
    """A frame rendered in a thread leaves the interpreter to the main
    thread: its loop never waits as long as a frame takes (with the GIL
    held through a frame, one wait would last the whole frame)."""
    import threading
    import time

    renderer = voxray.Renderer(voxray.phantom("head", 48))
    renderer.render(size=(8, 8))  # pipelines built, gradients made
    durations = []

    def frames():
        for azimuth in range(0, 40, 10):
            start = time.perf_counter()
            renderer.render(size=(192, 192), azimuth=azimuth)
            durations.append(time.perf_counter() - start)

    worker = threading.Thread(target=frames)
    longest_wait, last = 0.0, time.perf_counter()
    worker.start()
    while worker.is_alive():
        now = time.perf_counter()
        longest_wait, last = max(longest_wait, now - last), now
    worker.join()
    assert len(durations) == 4
    assert longest_wait < min(durations) / 2, (longest_wait, durations)
