"""An H.264 writer on the ffmpeg binary of imageio-ffmpeg, with the interface of mediapy's
``VideoWriter`` that :mod:`hdfrms_mj.outputs.video` uses (and mediapy's ffmpeg arguments):
mediapy itself pulls IPython and its stack (about 60 MB) into the default install for a
notebook display this package never shows.
"""

from __future__ import annotations

import subprocess

import numpy as np


class VideoWriter:
    """``with VideoWriter(path, shape=(h, w), fps=30) as w: w.add_image(rgb)``: frames of
    ``shape`` (uint8 RGB) piped to ffmpeg one at a time; a failed encode (ffmpeg's non-zero
    exit, a full disk) raises RuntimeError with ffmpeg's message, as mediapy's does."""

    def __init__(self, path: str, shape: tuple[int, int], fps: int = 30, codec: str = "h264"):
        self.path, self.shape, self.fps, self.codec = str(path), tuple(shape), fps, codec
        self.proc: subprocess.Popen | None = None

    def __enter__(self) -> VideoWriter:
        import imageio_ffmpeg

        height, width = self.shape
        qp = 20 if height * width <= 640 * 480 else 28  # mediapy's default quality
        command = [imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-f", "rawvideo",
                   "-vcodec", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}",
                   "-r", f"{self.fps}", "-i", "-", "-an", "-vcodec", self.codec,
                   "-pix_fmt", "yuv420p", "-qp", f"{qp}", "-y", self.path]
        self.proc = subprocess.Popen(command, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        return self

    def add_image(self, image) -> None:
        image = np.asarray(image)
        if image.shape != (*self.shape, 3) or image.dtype != np.uint8:
            raise ValueError(f"a frame of shape {image.shape} ({image.dtype}), not "
                             f"{(*self.shape, 3)} uint8")
        try:
            self.proc.stdin.write(image.tobytes())
        except OSError:  # ffmpeg stopped: its own message is read at the end
            self._finish(broken=True)

    def _finish(self, broken: bool = False) -> None:
        proc, self.proc = self.proc, None
        if proc is None:
            return
        try:
            proc.stdin.close()
        except OSError:
            broken = True
        error = proc.stderr.read().decode(errors="replace")
        proc.stderr.close()
        if proc.wait() != 0 or broken:
            raise RuntimeError(f"Error writing '{self.path}': {error.strip() or 'ffmpeg stopped'}")

    def close(self) -> None:
        """Finish the file (ffmpeg's exit checked); :meth:`__exit__` calls it."""
        self._finish()

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        elif self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc.stdin.close()
            self.proc.stderr.close()
            self.proc = None
