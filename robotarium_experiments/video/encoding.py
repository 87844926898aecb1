"""The MP4 output of the videos: H.264, yuv420p, through imageio-ffmpeg, whose bundled ffmpeg
binary means no system ffmpeg is needed. A video goes to a temporary name beside its path and
is renamed into place when complete."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from typing import Any

import imageio.v2 as imageio

from robotarium_experiments.outputs import atomic_path

#: x264 settings: quality 6 of imageio-ffmpeg's 1-10 scale (crf 20), fast preset.
VIDEO_QUALITY = 6
X264_PARAMS = ("-preset", "veryfast")


@contextlib.contextmanager
def mp4_writer(path: str | os.PathLike[str], fps: float) -> Iterator[Any]:
    """An imageio-ffmpeg writer of H.264/yuv420p MP4 at ``path`` (written atomically), taking
    RGB or RGBA frames ``(height, width, 3 or 4)`` uint8 of one even size via ``append_data``."""
    with atomic_path(path) as tmp:
        writer = imageio.get_writer(
            tmp,
            format="FFMPEG",
            mode="I",
            fps=fps,
            codec="libx264",
            pixelformat="yuv420p",
            quality=VIDEO_QUALITY,
            macro_block_size=2,  # sizes are even; no rescaling to multiples of 16
            ffmpeg_log_level="error",
            output_params=list(X264_PARAMS),
        )
        try:
            yield writer
        finally:
            writer.close()
