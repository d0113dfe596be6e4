"""Encode frames into an H.264 MP4 with ffmpeg, and fail when ffmpeg fails.

imageio's FFMPEG writer lets ffmpeg print to the terminal and never looks at
its exit status: on a full disk ffmpeg prints six lines and leaves an empty or
truncated file, which the writer reports as written. Here ffmpeg (imageio-ffmpeg's)
runs with its messages captured; a failure raises, a full disk as :class:`OSError`
``ENOSPC`` (:func:`cavis.atomic.atomic_path` makes it one line naming the file).
"""

from __future__ import annotations

import errno
import os
import subprocess
import threading
from fractions import Fraction

import numpy as np

from .errors import CavisFailure

#: what ffmpeg says when a write found no room (its strerror of ENOSPC, EDQUOT, EFBIG)
_NO_SPACE_WORDS = {
    os.strerror(errno.ENOSPC): errno.ENOSPC,
    os.strerror(errno.EDQUOT): errno.EDQUOT,
    os.strerror(errno.EFBIG): errno.EFBIG,
}


def _rgb(frame):
    """``frame`` as contiguous uint8 RGB of even width and height (yuv420p works on 2 x 2 blocks)."""
    img = np.asarray(frame)
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    img = img[:, :, :3]
    if img.dtype != np.uint8:
        img = np.clip(img, 0, 255).astype(np.uint8)
    pad = ((0, img.shape[0] % 2), (0, img.shape[1] % 2), (0, 0))
    if any(p[1] for p in pad):
        img = np.pad(img, pad, mode="edge")  # repeat the last row or column
    return np.ascontiguousarray(img)


def write_mp4(path, frames, fps, *, crf=None, quality=8):
    """Encode ``frames`` into the MP4 file ``path`` (H.264, yuv420p).

    Parameters
    ----------
    path : str or os.PathLike
        The file to write (a temporary name of :func:`cavis.atomic.atomic_path`).
    frames : iterable of numpy.ndarray
        Pictures of one size, ``(height, width[, 3 or 4])``, uint8; odd sizes
        are padded by repeating the last row or column.
    fps : float
        Frames per second.
    crf : int, optional
        x264's constant rate factor; by default that of imageio's ``quality``.
    quality : float
        imageio's quality, 0-10 (used when ``crf`` is not given).

    Returns
    -------
    int
        The number of frames written.

    Raises
    ------
    OSError
        ``ENOSPC`` (or ``EDQUOT``, ``EFBIG``) when ffmpeg found no room.
    CavisFailure
        ffmpeg failed otherwise (its last line said), or no frame was given.
    """
    import imageio_ffmpeg

    frames = iter(frames)
    try:
        first = _rgb(next(frames))
    except StopIteration:
        raise CavisFailure(f"writing {os.fspath(path)!r}: no frames to encode") from None
    height, width = first.shape[:2]
    crf = int((1 - quality / 10.0) * 51) if crf is None else int(crf)
    rate = str(Fraction(fps).limit_denominator())
    cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-nostdin", "-v", "error",
           "-f", "rawvideo", "-vcodec", "rawvideo", "-s", f"{width}x{height}", "-pix_fmt", "rgb24", "-r", rate,
           "-i", "-", "-an", "-vcodec", "libx264", "-pix_fmt", "yuv420p", "-crf", str(crf),
           "-f", "mp4", os.fspath(path)]
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    said = []
    reader = threading.Thread(target=lambda: said.append(proc.stderr.read()), daemon=True)
    reader.start()
    count = 0
    try:
        try:
            for img in _chain(first, frames):
                img = _rgb(img)
                if img.shape[:2] != (height, width):
                    raise CavisFailure(f"writing {os.fspath(path)!r}: frame {count} is {img.shape[1]}x"
                                       f"{img.shape[0]}, the first was {width}x{height}")
                proc.stdin.write(img.tobytes())
                count += 1
        except BrokenPipeError:
            pass  # ffmpeg stopped: its status and words say why
        finally:
            try:
                proc.stdin.close()
            except BrokenPipeError:
                pass
        code = proc.wait()
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    finally:
        reader.join()
    text = b"".join(said).decode("utf-8", "replace")
    for words, number in _NO_SPACE_WORDS.items():
        if words in text:  # ffmpeg 4 says so and still exits 0 when its trailer found no room
            raise OSError(number, os.strerror(number), os.fspath(path))
    if code or "Error writing" in text:
        last = text.strip().splitlines()[-1:] or [f"exit status {code}"]
        raise CavisFailure(f"writing {os.fspath(path)!r}: ffmpeg failed: {last[0].strip()}")
    return count


def _chain(first, rest):
    yield first
    yield from rest
