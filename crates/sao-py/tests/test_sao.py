"""The Python package against the command line, the analytic cases and bad input.

Run after ``pip install ./crates/sao-py``: ``pytest crates/sao-py/tests``. The shared depth
maps come from ``SAO_DATA_DIR`` (tests that need them skip when it is unset, and fail when
``SAO_REQUIRE_DATA=1``); the command-line comparison runs the ``sao`` binary named by
``SAO_BIN``, else ``target/release/sao`` or ``target/debug/sao`` of this checkout.
"""

import math
import os
import pathlib
import subprocess
import threading

import numpy as np
import pytest

import sao

ROOT = pathlib.Path(__file__).resolve().parents[3]
TUM_INTRINSICS = [525.0, 525.0, 319.5, 239.5]


def data_dir():
    d = os.environ.get("SAO_DATA_DIR")
    if not d:
        if os.environ.get("SAO_REQUIRE_DATA") == "1":
            pytest.fail("SAO_REQUIRE_DATA=1 but SAO_DATA_DIR is unset")
        pytest.skip("SAO_DATA_DIR is unset: the shared depth maps are not available")
    return pathlib.Path(d)


def sao_bin():
    if os.environ.get("SAO_BIN"):
        return pathlib.Path(os.environ["SAO_BIN"])
    for profile in ("release", "debug"):
        p = ROOT / "target" / profile / "sao"
        if p.is_file():
            return p
    if os.environ.get("SAO_REQUIRE_DATA") == "1":
        pytest.fail("no sao binary: build it (cargo build --release) or set SAO_BIN")
    pytest.skip("no sao binary: build it (cargo build --release) or set SAO_BIN")


def plane(w=64, h=48, z=3.0):
    """Linear depth of a plane facing the camera: unoccluded everywhere."""
    return np.full((h, w), z, dtype=np.float32)


def cli(tmp_path, depth_file, *args):
    out = tmp_path / "cli.npy"
    cmd = [str(sao_bin()), "ao", str(depth_file), "-o", str(out), "--backend", "cpu", "-q", *args]
    subprocess.run(cmd, check=True, capture_output=True)
    return np.load(out)


# --- equal to the command line, bit for bit ----------------------------------------------


def test_tum_equals_the_cli(tmp_path):
    path = data_dir() / "tum_rgbd" / "TUM_depth.png"
    depth = sao.read_depth(path)
    assert depth.dtype == np.float32 and depth.shape == (480, 640)
    ours = sao.ao(depth, depth_kind="linear", depth_scale=0.0002, intrinsics=TUM_INTRINSICS, radius=0.3)
    theirs = cli(
        tmp_path,
        path,
        "--depth", "linear", "--depth-scale", "0.0002",
        "--intrinsics", "525,525,319.5,239.5", "--radius", "0.3",
    )
    assert ours.dtype == np.float32 and ours.shape == (480, 640)
    assert np.array_equal(ours, theirs)
    assert 0.3 < ours.mean() < 1.0
    # The raw values read as metres, without depth_scale: a warning naming the keyword.
    with pytest.warns(UserWarning, match="give depth_scale 0.001"):
        sao.ao(depth, depth_kind="linear", intrinsics=TUM_INTRINSICS, radius=0.3)
    # Holes filled for the taps, the same way.
    filled = sao.ao(depth, depth_kind="linear", depth_scale=0.0002, intrinsics=TUM_INTRINSICS, radius=0.3, holes="fill")
    theirs = cli(
        tmp_path,
        path,
        "--depth", "linear", "--depth-scale", "0.0002",
        "--intrinsics", "525,525,319.5,239.5", "--radius", "0.3", "--holes", "fill",
    )
    assert np.array_equal(filled, theirs)
    assert not np.array_equal(filled, ours)
    assert np.all(filled[depth == 0] == 1.0)


def test_middlebury_equals_the_cli(tmp_path):
    scene = data_dir() / "middlebury2014_Q" / "Adirondack"
    disparity = sao.read_depth(scene / "disp0GT.pfm")
    mask = sao.read_mask(scene / "mask0nocc.png")
    assert mask.dtype == np.bool_ and mask.shape == disparity.shape and 0 < mask.mean() < 1
    camera = sao.read_calib(scene / "calib.txt")
    assert camera["depth_kind"] == "disparity" and len(camera["intrinsics"]) == 4
    ours = sao.ao(disparity, mask=mask, radius=0.3, **camera)
    theirs = cli(
        tmp_path,
        scene / "disp0GT.pfm",
        "--calib", str(scene / "calib.txt"), "--mask", str(scene / "mask0nocc.png"), "--radius", "0.3",
    )
    assert np.array_equal(ours, theirs)
    # The calibration is for this resolution only: half the map is an error, not a camera
    # twice too long.
    assert camera["camera_size"] == (disparity.shape[1], disparity.shape[0])
    with pytest.raises(ValueError, match="the camera is for 718x496 images but the depth map is 359x248"):
        sao.ao(disparity[::2, ::2], radius=0.3, **camera)
    with pytest.raises(ValueError, match="camera_size must be"):
        sao.ao(disparity, radius=0.3, **{**camera, "camera_size": (718.5, 496)})


def test_files_round_trip(tmp_path):
    v = np.linspace(0, 1, 12 * 8, dtype=np.float32).reshape(8, 12)
    for name in ("v.exr", "v.pfm", "v.npy"):
        sao.write_visibility(tmp_path / name, v)
        assert np.array_equal(sao.read_depth(tmp_path / name), v), name
    sao.write_visibility(tmp_path / "v.png", v, png16=True)
    assert np.array_equal(sao.read_depth(tmp_path / "v.png"), np.round(v * 65535))
    sao.write_visibility(str(tmp_path / "v8.png"), v)
    assert np.array_equal(sao.read_mask(tmp_path / "v8.png"), np.round(v * 255) > 0)
    with pytest.raises(OSError, match="8 bits is too coarse"):
        sao.read_depth(tmp_path / "v8.png")


# --- the math ---------------------------------------------------------------------------


def test_a_plane_is_unoccluded():
    v = sao.ao(plane(), depth_kind="linear", fovy=60)
    assert v.shape == (48, 64)
    assert v.min() > 0.999


def test_a_crease_is_occluded_and_the_context_matches_ao():
    # A crease along the image's middle column: two walls meeting away from the camera, the
    # corner darker than the walls away from it.
    w, h = 96, 64
    x = np.arange(w, dtype=np.float32)
    depth = np.tile(6.0 - 0.05 * np.abs(x - w / 2), (h, 1)).astype(np.float32)
    # Its values come in steps of 0.05, which depth_step="auto" would take for quantisation.
    v = sao.ao(depth, depth_kind="linear", fovy=60, radius=0.5, depth_step="none")
    assert v[:, w // 2].mean() < v[:, 4].mean() - 0.05
    ctx = sao.Sao(radius=0.5)
    assert np.array_equal(ctx.compute(depth, depth_kind="linear", fovy=60, depth_step="none"), v)
    assert np.array_equal(ctx.visibility(), v)
    assert ctx.csz().shape == (h, w) and np.allclose(ctx.csz(), -depth, rtol=1e-5)
    assert ctx.raw_visibility().dtype == np.uint8 and ctx.keys().dtype == np.uint16
    assert ctx.blurred_h().shape == (h, w)
    assert np.array_equal(ctx.visibility_u8(), np.round(v * 255).astype(np.uint8))
    t = ctx.timings()
    assert set(t) >= {"csz", "pyramid", "obscurance", "blur_h", "blur_v", "total"}
    assert t["total"] >= t["obscurance"] >= 0
    assert ctx.isa in ("avx512", "avx2", "portable", "reference")


# --- every camera kind and depth kind ---------------------------------------------------


def test_every_camera_and_depth_kind():
    h, w = 48, 64
    z = plane(w, h, 3.0)
    near, far = 0.1, 100.0
    # Window depth of z under a standard projection: (far/(far-near))·(1 - near/z).
    window = (far / (far - near) * (1 - near / z)).astype(np.float32)
    reversed_ = (near / (far - near) * (far / z - 1)).astype(np.float32)
    f = h / 2 / math.tan(math.radians(60) / 2)
    cases = [
        dict(depth=z, depth_kind="linear", fovy=60),
        dict(depth=z, depth_kind="linear", intrinsics=[f, f, w / 2 - 0.5, h / 2 - 0.5]),
        dict(depth=z, depth_kind="linear", ortho_height=4.0),
        dict(depth=z * 1000, depth_kind="linear", depth_scale=0.001, fovy=60),
        dict(depth=window, fovy=60, near=near, far=far),
        dict(depth=reversed_, depth_kind="window-reversed", fovy=60, near=near, far=far),
        dict(depth=z, depth_kind="linear", fovy=60, far="inf"),
        # disparity d with depth = b·fx/d: a fronto-parallel plane at 3 m.
        dict(depth=np.full((h, w), 0.2 * f / 3.0, np.float32), depth_kind="disparity", baseline=0.2, fovy=60),
    ]
    for c in cases:
        depth = c.pop("depth")
        v = sao.ao(depth, **c)
        assert v.shape == (h, w), c
        assert v.min() > 0.98, (c, v.min())
    # A distance image of a plane is not a plane of constant distance: just check it runs.
    assert sao.ao(z, depth_kind="distance", fovy=60).shape == (h, w)
    # A full matrix, OpenGL clip convention, and its window depth.
    t = 1 / math.tan(math.radians(60) / 2)
    a = w / h
    gl = [[t / a, 0, 0, 0], [0, t, 0, 0], [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)], [0, 0, -1, 0]]
    ndc = (far + near) / (far - near) - 2 * far * near / ((far - near) * z)
    v = sao.ao((ndc * 0.5 + 0.5).astype(np.float32), matrix=np.array(gl), clip="neg-one-to-one")
    assert v.min() > 0.98


def test_camera_json(tmp_path):
    p = tmp_path / "cam.json"
    p.write_text('{"intrinsics": [525, 525, 319.5, 239.5], "depth": "linear", "depth_scale": 0.001}')
    kw = sao.read_camera(p)
    assert kw == {"intrinsics": [525.0, 525.0, 319.5, 239.5], "depth_kind": "linear", "depth_scale": 0.001}
    assert sao.ao(plane(640, 480, 3000.0), **kw).min() > 0.98
    p.write_text('{"fov_y_degrees": 50, "eye": [0, 0, 1]}')
    with pytest.warns(UserWarning):
        assert sao.read_camera(p) == {"fovy": 50.0}
    p.write_text('{"fovy": 60, "ortho_height": 2}')
    with pytest.raises(ValueError, match="only one of"):
        sao.read_camera(p)
    with pytest.raises(FileNotFoundError):
        sao.read_camera(tmp_path / "missing.json")


# --- layouts: float64, F order, slices, integers -----------------------------------------


def test_layouts_give_the_same_result():
    rng = np.random.default_rng(7)
    depth = (3.0 + 0.2 * rng.random((40, 56))).astype(np.float32)
    kw = dict(depth_kind="linear", fovy=60, radius=0.5, depth_step="none")
    want = sao.ao(depth, **kw)
    assert np.array_equal(sao.ao(depth.astype(np.float64), **kw), want)
    assert np.array_equal(sao.ao(np.asfortranarray(depth), **kw), want)
    big = np.zeros((80, 112), np.float32)
    big[::2, 1::2] = depth
    view = big[::2, 1::2]
    assert not view.flags.c_contiguous
    assert np.array_equal(sao.ao(view, **kw), want)
    assert np.array_equal(sao.ao(depth.tolist(), **kw), want)
    sensor = np.full((40, 56), 3000, np.uint16)
    assert np.array_equal(
        sao.ao(sensor, depth_kind="linear", depth_scale=0.001, fovy=60),
        sao.ao(sensor.astype(np.float32), depth_kind="linear", depth_scale=0.001, fovy=60),
    )


def test_a_c_contiguous_float32_input_is_not_copied_or_changed():
    import tracemalloc

    depth = plane(1024, 1024)  # 4 MiB
    before = depth.copy()
    kw = dict(depth_kind="linear", fovy=60, depth_step="none")
    sao.ao(depth, **kw)  # warm up: numpy's own first-call allocations
    # numpy reports its array allocations to tracemalloc: float64 input is converted (a
    # 4 MiB float32 copy shows), float32 C-contiguous input is read where it lies.
    wide = depth.astype(np.float64)
    tracemalloc.start()
    sao.ao(wide, **kw)
    _, converted_peak = tracemalloc.get_traced_memory()
    tracemalloc.reset_peak()
    base, _ = tracemalloc.get_traced_memory()
    sao.ao(depth, **kw)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert converted_peak > 4 << 20
    assert peak - base < 1 << 20
    assert np.array_equal(depth, before)


# --- bad input --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "depth, kw, message",
    [
        (np.full((8, 8), np.nan, np.float32), dict(fovy=60, near=0.1, far=10), r"window depth at pixel \(0, 0\) is NaN"),
        (np.full((8, 8), -1.0, np.float32), dict(depth_kind="linear", fovy=60), r"linear depth at pixel \(0, 0\) is negative: -1"),
        (np.zeros((8, 8, 3), np.float32), dict(fovy=60), r"2-D array"),
        (np.zeros(8, np.float32), dict(fovy=60), r"2-D array"),
        (np.zeros((0, 5), np.float32), dict(fovy=60), r"empty"),
        (np.array([["a", "b"]]), dict(fovy=60), r"real numbers"),
        (plane(), dict(), r"missing camera: give fovy"),
        (plane(), dict(fovy=60), r"needs the clip planes near and far"),
        (plane(), dict(fovy=60, ortho_height=2), r"only one of"),
        (plane(), dict(fovy=60, depth_kind="inverse"), r"unknown depth kind"),
        (plane(), dict(fovy=60, depth_kind="linear", depth_scale=-1), r"depth_scale must be > 0"),
        (plane(), dict(fovy=60, depth_kind="disparity"), r"needs baseline"),
        (plane(), dict(fovy=60, depth_kind="linear", radius=-1), r"radius must be"),
        (plane(), dict(fovy=60, depth_kind="linear", blur_radius=9), r"blur_radius must be in 0..=6, got 9"),
        (plane(), dict(fovy=60, depth_kind="linear", samples=100000), r"samples must be"),
        (plane(), dict(fovy=60, depth_kind="linear", key_far=0), r"key_far must be > 0 metres"),
        (plane(), dict(fovy=60, depth_kind="linear", preset="ultra"), r"unknown preset"),
        (plane(), dict(fovy=60, depth_kind="linear", falloff="z"), r"unknown falloff"),
        (plane(), dict(fovy=1e9, depth_kind="linear"), r"invalid camera"),
        (plane(), dict(fovy=60, depth_kind="linear", mask=np.ones((3, 3))), r"mask has shape"),
        (plane(), dict(fovy=60, depth_kind="linear", depth_step=-2), r"depth_step must be > 0"),
        (plane(), dict(fovy=60, near=0.1, far=10, depth_step=0.5), r"depth_step applies to linear"),
        (plane(), dict(matrix=np.eye(3)), r"matrix must be 4×4"),
        (plane(), dict(fovy=60, depth_kind="linear", holes="guess"), r"holes: expected background or fill"),
        (plane(), dict(fovy=60, near=0.1, far=10, holes="fill"), r"holes fill applies to linear"),
    ],
)
def test_bad_input_is_a_value_error(depth, kw, message):
    with pytest.raises(ValueError, match=message):
        sao.ao(depth, **kw)


def test_wrong_keywords_are_type_errors():
    with pytest.raises(TypeError, match="unexpected keyword argument 'radiu'"):
        sao.ao(plane(), fovy=60, radiu=1)
    with pytest.raises(TypeError, match="radius must be a number"):
        sao.ao(plane(), fovy=60, radius="big")
    with pytest.raises(TypeError, match="unexpected keyword argument 'fovy'"):
        sao.Sao(fovy=60)
    with pytest.raises(TypeError, match="unexpected keyword argument 'radius'"):
        sao.Sao().compute(plane(), fovy=60, radius=1)


def test_a_context_works_after_an_error():
    ctx = sao.Sao()
    with pytest.raises(ValueError):
        ctx.compute(np.full((8, 8), np.nan, np.float32), fovy=60, near=0.1, far=10)
    assert ctx.compute(plane(), depth_kind="linear", fovy=60).min() > 0.999


def test_bad_files_are_os_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.pfm"):
        sao.read_depth(tmp_path / "missing.pfm")
    bad = tmp_path / "bad.pfm"
    bad.write_bytes(b"Pf\n4 4\n-1\n" + b"\0" * 10)
    with pytest.raises(OSError, match="truncated"):
        sao.read_depth(bad)
    junk = tmp_path / "junk.exr"
    junk.write_bytes(b"not an exr")
    with pytest.raises(OSError):
        sao.read_depth(junk)
    with pytest.raises(OSError, match="unknown extension"):
        sao.read_depth(tmp_path / "depth.tiff")
    with pytest.raises(ValueError, match="unknown extension"):
        sao.write_visibility(tmp_path / "v.tiff", plane())
    with pytest.raises(ValueError, match="2-D"):
        sao.write_visibility(tmp_path / "v.png", np.zeros(4))
    with pytest.raises(OSError):
        sao.write_visibility(tmp_path / "no" / "such" / "dir" / "v.png", plane())
    assert not (tmp_path / "v.png").exists()


# --- threads ----------------------------------------------------------------------------


def test_two_threads_give_the_same_results_as_one():
    rng = np.random.default_rng(3)
    depths = [(2.0 + rng.random((120, 160))).astype(np.float32) for _ in range(4)]
    kw = dict(depth_kind="linear", fovy=60, radius=0.5)
    want = [sao.ao(d, **kw) for d in depths]
    shared = sao.Sao(radius=0.5)
    got = {}

    def work(name, ctx):
        for i, d in enumerate(depths * 3):
            v = ctx.compute(d, depth_kind="linear", fovy=60) if ctx else sao.ao(d, **kw)
            got.setdefault(name, []).append((i % len(depths), v))

    threads = [
        threading.Thread(target=work, args=("ao", None)),
        threading.Thread(target=work, args=("shared-a", shared)),
        threading.Thread(target=work, args=("shared-b", shared)),
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(got) == 3
    for results in got.values():
        assert len(results) == 12
        for i, v in results:
            assert np.array_equal(v, want[i])
