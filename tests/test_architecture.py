"""The layering: c2envs knows nothing of learning, c2algos nothing of c2envs or the application,
and only the application package (c2bench) reads or writes run directories."""

import ast
import contextlib
import functools
import importlib
import importlib.util
import inspect
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def imported_packages(package: str) -> set[str]:
    found = set()
    for path in (ROOT / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                found.add(node.module.split(".")[0])
    return found


@pytest.mark.parametrize(
    ("package", "forbidden"),
    [
        ("c2envs", {"c2algos", "c2bench", "torch", "stable_baselines3"}),
        ("c2algos", {"c2envs", "c2bench"}),
    ],
)
def test_layers_import_only_downwards(package, forbidden):
    assert not imported_packages(package) & forbidden


def test_only_the_application_touches_run_directory_files():
    pattern = re.compile(r"designs\.jsonl|config\.json|episodes\.csv|summary\.json|state\.pt")
    offenders = [
        str(path.relative_to(ROOT))
        for package in ("c2envs", "c2algos", "benchmarks")
        for path in (ROOT / package).rglob("*.py")
        if pattern.search(path.read_text())
    ]
    offenders += [
        str(path.relative_to(ROOT))
        for path in (ROOT / "c2bench").rglob("*.py")
        if path.name != "rundir.py"
        and re.search(r"""["'](designs\.jsonl|episodes\.csv)["']""", path.read_text())
    ]
    assert not offenders


PACKAGES = ("c2envs", "c2algos", "c2bench")


@pytest.mark.parametrize("package", PACKAGES)
def test_no_import_circle(package):
    """Each module imports only modules that do not import it back (a package's
    ``__init__``, which gathers its modules, is not counted as a module here)."""
    graph = {}
    for path in (ROOT / package).rglob("*.py"):
        module = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                deps.add(node.module)
            elif isinstance(node, ast.Import):
                deps |= {alias.name for alias in node.names}
        graph[module] = {d for d in deps if d.split(".")[0] in PACKAGES}

    def reaches(start, target, seen=()):
        return any(
            d == target or (d not in seen and reaches(d, target, (*seen, d)))
            for d in graph.get(start, ())
        )

    packages = {m for m in graph if (ROOT / m.replace(".", "/") / "__init__.py").exists()}
    circles = [m for m in graph if m not in packages and reaches(m, m)]
    assert not circles


def test_the_private_sb3_counter_the_trainer_restores_still_counts_updates():
    """The trainer saves and restores SB3's private ``_n_updates`` (TD3's policy-delay clock),
    through c2algos._sb3: pinned SB3 < 3 in pyproject.toml, and this test fails loudly if the
    adapter's names go away (on stock SB3 TD3)."""
    import gymnasium as gym
    from stable_baselines3 import TD3

    from c2algos import _sb3

    model = TD3("MlpPolicy", gym.make("Pendulum-v1"), learning_starts=0, buffer_size=100)
    assert _sb3.last_obs(model) is None  # before learn() resets the env
    model.learn(20)
    assert _sb3.last_obs(model).shape == (1, 3) and _sb3.logger(model) is model.logger
    before = _sb3.n_updates(model)
    model.train(gradient_steps=3, batch_size=8)
    assert _sb3.n_updates(model) == before + 3
    _sb3.set_progress_remaining(model, 0.25)
    assert model._current_progress_remaining == 0.25


# ------------------------------------------------------------------ private names of libraries
# Every private attribute or method of these libraries that our code touches is reached through
# one shim module per library. What is private is read from the libraries themselves: the names
# with one leading underscore that their classes define (methods, class attributes) or set on
# self (instance attributes), found by introspection and in their source's syntax tree.
LIBRARIES = ("stable_baselines3", "gymnasium", "pyswarms")
SHIMS = {"c2algos/_sb3.py", "c2envs/_gymnasium.py", "c2algos/_pyswarms.py"}
CHECKED = ("c2envs", "c2algos", "c2bench", "benchmarks", "docs")


def _private(name):
    return name.startswith("_") and not name.startswith("__")


def _self_stores(tree):
    """The private attributes a syntax tree sets on ``self``."""
    return {
        node.attr
        for node in ast.walk(tree)
        if isinstance(node, ast.Attribute)
        and isinstance(node.ctx, ast.Store)
        and isinstance(node.value, ast.Name)
        and node.value.id == "self"
        and _private(node.attr)
    }


@functools.cache
def private_names_of(cls):
    """The private names one class defines: ``vars(cls)`` and what its methods set on self."""
    names = {name for name in vars(cls) if _private(name)}
    with contextlib.suppress(OSError, TypeError, SyntaxError):
        names |= _self_stores(ast.parse(textwrap.dedent(inspect.getsource(cls))))
    return frozenset(names)


def library_privates(*classes):
    """The private names of the library classes in the MRO of ``classes``."""
    return frozenset().union(
        *(
            private_names_of(base)
            for cls in classes
            for base in cls.__mro__
            if base.__module__.split(".")[0] in LIBRARIES
        )
    )


@functools.cache
def every_library_private():
    """Every private name that a class of the libraries defines or sets on self."""
    names = set()
    for library in LIBRARIES:
        folder = Path(importlib.util.find_spec(library).origin).parent
        for path in folder.rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.ClassDef):
                    names |= _self_stores(node)
                    for item in node.body:
                        if isinstance(item, ast.FunctionDef | ast.AsyncFunctionDef):
                            names.add(item.name)
                        elif isinstance(item, ast.Assign):
                            names |= {t.id for t in item.targets if isinstance(t, ast.Name)}
                        elif isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                            names.add(item.target.id)
    return frozenset(name for name in names if _private(name))


def names_defined(trees):
    """Every name our code defines (functions, classes, variables, imports, self attributes)."""
    names = set()
    for tree in trees:
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                names.add(node.name)
            elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
                names.add(node.id)
            elif isinstance(node, ast.alias):
                names.add(node.asname or node.name)
        names |= _self_stores(tree)
    return names


def private_uses(label, tree, class_privates, foreign):
    """Where ``tree`` touches a library's private name, as ``"label:line: what"``.

    Args:
        label: the file's name in the messages.
        tree: its syntax tree.
        class_privates: for each class of the file (by name), the private names of the library
            classes it inherits (:func:`library_privates`): ``self._x`` / ``super()._x`` and a
            method ``_x`` that overrides one count.
        foreign: the private names that count on any other object (``model._x``,
            ``getattr(env, "_x")``): the libraries' private names that our code does not
            define itself.
    """
    found = []

    def visit(node, privates):
        if isinstance(node, ast.ClassDef):
            privates = class_privates.get(node.name, frozenset())
            found.extend(
                f"{label}:{item.lineno}: overrides {item.name}"
                for item in node.body
                if isinstance(item, ast.FunctionDef | ast.AsyncFunctionDef)
                and item.name in privates
            )
        name = receiver = None
        if isinstance(node, ast.Attribute) and _private(node.attr):
            name, receiver = node.attr, node.value
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in ("getattr", "setattr", "hasattr", "delattr")
            and len(node.args) >= 2
            and isinstance(node.args[1], ast.Constant)
            and isinstance(node.args[1].value, str)
        ):
            name, receiver = node.args[1].value, node.args[0]
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in LIBRARIES:
            found.extend(
                f"{label}:{node.lineno}: imports {node.module}.{alias.name}"
                for alias in node.names
                if _private(alias.name) or any(map(_private, node.module.split(".")))
            )
        if name is not None and _private(name):
            on_self = (isinstance(receiver, ast.Name) and receiver.id in ("self", "cls")) or (
                isinstance(receiver, ast.Call)
                and isinstance(receiver.func, ast.Name)
                and receiver.func.id == "super"
            )
            if name in (privates if on_self else foreign):
                found.append(f"{label}:{node.lineno}: {ast.unparse(node)}")
        for child in ast.iter_child_nodes(node):
            visit(child, privates)

    visit(tree, frozenset())
    return found


def our_classes():
    """Every class of our packages, by (file, name)."""
    classes = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            name = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
            for obj in vars(importlib.import_module(name)).values():
                if inspect.isclass(obj) and obj.__module__ == name:
                    classes[(str(path.relative_to(ROOT)), obj.__name__)] = obj
    return classes


def test_private_library_names_are_used_in_the_shim_modules_only():
    """Outside the shims, no access to a private name of SB3, Gymnasium or pyswarms: not on
    ``self`` where a library class is inherited (a mixin counts with the classes that inherit
    it), not an override of a library's private method, not on any other object."""
    classes = our_classes()
    by_file = {}
    for (path, name), cls in classes.items():
        hosts = [other for other in classes.values() if cls in other.__mro__]
        by_file.setdefault(path, {})[name] = library_privates(*hosts)
    trees = {
        str(path.relative_to(ROOT)): ast.parse(path.read_text())
        for package in CHECKED
        for path in sorted((ROOT / package).rglob("*.py"))
    }
    foreign = every_library_private() - names_defined(trees.values())
    offenders = [
        line
        for path, tree in trees.items()
        if path not in SHIMS
        for line in private_uses(path, tree, by_file.get(path, {}), foreign)
    ]
    assert not offenders
    for shim in SHIMS:  # each says which version it was checked against
        assert re.search(r"[Cc]hecked against \S+ \d+\.\d+", (ROOT / shim).read_text())


def test_the_private_name_check_finds_each_kind_of_use():
    from stable_baselines3 import TD3

    source = textwrap.dedent(
        """
        from stable_baselines3.common.buffers import _private_helper

        class Mine(TD3):
            def _setup_learn(self, *args):
                return super()._setup_learn(*args)

            def train(self):
                self._update_learning_rate([])
                self._own = 1

        def count(model):
            return model._n_updates + getattr(model, "_last_obs") + model._own
        """
    )
    privates = library_privates(TD3)
    assert {"_setup_learn", "_update_learning_rate", "_n_updates"} <= privates
    found = private_uses("x.py", ast.parse(source), {"Mine": privates}, privates - {"_own"})
    assert [line.split(": ", 1)[1] for line in found] == [
        "imports stable_baselines3.common.buffers._private_helper",
        "overrides _setup_learn",
        "super()._setup_learn",
        "self._update_learning_rate",
        "model._n_updates",
        "getattr(model, '_last_obs')",
    ]
    # The same names on a class of ours that inherits no library class are its own.
    assert private_uses("x.py", ast.parse(source), {}, frozenset()) == [found[0]]


IMPORT_AND_COMPARE = """
import logging, os, sys
import matplotlib
matplotlib.use("svg")
import optuna
optuna.logging.set_verbosity(optuna.logging.DEBUG)
logging.getLogger("pyswarms").setLevel(7)
root = list(logging.getLogger().handlers)
import c2envs, c2algos, c2algos.codesign, c2bench, c2bench.cli, c2bench.leaderboard
print(repr((
    optuna.logging.get_verbosity(),
    logging.getLogger("pyswarms").level,
    matplotlib.get_backend(),
    logging.getLogger().handlers == root,
    "LOG_CFG" in os.environ,
    sorted(os.listdir()),
)))
"""


def test_importing_our_packages_changes_no_global_state(tmp_path):
    """Optuna's verbosity, pyswarms' logger, matplotlib's backend and the root logger are as
    the importing program set them, and nothing is written to the working directory."""
    import logging

    import optuna

    result = subprocess.run(
        [sys.executable, "-c", IMPORT_AND_COMPARE],
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        check=True,
    )
    state = ast.literal_eval(result.stdout.strip().splitlines()[-1])
    assert state == (optuna.logging.DEBUG, 7, "svg", True, False, [])
    assert logging.DEBUG == optuna.logging.DEBUG  # the check can tell DEBUG from WARNING


def test_searches_leave_the_logging_of_optuna_and_pyswarms_as_it_was():
    import logging

    import numpy as np
    import optuna

    from c2algos.codesign.search import optuna_search, pso_search

    optuna.logging.set_verbosity(optuna.logging.DEBUG)
    logging.getLogger("pyswarms").setLevel(7)
    try:

        def objective(x):
            return -np.sum(np.atleast_2d(x) ** 2, axis=1)

        optuna_search(
            objective,
            ["a", "b"],
            np.zeros(2),
            np.ones(2),
            sampler="random",
            seed=0,
            n_random=3,
            n_guided=0,
            storage=None,
            study_name="test",
        )
        pso_search(objective, np.zeros(2), np.ones(2), seed=0, n_particles=4, iterations=2)
        assert optuna.logging.get_verbosity() == optuna.logging.DEBUG
        assert logging.getLogger("pyswarms").level == 7
    finally:
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        logging.getLogger("pyswarms").setLevel(logging.NOTSET)


RUN_FILE_NAMES = re.compile(
    r"config\.json|identity\.json|designs\.jsonl|episodes\.csv|optuna\.journal|summary\.json"
    r"|state\.pt|\.sha256|bench\.log|probe\.jsonl|best_individual\.zip|^best_design(\.|$)"
    r"|eval_return\.png|beta\.png|\.lock|\.npz|\.zip|\.tmp|checkpoints|policies|session-"
)


def test_the_run_directory_alone_names_its_files():
    """No string literal outside rundir.py that is a run directory's file name or part of one
    (docstrings and sentences may mention them: a literal with whitespace is prose)."""
    offenders = []
    for package in ("c2bench", "c2algos"):
        for path in (ROOT / package).rglob("*.py"):
            if path.name == "rundir.py":
                continue
            tree = ast.parse(path.read_text())
            docs = {
                id(node.body[0].value)
                for node in ast.walk(tree)
                if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef)
                and node.body
                and isinstance(node.body[0], ast.Expr)
            }
            offenders += [
                f"{path.relative_to(ROOT)}:{node.lineno}: {node.value!r}"
                for node in ast.walk(tree)
                if isinstance(node, ast.Constant)
                and isinstance(node.value, str)
                and id(node) not in docs
                and not re.search(r"\s", node.value)
                and RUN_FILE_NAMES.search(node.value)
            ]
    assert not offenders
