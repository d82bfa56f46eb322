"""Scalable Ambient Obscurance (McGuire, Mara and Luebke, HPG 2012) on depth maps.

numpy depth in, numpy visibility out (float32, 1 = unoccluded, 0 = fully occluded), the same
algorithm, defaults and checks as the ``sao ao`` command line: ``sao.ao(depth, ...)`` on an
array equals ``sao ao`` on the same values written to a file, bit for bit.

Depth is any 2-D array of real numbers (float32, float64, or integers such as a sensor's
uint16; C- or F-ordered, any strides), read as float32 as the file codecs read it; a
C-contiguous float32 array is used where it lies, without a copy.

The camera keywords (one of ``fovy``, ``intrinsics``, ``ortho_height``, ``matrix``, plus
``near``, ``far``, ``depth_kind``, ``depth_scale``, ``baseline``, ``doffs``, ``camera_size``) are the camera
JSON's keys (``read_camera``, ``read_calib`` return them as a dict to pass on with ``**``).
The settings keywords are ``sao ao``'s flags; ``None`` takes the preset's value.

Errors: ``ValueError`` for bad input or settings (naming the keyword, or the pixel and the
value), ``TypeError`` for an unknown keyword or a wrong type, ``OSError`` for files. The GIL
is released while a frame runs; the passes use all cores (rayon; ``RAYON_NUM_THREADS``).
"""

from os import PathLike
from typing import Literal, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str
SETTINGS_KEYWORDS: list[str]
CAMERA_KEYWORDS: list[str]
INPUT_KEYWORDS: list[str]

_Path = Union[str, PathLike[str]]
_Depth = npt.ArrayLike
_Preset = Literal["console", "pc", "high", "future", "accurate"]
_Falloff = Literal["a", "b", "c", "d"]
_DepthKind = Literal["window", "window-reversed", "linear", "distance", "disparity"]
_Clip = Literal["zero-to-one", "neg-one-to-one"]
_Step = Union[Literal["auto", "none"], float]

def ao(
    depth: _Depth,
    *,
    fovy: Optional[float] = None,
    intrinsics: Optional[Sequence[float]] = None,
    ortho_height: Optional[float] = None,
    matrix: Optional[npt.ArrayLike] = None,
    clip: Optional[_Clip] = None,
    near: Optional[float] = None,
    far: Optional[Union[float, Literal["inf"]]] = None,
    depth_kind: Optional[_DepthKind] = "window",
    depth_scale: Optional[float] = 1.0,
    baseline: Optional[float] = None,
    doffs: Optional[float] = None,
    camera_size: Optional[tuple[int, int]] = None,
    mask: Optional[npt.ArrayLike] = None,
    depth_step: Optional[_Step] = "auto",
    holes: Optional[Literal["background", "fill"]] = "background",
    preset: Optional[_Preset] = "pc",
    radius: Optional[float] = None,
    samples: Optional[int] = None,
    falloff: Optional[_Falloff] = None,
    bias: Optional[float] = None,
    intensity: Optional[float] = None,
    blur_radius: Optional[int] = None,
    blur_stride: Optional[int] = None,
    sharpness: Optional[float] = None,
    key_far: Optional[float] = None,
    guard_band: Optional[int] = None,
    mip: Optional[bool] = True,
    quad_filter: Optional[bool] = True,
    half_res: Optional[bool] = False,
) -> npt.NDArray[np.float32]:
    """Ambient-obscurance visibility of ``depth`` (H×W), float32 H×W, 1 = unoccluded.

    Camera (what took ``depth``; give one of the first four):
      fovy: perspective camera's vertical field of view, degrees (aspect from the image).
      intrinsics: ``[fx, fy, cx, cy]`` in pixels, OpenCV convention.
      ortho_height: orthographic camera whose view is this many metres tall.
      matrix: a 4×4 projection matrix, rows ``P[r][c]``, with ``clip`` (default
        ``"zero-to-one"``; ``"neg-one-to-one"`` for OpenGL).
      near, far: clip planes, metres (``far`` may be ``"inf"`` or ``math.inf``); needed for
        window depth, default 0.1 and infinity otherwise.
      camera_size: ``(width, height)`` the intrinsics are for (``read_calib`` gives it from
        calib.txt): a depth map of another size is a ``ValueError``, since intrinsics in
        pixels hold at one resolution.

    What the values are:
      depth_kind: ``"window"`` (a renderer's depth buffer in [0, 1], 1 = far, the default),
        ``"window-reversed"``, ``"linear"`` (metres along the view axis), ``"distance"``
        (metres along each pixel's ray) or ``"disparity"`` (pixels; needs ``baseline``).
        0 and NaN are "no measurement" in linear, distance and disparity depth (and +inf in
        disparity); NaN is an error in window depth; negative depth is an error.
      depth_scale: multiplies every value first (0.001 for millimetres, 0.0002 for TUM).
      baseline, doffs: stereo baseline (metres) and disparity offset (pixels):
        depth = baseline·fx / (disparity + doffs).
      mask: H×W array; where it is 0 the pixel is background.
      depth_step: the step quantised values come in, in the input's units: ``"auto"`` finds
        it in the data (16-bit depth, rounded disparity) and smooths the staircase within
        the step so that it does not read as occlusion; ``"none"`` for continuous data.
        Window depth is never smoothed.
      holes: what the taps see in holes (no measurement, and masked pixels):
        ``"background"`` (far, occluding nothing) or ``"fill"`` (the farther of the nearest
        measurements along the row, then the column, within 32 pixels: a sensor's shadow
        lies on the background). Holes stay 1 (no data) in the output either way.

    Settings (``sao ao``'s flags; ``None`` takes the preset's value):
      preset: ``"console"`` (6 taps), ``"pc"`` (11, default), ``"high"`` (20), ``"future"``
        (80) or ``"accurate"`` (horizon estimator, closer to ray-traced truth).
      radius: world-space sampling radius, metres (default 1). samples: taps per pixel.
      falloff: kernel ``"a"``..``"d"`` (default ``"b"``). bias: metres subtracted from v·n.
      intensity: obscurance multiplier. blur_radius (0..=6, 0 = no blur), blur_stride,
      sharpness: the bilateral blur. key_far: metres beyond which the blur treats pixels as
      background. guard_band: border pixels left unoccluded. mip: read far taps from the z
      pyramid. quad_filter: the 2×2 quad filter. half_res: obscurance at half resolution
      and a depth-aware upsample.

    Raises:
      ValueError: bad depth (NaN window depth, negative values, wrong shape, empty), a
        missing or contradictory camera, or settings out of range, naming what is wrong.
      TypeError: an unknown keyword, or a keyword of the wrong type.
    """

def read_depth(path: _Path, *, no_limits: bool = False) -> npt.NDArray[np.float32]:
    """Reads a depth map (.exr, .pfm, 16-bit .png, .npy) as float32 H×W.

    The values are the file's (a 16-bit PNG gives 0..65535; scale with ``depth_scale``). An
    8-bit PNG is refused: too coarse for depth (``read_mask`` reads masks).
    Images over 512 MiB decoded are refused unless ``no_limits``.

    Raises:
      FileNotFoundError: no such file.
      OSError: unreadable, truncated, corrupt or unsupported file, or an unknown extension.
    """

def read_mask(path: _Path, *, no_limits: bool = False) -> npt.NDArray[np.bool_]:
    """Reads an 8- or 16-bit PNG mask (the first channel) as a bool H×W array, true where
    non-zero: the ``mask`` of ``ao``.

    Raises:
      FileNotFoundError: no such file. OSError: unreadable or not a PNG.
    """

def write_visibility(path: _Path, visibility: npt.ArrayLike, *, png16: bool = False) -> None:
    """Writes a 2-D visibility image; the format is the extension's (.png 8-bit, or 16-bit
    with ``png16``, .exr, .pfm, .npy). The file appears whole or not at all.

    Raises:
      ValueError: not a 2-D array of numbers, or an unknown extension.
      OSError: the file could not be written.
    """

def read_camera(path: _Path) -> dict[str, object]:
    """A camera JSON file (``sao ao --camera``'s schema) as keyword arguments for ``ao``.

    Keys of a scene camera (``fov_y_degrees``, ``eye``, ...) give a ``UserWarning``.

    Raises:
      ValueError: invalid JSON or keys. OSError: the file could not be read.
    """

def read_calib(path: _Path) -> dict[str, object]:
    """A Middlebury ``calib.txt`` as keyword arguments for ``ao``: cam0's ``intrinsics``,
    ``depth_kind="disparity"``, ``baseline`` (metres), ``doffs`` and, where the file gives
    ``width=`` and ``height=``, ``camera_size``.

    Raises:
      ValueError: a missing or malformed line. OSError: the file could not be read.
    """

class Sao:
    """A reusable context: the settings once, then one ``compute`` per frame; storage is
    kept between frames of the same size (no allocation after the first).

    ``Sao(**settings)`` takes the settings keywords of ``ao``. A context may be shared
    between threads; frames on one context run one at a time.
    """

    def __init__(
        self,
        *,
        preset: Optional[_Preset] = "pc",
        radius: Optional[float] = None,
        samples: Optional[int] = None,
        falloff: Optional[_Falloff] = None,
        bias: Optional[float] = None,
        intensity: Optional[float] = None,
        blur_radius: Optional[int] = None,
        blur_stride: Optional[int] = None,
        sharpness: Optional[float] = None,
        key_far: Optional[float] = None,
        guard_band: Optional[int] = None,
        mip: Optional[bool] = True,
        quad_filter: Optional[bool] = True,
        half_res: Optional[bool] = False,
    ) -> None: ...
    def compute(
        self,
        depth: _Depth,
        *,
        fovy: Optional[float] = None,
        intrinsics: Optional[Sequence[float]] = None,
        ortho_height: Optional[float] = None,
        matrix: Optional[npt.ArrayLike] = None,
        clip: Optional[_Clip] = None,
        near: Optional[float] = None,
        far: Optional[Union[float, Literal["inf"]]] = None,
        depth_kind: Optional[_DepthKind] = "window",
        depth_scale: Optional[float] = 1.0,
        baseline: Optional[float] = None,
        doffs: Optional[float] = None,
        camera_size: Optional[tuple[int, int]] = None,
        mask: Optional[npt.ArrayLike] = None,
        depth_step: Optional[_Step] = "auto",
        holes: Optional[Literal["background", "fill"]] = "background",
    ) -> npt.NDArray[np.float32]:
        """Visibility of ``depth`` (float32 H×W, a new array); the camera and input keywords
        of ``ao``. After an error the context is still usable."""
    def timings(self) -> dict[str, float]:
        """Wall-clock milliseconds of each pass of the last frame: csz, pyramid, obscurance,
        blur_h, blur_v, upsample, temporal, condition (the context's own conditioning of
        quantised depth, zero here: ``compute`` conditions before it) and total."""
    def csz(self) -> npt.NDArray[np.float32]:
        """Camera-space z of the last frame (metres, negative in front), H×W."""
    def raw_visibility(self) -> npt.NDArray[np.uint8]:
        """The obscurance pass's 8-bit visibility before the blurs (half size with
        ``half_res``)."""
    def keys(self) -> npt.NDArray[np.uint16]:
        """The blur's packed 16-bit depth keys (65535 = background)."""
    def blurred_h(self) -> npt.NDArray[np.uint8]:
        """8-bit visibility after the horizontal blur."""
    def visibility(self) -> npt.NDArray[np.float32]:
        """The last frame's visibility (a copy of what ``compute`` returned)."""
    def visibility_u8(self) -> npt.NDArray[np.uint8]:
        """The last frame's visibility as 8-bit, round(255·v)."""
    @property
    def isa(self) -> str:
        """The instruction set the passes run on: "avx512", "avx2", "portable" or
        "reference" (the fastest this CPU has, or what SAO_ISA names)."""
