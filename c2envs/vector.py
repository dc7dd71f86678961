"""One design per sub-environment of a vector env, Gymnasium's or Stable-Baselines3's.

:func:`set_morphs` changes the designs of an existing vector env, all or nothing;
:func:`design_env_fns` builds the factories of a vector env whose sub-envs start on their
own designs. Both work with ``gymnasium.vector.SyncVectorEnv`` / ``AsyncVectorEnv`` (and
vector wrappers around them) and with SB3's ``DummyVecEnv`` / ``SubprocVecEnv`` (and
``VecEnvWrapper``\\ s such as ``VecNormalize``); c2envs imports neither SB3 nor torch.

As with ``set_morph``, a new design takes effect at each sub-env's next reset: call
``vec_env.reset()`` to start every sub-env on its design now, otherwise each switches at its
next autoreset.

Gymnasium's vector ``set_attr("morph", values)`` also works, and SB3's when each sub-env's
outermost wrapper is a :class:`~c2envs.morphology.MorphWrapper` (the factories of
:func:`design_env_fns` put one outermost; with SB3's ``make_vec_env``, pass
``wrapper_class=MorphWrapper``; on SB3's bare ``Monitor`` the next reset refuses it),
but sub-env by sub-env: with one bad design, the sub-envs before it have already changed,
and an SB3 ``SubprocVecEnv`` worker dies on the ``ValueError``. :func:`set_morphs` validates
every design first, without raising inside the workers, and needs no wrapper.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import gymnasium

from c2envs.morphology import MorphLike, MorphWrapper

EnvWrapper = Callable[[gymnasium.Env], gymnasium.Env]


def set_morphs(vec_env: Any, designs: Iterable[MorphLike | None]) -> None:
    """Give each sub-env of ``vec_env`` its own design, all or nothing.

    Every design is first checked by its sub-env's own ``validate_morph`` (through
    Gymnasium's ``call`` or SB3's ``env_method``, as ``morph_problem``, which reports
    instead of raising); only when all are valid is any sub-env changed.

    Args:
        vec_env: A Gymnasium ``VectorEnv`` (``SyncVectorEnv``, ``AsyncVectorEnv`` or a vector
            wrapper) or an SB3 ``VecEnv`` (``DummyVecEnv``, ``SubprocVecEnv`` or a
            ``VecEnvWrapper``) of c2envs envs.
        designs: One design per sub-env, in sub-env order (a sequence of array-likes or
            partial dicts ``{name: value}``, or a 2-D array); ``None`` keeps that
            sub-env's design.

    Raises:
        ValueError: If ``designs`` does not hold one entry per sub-env, or a design is
            invalid (the message names the sub-env, the parameter, its value and the
            allowed range). No sub-env has changed.
        TypeError: If ``vec_env`` is neither kind of vector env, or ``designs`` is not a
            sequence of designs.
    """
    designs = _design_list(designs)
    n = _num_envs(vec_env)
    if len(designs) != n:
        raise ValueError(
            f"designs must hold one design (or None) per sub-env: the vector env has {n} "
            f"sub-envs, got {len(designs)} entries"
        )
    if isinstance(vec_env, gymnasium.vector.VectorEnv):
        # Vector wrappers have no call/set_attr; the base vector env has.
        base = vec_env.unwrapped

        def problem(i: int, design: MorphLike) -> str | None:
            # Gymnasium's call passes the same arguments to every sub-env.
            return base.call("morph_problem", design)[i]
    else:

        def problem(i: int, design: MorphLike) -> str | None:
            return vec_env.env_method("morph_problem", design, indices=[i])[0]

    problems = [
        f"sub-env {i}: {message}"
        for i, design in enumerate(designs)
        if design is not None and (message := problem(i, design)) is not None
    ]
    if problems:
        raise ValueError("; ".join(problems) + "; no sub-env was changed")

    if isinstance(vec_env, gymnasium.vector.VectorEnv):
        # Gymnasium's set_attr sets every sub-env: one with None gets the design it has
        # (a pending one, if set, else the active one) back.
        current = [
            active if pending is None else pending
            for active, pending in zip(
                base.get_attr("morph"), base.get_attr("pending_morph"), strict=True
            )
        ]
        base.set_attr(
            "morph",
            [now if new is None else new for now, new in zip(current, designs, strict=True)],
        )
    else:
        for i, design in enumerate(designs):
            if design is not None:
                vec_env.env_method("set_morph", design, indices=[i])


def design_env_fns(
    env_id: str,
    designs: Iterable[MorphLike],
    *,
    wrappers: Sequence[EnvWrapper] = (),
    **kwargs: Any,
) -> list[Callable[[], gymnasium.Env]]:
    """One env factory per design, for any vector env constructor.

    Factory ``i`` returns ``gymnasium.make(env_id, morph=designs[i], **kwargs)`` wrapped by
    ``wrappers`` in order, then, when there are wrappers, by a
    :class:`~c2envs.morphology.MorphWrapper` outermost: SB3's ``VecEnv.set_attr("morph", ...)``,
    which assigns on each sub-env's outermost wrapper, reaches the env. The designs are validated first, by one env made here and closed,
    so a bad design fails before any sub-env or worker process starts. The factories pickle
    (for ``AsyncVectorEnv`` and ``SubprocVecEnv``) when ``wrappers`` and ``kwargs`` do.

    Example::

        envs = gymnasium.vector.AsyncVectorEnv(design_env_fns("C2Ant-v0", designs))
        venv = SubprocVecEnv(design_env_fns("C2Ant-v0", designs, wrappers=[Monitor]))

    SB3's ``make_vec_env`` gives every sub-env the same arguments; use it with
    :func:`set_morphs`, or these factories with ``DummyVecEnv`` / ``SubprocVecEnv`` (add
    SB3's ``Monitor`` to ``wrappers``, as ``make_vec_env`` does, for episode statistics).

    Args:
        env_id: A registered c2envs id, e.g. ``"C2HalfCheetah-v0"``.
        designs: One design per sub-env (array-likes or partial dicts, completed from the
            default design).
        wrappers: Applied to each env in order, outermost last.
        **kwargs: Passed to ``gymnasium.make`` for every sub-env (not ``morph``).

    Returns:
        The factories, in the order of ``designs``.

    Raises:
        ValueError: If a design is invalid (the message names it by index).
        TypeError: If ``designs`` is not a sequence of designs, or ``morph`` is in ``kwargs``.
    """
    if "morph" in kwargs:
        raise TypeError("design_env_fns takes the designs as `designs`, not `morph`")
    designs = _design_list(designs)
    probe = gymnasium.make(env_id, **kwargs)
    try:
        validate = probe.unwrapped.validate_morph
        validated = []
        for i, design in enumerate(designs):
            try:
                validated.append(validate(design).tolist())
            except ValueError as exc:
                raise ValueError(f"design {i}: {exc}") from None
    finally:
        probe.close()
    return [
        functools.partial(_make_env, env_id, morph, tuple(wrappers), kwargs) for morph in validated
    ]


def _make_env(
    env_id: str, morph: list[float], wrappers: tuple[EnvWrapper, ...], kwargs: dict[str, Any]
) -> gymnasium.Env:
    env = gymnasium.make(env_id, morph=morph, **kwargs)
    for wrapper in wrappers:
        env = wrapper(env)
    # gymnasium.make already put one outermost; around the wrappers, another is again.
    return MorphWrapper(env) if wrappers else env


def _num_envs(vec_env: Any) -> int:
    is_gymnasium = isinstance(vec_env, gymnasium.vector.VectorEnv)
    if not is_gymnasium and not callable(getattr(vec_env, "env_method", None)):
        raise TypeError(
            "vec_env must be a Gymnasium VectorEnv or a Stable-Baselines3 VecEnv, got "
            f"{type(vec_env).__name__}; for a single env use env.unwrapped.set_morph"
        )
    return int(vec_env.num_envs)


def _design_list(designs: Iterable[MorphLike | None]) -> list[MorphLike | None]:
    # A single dict or string is a common slip for "one design for every sub-env".
    if isinstance(designs, (Mapping, str, bytes)):
        raise TypeError(
            f"designs must be a sequence with one design per sub-env, got {type(designs).__name__}"
        )
    return list(designs)
