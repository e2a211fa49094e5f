"""Audio into and out of video files, through the ffmpeg that imageio-ffmpeg ships.

:func:`mux_audio` puts a WAV (the speech on the performance clock) beside the rendered
motion in an MP4; :func:`audio_samples` decodes a file's audio track back (what a test
or ffprobe would read) to check its length."""

from __future__ import annotations

import os
import subprocess
import tempfile

from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = ["ffmpeg_exe", "mux_audio", "audio_samples"]


def _err(code: str, msg: str, hint: str | None = None) -> LabanError:
    return LabanError(Diagnostic(code, Severity.ERROR, msg, None, hint))


def ffmpeg_exe() -> str:
    try:
        import imageio_ffmpeg
    except ImportError:
        raise _err("RUN-E013", "audio in a video needs imageio-ffmpeg", "pip install 'laban[media]'") from None
    return imageio_ffmpeg.get_ffmpeg_exe()


def mux_audio(video: str, wav: bytes, out: str) -> None:
    """``out`` = ``video``'s stream copied plus ``wav`` as an AAC track (``out`` may be
    ``video``: written next to it, then moved over it)."""
    fd, wav_path = tempfile.mkstemp(suffix=".wav")
    tmp = out + ".mux.mp4"
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(wav)
        cmd = [ffmpeg_exe(), "-y", "-loglevel", "error", "-i", video, "-i", wav_path, "-map", "0:v:0", "-map", "1:a:0",
               "-c:v", "copy", "-c:a", "aac", "-b:a", "96k", "-movflags", "+faststart", tmp]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        if r.returncode != 0:
            raise _err("RUN-E014", f"ffmpeg could not mux the speech into {out}: {r.stderr.strip()[-300:]}")
        os.replace(tmp, out)
    finally:
        os.unlink(wav_path)
        if os.path.exists(tmp):
            os.unlink(tmp)


def audio_samples(path: str, sample_rate: int = 22050) -> int:
    """How many mono samples at ``sample_rate`` the audio track of ``path`` decodes to
    (0 when it has none)."""
    cmd = [ffmpeg_exe(), "-loglevel", "error", "-i", path, "-map", "0:a:0?", "-f", "s16le", "-ac", "1",
           "-ar", str(sample_rate), "-"]
    r = subprocess.run(cmd, capture_output=True, timeout=120)
    if r.returncode != 0:
        raise _err("RUN-E014", f"ffmpeg could not read {path}: {r.stderr.decode(errors='replace').strip()[-300:]}")
    return len(r.stdout) // 2
