"""Render every registered c2envs environment at three designs for its documentation page.

Writes ``docs/images/envs/<env id>_<design>.png`` (320 x 240) for the designs of
:data:`DESIGNS`: every factor at its lower bound, the default (stock) design and every factor at
its upper bound, each at the first frame after ``reset(seed=0)``. The pictures are committed, so
the documentation builds without OpenGL; rerun this script after changing an env's model or
camera::

    MUJOCO_GL=egl python docs/render_envs.py            # every registered env
    MUJOCO_GL=egl python docs/render_envs.py C2Ant-v0   # one env

The mixed-space envs (``c2envs.MIXED_ENV_IDS``) are pictured the same way: their bounds are the
shortest stepped limbs with the first (lightest) catalogue choice, and the longest with the
last. It also writes ``docs/images/envs/<env id>_ground-<name>.png`` for the grounds of
:data:`GROUNDS` (env arguments of :mod:`c2envs.terrain`), at the default design, shown in
``docs/environments.md``. A slope tilts gravity, not the floor, so its frame alone would show
level ground: its picture is turned by the slope's angle (:func:`ground_frame`), so gravity
points down the page and the floor rises to the right as the world would show it.

MuJoCo renders headless with EGL or OSMesa (``MUJOCO_GL``); the quadruped uses PyBullet's
built-in TinyRenderer, which needs no display. ``tests/test_docs.py`` checks that every
registered env has its three pictures.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

IMAGES = Path(__file__).resolve().parent / "images" / "envs"
WIDTH, HEIGHT = 320, 240
# The three pictured designs, as functions of the env's design space.
DESIGNS = {
    "low": lambda u: u.morph_space.low,
    "default": lambda u: u.default_morph,
    "high": lambda u: u.morph_space.high,
}


# Pictures of other grounds: env id -> name -> env arguments (c2envs.terrain; the slope's
# camera looks from nearly level, so the turned horizon shows the slope).
GROUNDS: dict[str, dict[str, dict[str, object]]] = {
    "C2HalfCheetah-v0": {
        "rough": {"terrain": "rough"},
        "slope": {"slope": 15.0, "default_camera_config": {"distance": 5.0, "elevation": -5.0}},
    },
    "C2Quadruped-v0": {"rough": {"terrain": "rough"}},
}


def ground_image_path(env_id: str, ground: str) -> Path:
    """Where the picture of ``env_id`` on ``ground`` (a name of :data:`GROUNDS`) lives."""
    return IMAGES / f"{env_id}_ground-{ground}.png"


def image_path(env_id: str, design: str) -> Path:
    """Where the picture of ``env_id`` at ``design`` (a key of :data:`DESIGNS`) lives."""
    return IMAGES / f"{env_id}_{design}.png"


def render(
    env_id: str, design: str, width: int = WIDTH, height: int = HEIGHT, **env_kwargs: object
) -> np.ndarray:
    """The first frame of ``env_id`` at ``design`` after ``reset(seed=0)``, ``(height, width,
    3)`` uint8 (``env_kwargs``: more env arguments, e.g. a ground)."""
    import gymnasium as gym

    import c2envs  # noqa: F401  (registers the ids)

    probe = gym.make(env_id)
    morph = np.asarray(DESIGNS[design](probe.unwrapped), dtype=np.float64)
    probe.close()
    env = gym.make(
        env_id, render_mode="rgb_array", width=width, height=height, morph=morph, **env_kwargs
    )
    try:
        env.reset(seed=0)
        frame = env.render()
    finally:
        env.close()
    return np.asarray(frame, dtype=np.uint8)


def ground_frame(env_id: str, env_kwargs: dict[str, object]) -> np.ndarray:
    """The default design of ``env_id`` on the ground ``env_kwargs``, (240, 320, 3) uint8.

    On a slope the frame, rendered at twice the size, is turned counter-clockwise by the
    slope's angle (uphill in +x, the picture's right) and its middle three quarters cut out
    and scaled down, so no corner is empty (for slopes up to about 20 degrees)."""
    slope = float(env_kwargs.get("slope", 0.0))  # type: ignore[arg-type]
    if slope == 0.0:
        return render(env_id, "default", **env_kwargs)
    from PIL import Image

    frame = render(env_id, "default", width=2 * WIDTH, height=2 * HEIGHT, **env_kwargs)
    turned = Image.fromarray(frame).rotate(slope, resample=Image.Resampling.BICUBIC)
    left, top = WIDTH // 4, HEIGHT // 4
    cut = turned.crop((left, top, 2 * WIDTH - left, 2 * HEIGHT - top))
    return np.asarray(cut.resize((WIDTH, HEIGHT), Image.Resampling.LANCZOS), dtype=np.uint8)


def save(frame: np.ndarray, path: Path) -> None:
    """Write ``frame`` as a small PNG (a 256-colour palette: the frames have few colours)."""
    from PIL import Image

    path.parent.mkdir(parents=True, exist_ok=True)
    image = Image.fromarray(frame).quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    image.save(path, optimize=True)


def main(argv: list[str] | None = None) -> int:
    import c2envs

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("env_ids", nargs="*", help="env ids (default: every registered one)")
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    for env_id in args.env_ids or c2envs.ENV_IDS + c2envs.MIXED_ENV_IDS:
        for design in DESIGNS:
            path = image_path(env_id, design)
            save(render(env_id, design), path)
            print(f"{path.relative_to(Path.cwd()) if path.is_relative_to(Path.cwd()) else path}")
        for ground, env_kwargs in GROUNDS.get(env_id, {}).items():
            path = ground_image_path(env_id, ground)
            save(ground_frame(env_id, env_kwargs), path)
            print(f"{path.relative_to(Path.cwd()) if path.is_relative_to(Path.cwd()) else path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
