"""Reading plates: video files and image sequences, streamed one frame at a time.

A :class:`Plate` never holds more than one decoded frame. Frames come out as float32 luminance in
[0, 1] (Rec. 709 weights on the display-encoded values), optionally cropped to a region of interest
and downscaled, which is all the flow stage needs; :meth:`Plate.read_rgb` gives one colour frame
for reports and rendering.

Frame numbers follow the compositing convention: an image sequence keeps the numbers on disk
(``plate.1001.png`` is frame 1001); a video file's first frame is frame 1, as in Nuke's Read node.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction

import cv2
import fileseq
import numpy as np

from vfxmodal.errors import ParameterError, PlateError, renamed
from vfxmodal.io.sequence import as_pattern, files_on_disk, is_pattern
from vfxmodal.math.colour import linear_to_srgb, srgb8_to_linear_rgb
from vfxmodal.values import Facts, Roi

log = logging.getLogger("vfxmodal")

VIDEO_EXTENSIONS = {".mp4", ".mov", ".avi", ".mkv", ".m4v", ".webm", ".mxf"}
IMAGE_EXTENSIONS = {".png", ".tif", ".tiff", ".exr", ".jpg", ".jpeg", ".dpx", ".bmp"}
_LUMA = np.array([0.0722, 0.7152, 0.2126], np.float32)  # Rec. 709 weights in OpenCV's BGR order


def rational_fps(fps: float) -> Fraction:
    """A frame rate as the rational EXR headers carry: the NTSC rates exactly (23.976 → 24000/1001,
    29.97 → 30000/1001, 59.94 → 60000/1001, and their multiples), others to within 1/1001."""
    for base in (24, 30, 60, 120, 240):
        ntsc = Fraction(base * 1000, 1001)
        if abs(fps - float(ntsc)) < 5e-4 * base / 24:
            return ntsc
    return Fraction(fps).limit_denominator(1001)


def parse_frame_range(text: str | None) -> tuple[int, int] | None:
    """Parse a contiguous frame range such as ``"1001-1100"`` into (first, last), inclusive."""
    if text is None or str(text).strip() == "":
        return None
    try:
        fs = fileseq.FrameSet(str(text).strip())
    except Exception as exc:  # fileseq raises its own ParseException
        raise ParameterError(f"frames: expected a range like 1001-1100, got {text!r}") from exc
    frames = list(fs)
    if frames != list(range(frames[0], frames[0] + len(frames))):
        raise ParameterError(f"frames: modal analysis needs consecutive frames, got {text!r} (no steps or gaps)")
    return frames[0], frames[-1]


class Plate:
    """A video file or an image sequence, read frame by frame.

    Parameters
    ----------
    path : str
        A video file (mp4, mov, avi, ...), an image-sequence pattern (``plate.####.png``,
        ``plate.%04d.exr``) or one file of a sequence (``plate.1001.png``).
    fps : float, optional
        The capture frame rate in Hz. Overrides the container's rate; required for image sequences.
        High-speed footage is usually wrapped at a playback rate, so give the capture rate here.
    frame_range : str or (int, int), optional
        Inclusive range of frame numbers to read, e.g. ``"1001-1100"`` (``frames=`` is its old
        spelling, still accepted with a warning).
    roi : Roi or str, optional
        Region of interest ``X,Y,W,H`` in source pixels, applied before downscaling.
    downscale : float
        Shrink factor >= 1 applied after the ROI (area averaging).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        fps: float | None = None,
        frame_range: str | tuple[int, int] | None = None,
        roi: Roi | str | None = None,
        downscale: float = 1.0,
        *,
        frames: str | tuple[int, int] | None = None,
    ) -> None:
        self.path = os.fspath(path)
        if frames is not None:
            renamed("Plate(frames=...)", "Plate(frame_range=...)")
            frame_range = frames if frame_range is None else frame_range
        if fps is not None and not (np.isfinite(fps) and fps > 0):
            raise ParameterError(f"fps: expected a positive frame rate in Hz, got {fps!r}")
        if not (np.isfinite(downscale) and downscale >= 1):
            raise ParameterError(f"downscale: expected a factor >= 1, got {downscale!r}")
        self.downscale = float(downscale)
        self.roi = Roi.parse(roi) if isinstance(roi, str | list | tuple) else roi
        ext = os.path.splitext(self.path)[1].lower()
        #: what an HDR or wide-gamut video's stream says it is (None: SDR Rec.709, or a sequence)
        self.video_colour: str | None = None
        self._frame_types: np.ndarray | None = None  # read on first use (frame_types)
        if is_pattern(self.path) or ext in IMAGE_EXTENSIONS:
            self.kind = "sequence"
            self._open_sequence(ext)
        elif ext in VIDEO_EXTENSIONS:
            self.kind = "video"
            self._open_video()
        else:
            raise PlateError(
                f"{self.path}: unknown plate type {ext!r}; expected a video "
                f"({', '.join(sorted(VIDEO_EXTENSIONS))}) or an image sequence like plate.####.png"
            )
        if fps is not None:
            self.fps = float(fps)
            self.fps_source = "user"
        elif self.container_fps:
            self.fps = float(self.container_fps)
            self.fps_source = "container"
            log.warning(
                "%s: using the container frame rate %.6g fps; high-speed footage is often wrapped at a "
                "playback rate, so pass --fps with the capture rate if this is not it",
                self.path,
                self.fps,
            )
        else:
            raise PlateError(f"{self.path}: an image sequence carries no frame rate; pass --fps HZ")
        self._apply_range(parse_frame_range(frame_range) if not isinstance(frame_range, tuple) else frame_range)
        self._check_roi()
        w, h = (self.roi.w, self.roi.h) if self.roi else (self.source_width, self.source_height)
        self.width = max(1, round(w / self.downscale))
        self.height = max(1, round(h / self.downscale))

    # --- opening -----------------------------------------------------------------------------
    def _open_video(self) -> None:
        if not os.path.exists(self.path):
            raise PlateError(f"{self.path}: no such file")
        import av
        import imageio.v3 as iio

        try:
            self._reader = iio.imopen(self.path, "r", plugin="pyav")
            stream = self._reader._video_stream
            n = int(stream.frames or 0)
            w, h = int(stream.codec_context.width), int(stream.codec_context.height)
            self.video_colour = _video_colour(stream.codec_context)
            rate = stream.average_rate or stream.guessed_rate
            first = self._reader.read(index=0, format="bgr24")
        except (OSError, av.FFmpegError, ValueError, IndexError, StopIteration) as exc:
            raise PlateError(
                f"{self.path}: cannot open this video (not a video, or an unsupported codec: {exc})"
            ) from None
        if n <= 0:  # the container does not say: count the packets (no decoding)
            with av.open(self.path) as container:
                n = sum(1 for pk in container.demux(video=0) if pk.size)
        if first is None or n <= 0 or w <= 0 or h <= 0:
            raise PlateError(f"{self.path}: the video has no decodable frames")
        self.source_width, self.source_height = w, h
        fps = float(rate) if rate else 0.0
        self.container_fps = fps if np.isfinite(fps) and fps > 0 else None
        self._all_frames = list(range(1, n + 1))

    def frame_types(self) -> np.ndarray | None:
        """Each read frame's picture type as its decoder gives it (int (T,), aligned with
        :attr:`frame_numbers`: 1 I, 2 P, 3 B, FFmpeg's ``AVPictureType``), or None where there is
        none to give: an image sequence, or a stream whose types cannot be read.

        A lossy encoder codes its frames in a cadence (x264: a reference frame, then B frames) and
        each type keeps the motion differently, which a plate's motion can show at the cadence's
        rate (:func:`vfxmodal.math.peaks.cadence_share`). One decoding pass over the clip, kept.
        """
        if self.kind != "video":
            return None
        if self._frame_types is None:
            import av

            last = self.frame_numbers[-1]
            types: list[int] = []
            try:
                with av.open(self.path) as container:
                    stream = container.streams.video[0]
                    stream.thread_type = "AUTO"
                    for frame in container.decode(stream):
                        types.append(int(frame.pict_type))
                        if len(types) >= last:
                            break
            except (OSError, av.FFmpegError, ValueError) as exc:
                log.debug("%s: no picture types (%s)", self.path, exc)
                types = []
            self._frame_types = np.array(types, np.int8) if len(types) >= last else np.zeros(0, np.int8)
        if not len(self._frame_types):
            return None
        return self._frame_types[np.asarray(self.frame_numbers) - 1]

    def _read_video_frame(self, number: int) -> np.ndarray:
        """Frame ``number`` (1-based) as BGR uint8: a seek to the keyframe before it, then decoding."""
        try:
            return self._reader.read(index=number - 1, format="bgr24")
        except (StopIteration, IndexError, EOFError) as exc:
            raise PlateError(
                f"{self.path}: frame {number}: the video ended early (the container says {self._all_frames[-1]} frames)"
            ) from exc
        except Exception as exc:  # av.FFmpegError and friends: a damaged stream
            raise PlateError(f"{self.path}: frame {number}: cannot decode ({exc})") from exc

    def _open_sequence(self, ext: str) -> None:
        path = self.path
        if not is_pattern(path):
            if not os.path.exists(path):
                raise PlateError(f"{path}: no such file")
            if as_pattern(path) is None:
                raise PlateError(f"{path}: a single image is not a plate; give a sequence like plate.####.png")
        seq = files_on_disk(path)
        if seq is None:
            raise PlateError(f"{self.path}: no frames on disk match this pattern")
        self._seq = seq
        self._all_frames = list(seq.frameSet() or [])
        if not self._all_frames:
            raise PlateError(f"{self.path}: no frames on disk match this pattern")
        missing = sorted(set(range(self._all_frames[0], self._all_frames[-1] + 1)) - set(self._all_frames))
        if missing:
            raise PlateError(
                f"{self.path}: frames missing from the sequence: {fileseq.FrameSet(missing)} "
                "(modal analysis needs every frame)"
            )
        first = self._read_sequence_frame(self._all_frames[0])
        self.source_height, self.source_width = first.shape[:2]
        self.container_fps = None
        if ext == ".exr" or os.path.splitext(path)[1].lower() == ".exr":
            import OpenEXR

            try:
                hdr = OpenEXR.File(seq.frame(self._all_frames[0]), header_only=True).header()
                fr = hdr.get("framesPerSecond")
                if fr is not None:
                    self.container_fps = float(Fraction(fr) if not isinstance(fr, np.ndarray) else fr[0] / fr[1])
            except Exception:  # a header without fps is fine; the user gives --fps
                pass

    def _apply_range(self, rng: tuple[int, int] | None) -> None:
        frames = self._all_frames
        if rng is not None:
            first, last = rng
            if first > last or first < frames[0] or last > frames[-1]:
                raise PlateError(
                    f"{self.path}: frames {first}-{last} are outside the plate's frames {frames[0]}-{frames[-1]}"
                )
            frames = list(range(first, last + 1))
        self.frame_numbers: list[int] = frames

    def _check_roi(self) -> None:
        r = self.roi
        if r is None:
            return
        if r.x + r.w > self.source_width or r.y + r.h > self.source_height:
            raise ParameterError(
                f"roi: {r} does not fit inside the {self.source_width}x{self.source_height} plate {self.path}"
            )

    # --- reading -----------------------------------------------------------------------------
    @property
    def frame_count(self) -> int:
        """Number of frames that will be read."""
        return len(self.frame_numbers)

    @property
    def frames(self) -> int:
        """The old name of :attr:`frame_count` (warns)."""
        renamed("Plate.frames", "Plate.frame_count")
        return self.frame_count

    @property
    def first_frame(self) -> int:
        return self.frame_numbers[0]

    @property
    def fps_fraction(self) -> Fraction:
        """The capture rate as a rational, as EXR's ``framesPerSecond`` wants it."""
        return rational_fps(self.fps)

    @property
    def is_exr(self) -> bool:
        """Whether the frames are EXR (scene-linear by convention)."""
        return self.kind == "sequence" and self._seq.frame(self._all_frames[0]).lower().endswith(".exr")

    def _read_sequence_frame(self, number: int, linear: bool = False) -> np.ndarray:
        """Frame ``number`` as read (OpenCV BGR order); an EXR's values as they are with ``linear``,
        else display-encoded for the flow stage."""
        fname = self._seq.frame(number)
        if fname.lower().endswith(".exr"):
            img = _read_exr(fname)
            return img if linear else linear_to_srgb(img)
        img = cv2.imread(fname, cv2.IMREAD_UNCHANGED)
        if img is None:
            raise PlateError(f"{fname}: frame {number}: cannot read this image")
        return img

    def _crop(self, img: np.ndarray, number: int, where: str, region: tuple[slice, slice] | None = None) -> np.ndarray:
        """A decoded frame checked for the plate's size and cut to its ROI (and to ``region`` of that,
        rows and columns of the ROI at full resolution), a view."""
        if img.shape[0] != self.source_height or img.shape[1] != self.source_width:
            raise PlateError(
                f"{where}: frame {number} is {img.shape[1]}x{img.shape[0]}, but the plate is "
                f"{self.source_width}x{self.source_height}"
            )
        x0, y0 = (self.roi.x, self.roi.y) if self.roi is not None else (0, 0)
        if region is not None:
            rows, cols = region
            return img[y0 + rows.start : y0 + rows.stop, x0 + cols.start : x0 + cols.stop]
        if self.roi is not None:
            return img[y0 : y0 + self.roi.h, x0 : x0 + self.roi.w]
        return img

    def _prepare(
        self, img: np.ndarray, number: int, where: str, luma: bool = True, region: tuple[slice, slice] | None = None
    ) -> np.ndarray:
        if region is not None and self.downscale != 1:
            return np.ascontiguousarray(self._prepare(img, number, where, luma)[region])
        img = self._crop(img, number, where, region)  # before converting: the same values, for the pixels kept only
        if img.dtype == np.uint8:
            img = img.astype(np.float32) * np.float32(1 / 255)
        elif img.dtype == np.uint16:
            img = img.astype(np.float32) * np.float32(1 / 65535)
        else:
            img = img.astype(np.float32, copy=False)
        if img.ndim == 3 and img.shape[2] == 4:
            img = img[:, :, :3]
        if luma:
            img = img @ _LUMA if img.ndim == 3 else img
        if self.downscale != 1:
            img = cv2.resize(img, (self.width, self.height), interpolation=cv2.INTER_AREA)
        return np.ascontiguousarray(img, dtype=np.float32)

    def _iter_raw(self) -> Iterator[tuple[int, np.ndarray, str]]:
        for number in self.frame_numbers:
            if self.kind == "video":
                yield number, self._read_video_frame(number), self.path
            else:
                yield number, self._read_sequence_frame(number), self._seq.frame(number)

    def iter_luma(self, region: tuple[slice, slice] | None = None) -> Iterator[np.ndarray]:
        """Yield every frame as float32 luminance, shape (height, width), values in [0, 1].

        ``region`` (rows, columns of the analysis frame, steps of 1) yields that part of each frame
        only, the same values as cropping the whole frame's (only the region is converted).
        """
        for number, img, where in self._iter_raw():
            yield self._prepare(img, number, where, region=region)

    def read_rgb(self, number: int | None = None) -> np.ndarray:
        """One frame as float32 RGB, shape (height, width, 3), display-encoded, in [0, 1].

        Defaults to the first frame of the range, the reference (rest) frame of the analysis.
        """
        return self._read_rgb(number, linear=False)[0]

    def read_linear_rgb(
        self, number: int | None = None, colorspace: str = "auto", *, alpha: bool = False
    ) -> np.ndarray:
        """One frame as scene-linear float32 RGB, shape (height, width, 3), for compositing; with
        ``alpha``, RGBA (height, width, 4) with alpha 1 (made in the same pass).

        ``colorspace`` is the file's (see :mod:`vfxmodal.io.colorspace`): ``auto`` keeps an EXR's
        values as stored (negatives and values above 1 too) and decodes other files from sRGB;
        ``srgb``, ``linear`` or any OCIO colour space say so.
        """
        from vfxmodal.io.colorspace import check, to_working

        problem = check(colorspace)
        if problem:
            raise ParameterError(f"colorspace: {problem}")
        srgb8 = colorspace in ("auto", "srgb") and not self.is_exr and self.downscale == 1
        rgb, decoded = self._read_rgb(number, linear=True, srgb8=srgb8, alpha=alpha)
        if decoded:
            return rgb
        if not alpha:
            return to_working(rgb, colorspace, exr=self.is_exr)
        rgb[:, :, :3] = to_working(np.ascontiguousarray(rgb[:, :, :3]), colorspace, exr=self.is_exr)
        return rgb

    def _read_rgb(
        self, number: int | None, linear: bool, srgb8: bool = False, alpha: bool = False
    ) -> tuple[np.ndarray, bool]:
        """A frame as RGB float32 (RGBA with ``alpha``, alpha 1), and whether it was decoded from 8-bit
        sRGB already (``srgb8``: 8-bit frames go through :func:`srgb8_to_linear_rgb`, in one pass)."""
        number = self.first_frame if number is None else number
        if self.kind == "video":
            if not 1 <= number <= self._all_frames[-1]:
                raise PlateError(f"{self.path}: frame {number} is outside the video's frames 1-{self._all_frames[-1]}")
            img, where = self._read_video_frame(number), self.path
        else:
            img, where = self._read_sequence_frame(number, linear), self._seq.frame(number)
        if srgb8 and img.dtype == np.uint8:
            return srgb8_to_linear_rgb(self._crop(img, number, where), alpha=alpha), True
        out = self._prepare(img, number, where, luma=False)
        rgb = np.empty((*out.shape[:2], 4 if alpha else 3), np.float32)
        rgb[:, :, :3] = out[:, :, None] if out.ndim == 2 else out[:, :, 2::-1]  # grey to all three; BGR to RGB
        if alpha:
            rgb[:, :, 3] = 1
        return rgb, False

    def describe(self) -> str:
        extra = f", roi {self.roi}" if self.roi else ""
        extra += f", downscale {self.downscale:g}" if self.downscale != 1 else ""
        return (
            f"{self.path}: {self.frame_count} frames {self.frame_numbers[0]}-{self.frame_numbers[-1]}, "
            f"{self.width}x{self.height}{extra}, {self.fps:g} fps ({self.fps_source})"
        )


#: ITU-T H.273 codes a video stream may carry, and what they mean for its decoding
_TRANSFER = {16: "PQ (SMPTE ST 2084)", 18: "HLG (ARIB STD-B67)"}
_PRIMARIES = {9: "Rec.2020"}


def _video_colour(cc) -> str | None:
    """What an HDR / wide-gamut video says it is ("HLG (ARIB STD-B67), Rec.2020"), None for SDR Rec.709."""
    said = [_TRANSFER.get(getattr(cc, "color_trc", None)), _PRIMARIES.get(getattr(cc, "color_primaries", None))]
    said = [s for s in said if s]
    return ", ".join(said) or None


def _read_exr(fname: str) -> np.ndarray:
    """An EXR frame's colour as stored: scene-linear BGR float32 (OpenCV order), or Y."""
    import OpenEXR

    try:
        f = OpenEXR.File(fname, separate_channels=True)
    except Exception as exc:
        raise PlateError(f"{fname}: cannot read this EXR ({exc})") from exc
    ch = f.channels()
    if all(c in ch for c in "RGB"):
        img = np.dstack([ch["B"].pixels, ch["G"].pixels, ch["R"].pixels]).astype(np.float32)
    elif "Y" in ch:
        img = ch["Y"].pixels.astype(np.float32)
    else:
        raise PlateError(f"{fname}: no R,G,B or Y channels (found {', '.join(sorted(ch))})")
    return img


@dataclass
class Clip:
    """A plate in the graph: frame ``f`` of the shot is plate frame ``f − offset``.

    The plate is opened once per clip and kept (a video reader seeks from the nearest keyframe).
    """

    path: str
    fps: float | None
    offset: int
    colorspace: str

    def plate(self, frame_range: str | None = None) -> Plate:
        """The plate, opened (a fresh reader limited to ``frame_range`` when given)."""
        if frame_range is not None:
            return Plate(self.path, fps=self.fps, frame_range=frame_range)
        if getattr(self, "_plate", None) is None:
            self._plate = Plate(self.path, fps=self.fps)
        return self._plate

    def plate_frame(self, shot_frame: int) -> int:
        """The plate frame under a shot frame (``shot_frame − offset``), held at the plate's first and
        last frames beyond them, as a Read node holds."""
        numbers = self.plate().frame_numbers
        return min(max(shot_frame - self.offset, numbers[0]), numbers[-1])

    def facts(self) -> Facts:
        """What validation needs to know of the plate: its fps, frame range, size and offset."""
        plate = self.plate()
        first, last = plate.frame_numbers[0], plate.frame_numbers[-1]
        return Facts(fps=plate.fps, frame_range=(first, last), size=(plate.width, plate.height), offset=self.offset)

    def rgba(self, plate_frame: int) -> np.ndarray:
        """One plate frame as scene-linear premultiplied RGBA float32 (H, W, 4), alpha 1."""
        return self.plate().read_linear_rgb(plate_frame, self.colorspace, alpha=True)
