"""``c2 eval --video``: the replayed episodes as one MP4, with a progress bar.

:class:`VideoWriter` wraps the eval env: after every reset and every ``every``-th step it
renders a frame and appends it to one file (all episodes, one after another), and a progress
bar counts the steps (rendering is the slow part: software rendering takes 0.1-0.5 s a frame).
The file is written under a temporary name beside the target and renamed onto it when the
replay finished (:meth:`VideoWriter.finish`), so an interrupted replay leaves no half video.

The default is faster than rendering every frame at full size: frames of
:data:`DEFAULT_SIZE` (320 x 240 instead of the MuJoCo envs' 480 x 480) and every
:data:`DEFAULT_EVERY`-th step, played at ``render_fps / every`` so that the video runs in
the robot's time. ``c2 eval --video-size WxH --video-every K`` chooses others (``--video-every
1``: every step). Needs ``imageio`` with ``imageio-ffmpeg`` (``pip install "c2-codesign[video]"``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym

DEFAULT_SIZE = (320, 240)  # width, height of a frame
DEFAULT_EVERY = 2  # render every 2nd step


def parse_size(text: str) -> tuple[int, int]:
    """``"WxH"`` -> ``(W, H)``, each an even integer in [16, 4096] (the MP4 encoder's need)."""
    try:
        width, height = (int(part) for part in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"--video-size {text!r} must be WIDTHxHEIGHT, e.g. 320x240") from None
    for name, value in (("width", width), ("height", height)):
        if not 16 <= value <= 4096 or value % 2:
            raise ValueError(f"--video-size {text!r}: {name} must be even, in [16, 4096]")
    return width, height


class VideoWriter(gym.Wrapper):
    """Record the env's episodes into the one MP4 ``path``; see the module docstring.

    Args:
        env: an env made with ``render_mode="rgb_array"``.
        path: the ``.mp4`` to write.
        total_steps: the steps the replay may take at most (the progress bar's length).
        every: render after every ``every``-th step (and after each reset).
        progress: show the progress bar (on stderr).
    """

    def __init__(
        self, env: gym.Env, path: Path, total_steps: int, every: int = 1, progress: bool = True
    ) -> None:
        super().__init__(env)
        try:
            import imageio.v2 as imageio
        except ImportError as err:
            raise RuntimeError('--video needs imageio: pip install "c2-codesign[video]"') from err
        from tqdm import tqdm

        if every < 1:
            raise ValueError(f"--video-every {every} must be >= 1")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # Not a run directory's temp name (those a resume deletes): the video may be anywhere.
        self._partial = self.path.with_name(
            f".{self.path.stem}.partial{self.path.suffix or '.mp4'}"
        )
        fps = float(env.metadata.get("render_fps") or 30) / every
        self._writer = imageio.get_writer(
            self._partial, format="FFMPEG", mode="I", fps=fps, macro_block_size=1
        )
        self.every, self.frames, self._step = every, 0, 0
        self._bar = tqdm(
            total=total_steps,
            unit="step",
            desc=f"video {self.path.name}",
            disable=not progress,
            file=sys.stderr,
            leave=False,
        )
        self._done = False

    def _frame(self) -> None:
        self._writer.append_data(self.env.render())
        self.frames += 1

    def reset(self, **kwargs: Any):
        result = self.env.reset(**kwargs)
        self._step = 0
        self._frame()
        return result

    def step(self, action: Any):
        result = self.env.step(action)
        self._step += 1
        if self._step % self.every == 0 or result[2] or result[3]:  # and each episode's end
            self._frame()
        self._bar.update(1)
        return result

    def finish(self) -> Path:
        """Close the file and put it at ``path``; returns ``path``."""
        self._writer.close()
        os.replace(self._partial, self.path)
        self._done = True
        self._bar.close()
        return self.path

    def close(self) -> None:
        """Close the env; a replay that did not :meth:`finish` leaves no file."""
        if not self._done:
            self._writer.close()
            self._bar.close()
            self._partial.unlink(missing_ok=True)
            self._done = True
        super().close()
