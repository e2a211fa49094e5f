"""Speech on the edge: espeak-ng when it is installed, otherwise silence.

The robot's own TTS (NAOqi) is the naoqi driver's business; this is for the other
drivers (MuJoCo on a laptop, JSON lines to another stack)."""

from __future__ import annotations

import shutil
import subprocess
from typing import Any

__all__ = ["Speech", "EspeakSpeech", "NullSpeech", "WavFileSpeech", "default_speech"]


class Speech:
    """``start(text)`` begins speaking without blocking; ``wait()`` until done."""

    name = "none"

    def start(self, text: str) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def start_performance(self, performance: Any) -> None:
        """Begin the performance's speech (drivers call this at ``speech_start``)."""
        self.start(performance.text)

    def wait(self, timeout: float | None = None) -> None:
        pass

    def stop(self) -> None:
        pass


class NullSpeech(Speech):
    def __init__(self) -> None:
        self.spoken: list[str] = []

    def start(self, text: str) -> None:
        self.spoken.append(text)


class EspeakSpeech(Speech):
    """espeak-ng at ``wpm`` words per minute (the same rate the open-loop timing uses)."""

    name = "espeak-ng"

    def __init__(self, wpm: float = 150.0, voice: str | None = None, executable: str | None = None) -> None:
        self.exe = executable or shutil.which("espeak-ng") or shutil.which("espeak")
        if self.exe is None:
            raise FileNotFoundError("espeak-ng is not installed")
        self.wpm, self.voice = int(round(wpm)), voice
        self._proc: subprocess.Popen | None = None

    @staticmethod
    def available() -> bool:
        return bool(shutil.which("espeak-ng") or shutil.which("espeak"))

    def start(self, text: str) -> None:
        self.stop()
        cmd = [self.exe, "-s", str(self.wpm)] + (["-v", self.voice] if self.voice else []) + ["--", text]
        self._proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def wait(self, timeout: float | None = None) -> None:
        if self._proc is not None:
            try:
                self._proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.stop()

    def stop(self) -> None:
        if self._proc is not None and self._proc.poll() is None:
            self._proc.terminate()
        self._proc = None


class WavFileSpeech(Speech):
    """A sink that writes each performance's synthesized speech to a WAV file, on the
    performance clock (silence until ``speech_start``), so the file lines up with the
    motion, the timeline and a rendered video. Performances without synthesized speech
    (no espeak-ng library) are recorded as text in ``spoken``."""

    name = "wav"

    def __init__(self, path: str) -> None:
        self.path = path
        self.spoken: list[str] = []
        self.written = 0

    def start(self, text: str) -> None:
        self.spoken.append(text)

    def start_performance(self, performance: Any) -> None:
        self.spoken.append(performance.text)
        if getattr(performance, "speech", None) is None:
            return
        from pathlib import Path

        Path(self.path).write_bytes(performance.wav())
        self.written += 1


def default_speech(wpm: float = 150.0, enabled: bool = True) -> Speech:
    """espeak-ng when installed and ``enabled``, else a silent recorder."""
    if enabled and EspeakSpeech.available():
        return EspeakSpeech(wpm)
    return NullSpeech()
