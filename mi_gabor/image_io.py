"""Reading example images and writing results, with one-sentence errors and no partial files.

Images in memory are float arrays in [0, 1] (sRGB-encoded, as stored), shape (H, W) for
gray or (H, W, 3) for colour. EXR files hold linear floats and are written through Mitsuba.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np

from .atomic import atomic_write
from .errors import MiGaborError

#: Smallest example side that still has a spectrum worth fitting.
MIN_EXAMPLE_SIZE = 16


#: Most pixels of an image that is decoded at all (16384^2): a 0.9 MB PNG can claim
#: 30000x30000. The memory budget (:mod:`mi_gabor.budget`) may refuse fewer.
MAX_IMAGE_PIXELS = 2**28
#: Peak bytes per decoded channel value: the decoder's copy, float64, clipping and the
#: gray check's temporaries.
_BYTES_PER_VALUE = 40
#: EXIF orientation tag -> numpy operation that shows the image upright (as Pillow's
#: ImageOps.exif_transpose).
_EXIF_ORIENT = {
    2: lambda a: a[:, ::-1],
    3: lambda a: a[::-1, ::-1],
    4: lambda a: a[::-1],
    5: lambda a: np.swapaxes(a, 0, 1),
    6: lambda a: np.rot90(a, -1),
    7: lambda a: np.rot90(np.swapaxes(a, 0, 1), 2),
    8: lambda a: np.rot90(a, 1),
}


def image_header(path: str | os.PathLike) -> tuple[int, int, int, int]:
    """``(width, height, channels, exif_orientation)`` from the file's header, without
    decoding its pixels; ``(0, 0, 0, 1)`` when no header reader knows the file (the
    decoder then says what is wrong)."""
    path = Path(path)
    try:
        if path.suffix.lower() in (".tif", ".tiff"):
            import tifffile

            with tifffile.TiffFile(path) as tif:
                page = tif.pages[0]
                shape = page.shape
                c = page.samplesperpixel
                h, w = (shape[-3], shape[-2]) if c > 1 and len(shape) >= 3 else shape[-2:]
                return int(w), int(h), int(c), 1
        from PIL import Image

        limit, Image.MAX_IMAGE_PIXELS = Image.MAX_IMAGE_PIXELS, None  # we check, below
        try:
            with Image.open(path) as im:
                orient = 1
                if im.format == "JPEG":
                    orient = int(im.getexif().get(0x0112, 1) or 1)
                return im.size[0], im.size[1], len(im.getbands()), orient
        finally:
            Image.MAX_IMAGE_PIXELS = limit
    except Exception:  # not an image these readers know: the decoder will say so
        return 0, 0, 0, 1


def _check_decode_size(path: Path, w: int, h: int, c: int, max_side: int | None) -> None:
    from .budget import check

    if w * h > MAX_IMAGE_PIXELS:
        raise MiGaborError(f"{path}: the image claims {w}x{h} pixels, more than the "
                           f"{MAX_IMAGE_PIXELS} pixels that mi-gabor decodes.")
    kept = (min(w, max_side) * min(h, max_side)) if max_side else w * h
    check(w * h * c * 4 + kept * c * _BYTES_PER_VALUE, f"decoding {path} ({w}x{h} pixels)")


def centre_crop(a: np.ndarray, max_side: int) -> np.ndarray:
    """The centred ``min(h, max_side) x min(w, max_side)`` window of ``a`` (a view)."""
    h, w = a.shape[:2]
    ch, cw = min(h, max_side), min(w, max_side)
    y0, x0 = (h - ch) // 2, (w - cw) // 2
    return a[y0 : y0 + ch, x0 : x0 + cw]


def read_image(path: str | os.PathLike, min_size: int = 1,
               max_side: int | None = None) -> np.ndarray:
    """Read PNG, JPEG or TIFF (8 or 16 bit; gray, RGB or RGBA) as floats in [0, 1].

    The header's pixel count is checked before decoding (decompression bombs, the memory
    budget); JPEG EXIF orientation is applied.

    Parameters
    ----------
    path : path-like
        Image file.
    min_size : int
        Smallest accepted width and height, in pixels.
    max_side : int, optional
        Keep only the centred window of at most ``max_side`` x ``max_side`` pixels, cut
        before the conversion to floats (so memory beyond decoding does not grow with
        the image).

    Returns
    -------
    image : ndarray, shape (H, W) or (H, W, 3), float64
        Gray images keep two dimensions; alpha is dropped with a warning.

    Raises
    ------
    MiGaborError
        Missing, unreadable or non-image file, unsupported layout, too small.
    """
    import imageio.v3 as iio

    path = Path(path)
    if path.is_dir():
        raise MiGaborError(f"{path}: is a folder, not an image file.")
    if not path.is_file():
        raise MiGaborError(f"{path}: no such image file.")
    w0, h0, c0, orientation = image_header(path)
    _check_decode_size(path, w0, h0, max(c0, 1), max_side)
    # One named reader per format (trying every imageio plugin on a non-image file is
    # slow, warns and leaves handles open): tifffile for TIFF, Mitsuba's Bitmap (libpng,
    # libjpeg) for the rest, since Pillow reduces 16-bit RGB PNG to 8 bits.
    try:
        if path.suffix.lower() in (".tif", ".tiff"):
            raw = np.asarray(iio.imread(path, plugin="tifffile"))
        else:
            import mitsuba as mi  # Bitmap needs no variant (setting one costs ~0.1 CPU-s)

            raw = np.array(mi.Bitmap(str(path)))
    except MiGaborError:
        raise
    except Exception as e:  # the readers raise many types for a non-image
        raise MiGaborError(f"{path}: not a readable image ({type(e).__name__}).") from e
    if raw.ndim == 3 and raw.shape[-1] == 1:
        raw = raw[..., 0]
    if raw.ndim == 3 and raw.shape[0] in (1, 2, 3, 4) and raw.shape[-1] > 4:
        raw = raw[0]  # first page of a multi-page TIFF
    if orientation in _EXIF_ORIENT and raw.ndim in (2, 3):
        raw = _EXIF_ORIENT[orientation](raw)
    if max_side is not None and raw.ndim in (2, 3):
        raw = centre_crop(raw, max_side)
    if raw.dtype == np.uint8:
        img = raw.astype(np.float64) / 255.0
    elif raw.dtype == np.uint16:
        img = raw.astype(np.float64) / 65535.0
    elif raw.dtype == bool:
        img = raw.astype(np.float64)
    elif np.issubdtype(raw.dtype, np.floating):
        img = raw.astype(np.float64)
    else:
        raise MiGaborError(f"{path}: unsupported pixel type {raw.dtype}.")
    if img.ndim == 3:
        if img.shape[2] == 4:
            warnings.warn(f"{path}: alpha channel ignored.", stacklevel=2)
            img = img[..., :3]
        elif img.shape[2] == 2:
            warnings.warn(f"{path}: alpha channel ignored.", stacklevel=2)
            img = img[..., 0]
        elif img.shape[2] == 1:
            img = img[..., 0]
        elif img.shape[2] != 3:
            raise MiGaborError(f"{path}: {img.shape[2]} channels, expected gray, RGB or RGBA.")
    if img.ndim == 3 and np.allclose(img[..., 0], img[..., 1]) and np.allclose(
        img[..., 0], img[..., 2]
    ):
        img = img[..., 0]  # an RGB file that holds a gray image
    if img.ndim not in (2, 3):
        raise MiGaborError(f"{path}: expected a 2D image, got an array of shape {img.shape}.")
    h, w = img.shape[:2]
    if min(h, w) < min_size:
        raise MiGaborError(
            f"{path}: image is {w}x{h} pixels, at least {min_size}x{min_size} is needed."
        )
    if not np.all(np.isfinite(img)):
        raise MiGaborError(f"{path}: image has non-finite pixel values.")
    return np.clip(img, 0.0, 1.0)


def make_folder(path: str | os.PathLike, what: str = "output folder") -> Path:
    """Create a folder (and its parents) or raise one clear sentence."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise MiGaborError(f"{path}: cannot create the {what} ({e.strerror}).") from e
    return path


def write_image(path: str | os.PathLike, image: np.ndarray) -> None:
    """Write an image atomically.

    Parameters
    ----------
    path : path-like
        ``.png`` (8 bit, values clipped to [0, 1], stored as given: sRGB-encoded),
        ``.exr`` (32-bit float, stored as given, so pass linear values), or ``.tif``/``.tiff``
        (16 bit).
    image : ndarray, shape (H, W) or (H, W, 3)
    """
    path = Path(path)
    ext = path.suffix.lower()
    img = np.asarray(image)
    if not np.issubdtype(img.dtype, np.floating):
        img = img.astype(np.float32)
    if ext == ".png" or ext in (".jpg", ".jpeg"):
        # computed in the input's float type: an 8192^2 float32 image is not doubled
        data = (np.clip(img, 0, 1) * 255.0 + 0.5).astype(np.uint8)
    elif ext in (".tif", ".tiff"):
        data = (np.clip(img, 0, 1) * 65535.0 + 0.5).astype(np.uint16)
    elif ext == ".exr":
        data = img.astype(np.float32)
    else:
        raise MiGaborError(f"{path}: unknown image type '{ext}', use .png, .jpg, .exr or .tif.")

    def _write(tmp: Path) -> None:
        if ext == ".exr":
            import mitsuba as mi

            from .variant import ensure_variant

            ensure_variant()
            mi.Bitmap(np.ascontiguousarray(data)).write(str(tmp))
        else:
            import imageio.v3 as iio

            iio.imwrite(tmp, data, extension=ext)

    try:
        atomic_write(path, _write)
    except (OSError, RuntimeError) as e:  # Mitsuba's Bitmap.write raises RuntimeError
        raise MiGaborError(f"{path}: cannot write the image ({failure_reason(e)}).") from e


def failure_reason(e: Exception) -> str:
    if isinstance(e, OSError) and e.strerror:
        return e.strerror
    return str(e).strip().splitlines()[-1] if str(e).strip() else type(e).__name__


def check_writable(path: str | os.PathLike, extensions: tuple[str, ...]) -> Path:
    """Check an output path before the work that fills it: extension, folder, permission."""
    path = Path(path)
    if path.suffix.lower() not in extensions:
        raise MiGaborError(f"{path}: output must end in {' or '.join(extensions)}.")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise MiGaborError(f"{path}: the folder {folder} does not exist.")
    if not os.access(folder, os.W_OK):
        raise MiGaborError(f"{path}: the folder {folder} is not writable.")
    if path.is_dir():
        raise MiGaborError(f"{path}: is a folder.")
    return path


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def check_not_inputs(outputs: dict[str, str | os.PathLike],
                     inputs: dict[str, str | os.PathLike]) -> None:
    """Refuse an output path that is one of the command's inputs, or another output.

    Parameters
    ----------
    outputs, inputs : dict
        What each path is (``"the descriptor"``, ``"the report's JSON"``) -> path.
    """
    seen: list[tuple[str, Path]] = [(what, Path(p)) for what, p in inputs.items() if p]
    for what, p in outputs.items():
        if not p:
            continue
        p = Path(p)
        for other_what, other in seen:
            if _same_file(p, other):
                raise MiGaborError(f"{p}: {what} would overwrite {other_what} ({other}); "
                                   "choose another output path.")
        seen.append((what, p))


class PngStream:
    """Write an 8-bit PNG row band by row band: memory holds one band, not the image.

    Parameters
    ----------
    file : binary file
        Open for writing.
    width, height : int
    channels : {1, 3}
    """

    def __init__(self, file, width: int, height: int, channels: int) -> None:
        import zlib

        self.file, self.width, self.height, self.channels = file, width, height, channels
        self.rows = 0
        self._z = zlib.compressobj(6)
        self.file.write(b"\x89PNG\r\n\x1a\n")
        colour_type = 2 if channels == 3 else 0
        self._chunk(b"IHDR", np.array([width, height], ">u4").tobytes()
                    + bytes([8, colour_type, 0, 0, 0]))

    def _chunk(self, kind: bytes, data: bytes) -> None:
        import zlib

        self.file.write(len(data).to_bytes(4, "big") + kind + data
                        + (zlib.crc32(kind + data) & 0xFFFFFFFF).to_bytes(4, "big"))

    def write_rows(self, band: np.ndarray) -> None:
        """Append rows: ``band`` of shape (rows, width[, channels]), floats in [0, 1]
        (sRGB-encoded, as :func:`write_image` stores them)."""
        band = band.reshape(band.shape[0], self.width * self.channels)
        raw = np.zeros((band.shape[0], 1 + band.shape[1]), dtype=np.uint8)  # filter 0
        raw[:, 1:] = (np.clip(band, 0, 1) * 255.0 + 0.5).astype(np.uint8)
        data = self._z.compress(raw.tobytes())
        if data:
            self._chunk(b"IDAT", data)
        self.rows += band.shape[0]

    def close(self) -> None:
        """Finish the file (every row must have been written)."""
        if self.rows != self.height:
            raise ValueError(f"PNG stream got {self.rows} of {self.height} rows")
        self._chunk(b"IDAT", self._z.flush())
        self._chunk(b"IEND", b"")
