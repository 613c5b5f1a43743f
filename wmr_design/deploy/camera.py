"""Camera sources for the robot PC: a device index, a video file or a stream URL.

:class:`CameraSource` grabs frames in a background thread with
:class:`cv2.VideoCapture` and keeps only the newest (a live stream must be read
as fast as it arrives, or OpenCV's buffer adds latency); each frame carries the
:func:`time.monotonic` time it was received.

FFmpeg's own log lines (e.g. "Stream ends prematurely" when a stream closes) are
silenced by setting ``OPENCV_FFMPEG_LOGLEVEL=0`` unless the environment sets it,
so a run ends with one line saying why; set it to 16 (AV_LOG_ERROR) to see them.
"""

from __future__ import annotations

import os
import threading
import time

import numpy as np

__all__ = ["CameraError", "CameraSource"]


class CameraError(RuntimeError):
    """The camera cannot be opened or stopped delivering frames."""


class CameraSource:
    """Newest frame of a camera, read in the background.

    Parameters
    ----------
    source : str
        "0", "1", ... (device index), a video file, or a URL.
    timeout : float
        The first frame must arrive within this time [s].

    Raises
    ------
    CameraError
        If the source cannot be opened or gives no frame within ``timeout``.
    """

    def __init__(self, source: str, timeout: float = 10.0) -> None:
        os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "0")  # read when FFmpeg is first used
        import cv2

        self.source = source
        self.frames = 0
        self._cond = threading.Condition()
        self._frame: np.ndarray | None = None
        self._time = 0.0
        self._stop = threading.Event()
        self._ended = False
        arg: int | str = int(source) if source.isdigit() else source
        self._cap = cv2.VideoCapture(arg)
        if not self._cap.isOpened():
            self._cap.release()
            raise CameraError(f"cannot open camera {source!r}; give --camera a device index, "
                              "a video file or a stream URL (or set [deploy] camera)")
        self._thread = threading.Thread(target=self._grab, name="camera-grab", daemon=True)
        self._thread.start()
        try:
            first = self.next_frame(None, timeout)
        except BaseException:  # Ctrl-C while waiting: never leave the thread inside OpenCV
            self.close()
            raise
        if first is None:
            self.close()
            raise CameraError(f"camera {source!r} opened but gave no frame within {timeout} s")

    def _grab(self) -> None:
        while not self._stop.is_set():
            ok, frame = self._cap.read()
            now = time.monotonic()
            with self._cond:
                if not ok:
                    self._ended = True
                    self._cond.notify_all()
                    return
                self._frame, self._time = frame, now
                self.frames += 1
                self._cond.notify_all()

    @property
    def thread(self) -> threading.Thread:
        """The grabbing thread (deploy schedules it with the loop's helpers)."""
        return self._thread

    @property
    def ended(self) -> bool:
        """True once the source has no more frames (end of file, stream closed)."""
        return self._ended

    def next_frame(self, after: float | None, timeout: float) -> tuple[float, np.ndarray] | None:
        """The newest frame received later than ``after`` (None: any), as (time, image).

        Returns None if none arrives within ``timeout`` [s] or the source ended.
        """
        with self._cond:
            self._cond.wait_for(lambda: (self._frame is not None and
                                         (after is None or self._time > after)) or self._ended,
                                timeout)
            if self._frame is None or (after is not None and self._time <= after):
                return None
            return self._time, self._frame

    def close(self) -> None:
        """Stop grabbing and release the device."""
        self._stop.set()
        self._thread.join(timeout=5.0)
        self._cap.release()
