"""``c2 eval``: replay a design of a finished (or running) run with its saved policy.

The design's record in the run directory names the seeds of its evaluation episodes, and the
episodes are replayed through the loop's own :func:`~c2algos.codesign.trainer.rollout`, so the
returns of the recorded seeds are the recorded ones exactly (same machine and library
versions). ``--video`` records the episodes into one MP4 with a progress bar
(:mod:`c2bench.video`: smaller frames and every 2nd step by default;
``pip install "c2-codesign[video]"``).

Trust: a run directory chooses no code. Its env id and method are looked up in the registries
(Gymnasium's env ids, :data:`~c2algos.codesign.METHODS`), and a ``module:EnvId`` env id only
when ``module`` is already imported (``c2 --import MODULE``, an installed entry point); the
policy is rebuilt from the method's learner and the run's config, and only the weights
(``policy.pth``) are read from its SB3 zip, with ``torch.load(weights_only=True)``: the zip's
pickled objects are never loaded. :func:`read_run_config` and :func:`load_policy` are these
checks, for any reader of run directories (``c2 export-dataset`` too).
"""

from __future__ import annotations

import dataclasses
import io
import numbers
import warnings
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm

from c2algos.codesign import LEARNERS, RunConfig, make_env
from c2algos.codesign.loop import eval_seeds
from c2algos.codesign.records import DesignRecord
from c2algos.codesign.trainer import rollout
from c2bench.registries import check_env_id, registered_method
from c2bench.run_settings import RunSettings
from c2bench.rundir import RunDataError, RunDirectory, file_sha256
from c2bench.video import DEFAULT_EVERY, DEFAULT_SIZE, VideoWriter

POLICY_WEIGHTS = "policy.pth"  # the member of an SB3 zip that holds the policy's state dict


def read_run_config(rundir: RunDirectory) -> RunSettings:
    """The run's config and labels, its env id and method found in the registries without
    importing (:mod:`c2bench.registries`).

    Raises:
        RunDataError: ``config.json`` is unreadable or invalid, names an unregistered env id
            or method, or
            a ``module:EnvId`` whose module is not imported (``c2 --import MODULE`` imports a
            plug-in the user trusts).
    """
    values = rundir.read_config()
    try:
        settings = RunSettings.from_saved(values)
        check_env_id(settings.config.env_id)
        registered_method(settings.config.method)
    except ValueError as err:
        raise RunDataError(f"{rundir.config}: {err}") from None
    return settings


def load_policy(
    rundir: RunDirectory, config: RunConfig, record: DesignRecord, env: gym.Env
) -> BaseAlgorithm:
    """The individual policy of the design ``record``, on the CPU, without unpickling.

    The method's learner is built for ``env`` from ``config`` (net_arch and the rest), and
    the weights come from the ``policy.pth`` of the iteration's SB3 zip, read with
    ``torch.load(weights_only=True)``.

    Raises:
        RunDataError: the record names another policy class than the method's learner, or
            the zip is missing, not an SB3 zip, or holds no weights that fit that learner.

    Warns (``UserWarning``) when the zip is not the one the run saved: its SHA-256 differs
    from the one ``summary.json`` (or, for an unfinished run, the checkpoint) records.
    """
    spec = registered_method(config.method)
    model = LEARNERS[spec.individual](env, config, "cpu")
    learner = type(model)
    recorded = record.policy_class
    # Only the class name is compared: the run names a class, it never chooses the code, and
    # a class moved to another module since the run was made is still the same learner.
    if recorded is not None and str(recorded).rpartition(":")[2] != learner.__qualname__:
        raise RunDataError(
            f"{rundir.designs}: iteration {record.iteration}: policy_class {recorded!r} is "
            f"not the learner of method {config.method!r} ({learner.__module__}:"
            f"{learner.__qualname__}); c2 eval builds policies from the method registry only"
        )
    path = rundir.policy_path(record.iteration)
    name = str(path.relative_to(rundir.root))
    recorded_sha = rundir.recorded_policy_digests().get(name)
    if recorded_sha is not None and path.is_file() and file_sha256(path) != recorded_sha:
        warnings.warn(
            f"{path}: not the policy the run saved (its SHA-256 differs from the one the run "
            "recorded): its returns are not the run's",
            UserWarning,
            stacklevel=2,
        )
    try:
        with zipfile.ZipFile(path) as archive:
            data = archive.read(POLICY_WEIGHTS)
    except FileNotFoundError:
        raise RunDataError(f"{path}: missing policy file") from None
    except (OSError, zipfile.BadZipFile, KeyError) as err:
        raise RunDataError(f"{path}: not an SB3 zip with {POLICY_WEIGHTS} ({err})") from None
    try:
        weights = th.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception as err:  # noqa: BLE001 - any refusal of weights_only is the same answer
        raise RunDataError(
            f"{path}: {POLICY_WEIGHTS} is not plain weights ({_first_words(err)}); nothing in "
            "it was run"
        ) from None
    try:
        model.policy.load_state_dict(weights)
    except Exception as err:  # noqa: BLE001 - wrong keys, shapes or a non-dict all mean misfit
        raise RunDataError(
            f"{path}: its weights do not fit the {learner.__qualname__} of method "
            f"{config.method!r} with net_arch {list(config.net_arch)} ({_first_words(err)})"
        ) from None
    return model


def _first_words(err: Exception, limit: int = 160) -> str:
    """An error's text on one line, cut at ``limit`` characters (torch's run to pages)."""
    text = " ".join(str(err).split()) or type(err).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."


def select_design(rundir: RunDirectory, design: str) -> DesignRecord:
    """The record of ``design``: ``"best"`` or an iteration number (0-based)."""
    records = rundir.read_designs()
    if not records:
        raise RunDataError(f"{rundir.root}: no finished design iteration to evaluate")
    if design == "best":
        return max(records, key=lambda r: r.eval_return)
    try:
        iteration = int(design)
    except ValueError:
        raise ValueError(f"--design {design!r} must be 'best' or an iteration number") from None
    if not 0 <= iteration < len(records):
        raise ValueError(
            f"--design {iteration} is outside the finished iterations [0, {len(records) - 1}]"
        )
    return records[iteration]


def evaluate_run(
    run_dir: Path | str,
    design: str = "best",
    episodes: int | None = None,
    video: Path | str | None = None,
    video_size: tuple[int, int] | None = None,
    video_every: int | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Replay ``design`` of the run in ``run_dir``; returns the record and the new returns.

    Args:
        run_dir: a run directory written by ``c2 run``.
        design: ``"best"`` or an iteration number.
        episodes: how many episodes (default: the recorded evaluation's); the first ones use
            the recorded seeds, further ones the seeds that would have followed.
        video: an ``.mp4`` path: record every episode there, one after another, in one file.
        video_size: ``(width, height)`` of its frames (default
            :data:`c2bench.video.DEFAULT_SIZE`) where the run's env_kwargs do not set them.
        video_every: render every k-th step (default :data:`c2bench.video.DEFAULT_EVERY`).
        progress: a progress bar while recording.
    """
    if episodes is not None and (
        isinstance(episodes, bool) or not isinstance(episodes, numbers.Integral) or episodes < 1
    ):  # before anything is read: 0 is not "the recorded count"
        raise ValueError(
            f"episodes = {episodes!r} must be an integer >= 1 (or None: the recorded count)"
        )
    rundir = RunDirectory(run_dir)
    config = read_run_config(rundir).config
    record = select_design(rundir, design)
    n = len(record.eval_seeds) if episodes is None else int(episodes)
    seeds = eval_seeds(dataclasses.replace(config, eval_episodes=n), record.iteration)
    render = _render_kwargs(config, video_size) if video else {}
    env = make_env(dataclasses.replace(config, env_kwargs={**config.env_kwargs, **render}))
    videos = []
    try:
        model = load_policy(rundir, config, record, env)
        env.unwrapped.set_morph(_design_of(rundir, record, env))
        if video:
            total = n * config.episode_length
            every = DEFAULT_EVERY if video_every is None else video_every
            env = VideoWriter(env, Path(video), total, every=every, progress=progress)
        returns = [float(rollout(env, model, seed)["episode_return"]) for seed in seeds]
        if video:
            videos.append(env.finish())
    finally:
        env.close()  # an unfinished video is removed
    return {"record": record, "seeds": seeds, "returns": returns, "videos": videos}


def _render_kwargs(config: RunConfig, size: tuple[int, int] | None) -> dict[str, Any]:
    """``render_mode`` and, for an env that takes them and where the run set none, the frame
    size (``width``/``height``, as Gymnasium's MuJoCo envs and ``C2Quadruped-v0`` take)."""
    import inspect

    kwargs: dict[str, Any] = {"render_mode": "rgb_array"}
    if "width" in config.env_kwargs or "height" in config.env_kwargs:
        return kwargs
    try:
        cls = gym.spec(config.env_id).entry_point
        cls = gym.envs.registration.load_env_creator(cls) if isinstance(cls, str) else cls
        params = inspect.signature(cls).parameters
    except (gym.error.Error, TypeError, ValueError, ImportError, AttributeError):
        return kwargs
    takes_all = any(p.kind is p.VAR_KEYWORD for p in params.values())
    if takes_all or {"width", "height"} <= set(params):
        kwargs["width"], kwargs["height"] = size or DEFAULT_SIZE
    return kwargs


def _design_of(rundir: RunDirectory, record: DesignRecord, env: gym.Env) -> list[float]:
    """The record's design in the env's coordinate order; it must name exactly those."""
    names = list(env.unwrapped.morph_names)
    morph = record.morph
    if not isinstance(morph, dict) or set(morph) != set(names):
        shown = sorted(morph) if isinstance(morph, dict) else repr(morph)
        raise RunDataError(
            f"{rundir.designs}: iteration {record.iteration}: design coordinates {shown}, "
            f"the env's are {names}"
        )
    return [morph[name] for name in names]
