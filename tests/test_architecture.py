"""The layering: c2envs knows nothing of learning, c2algos nothing of c2envs or the application,
and only the application package (c2bench) reads or writes run directories."""

import ast
import re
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


# Private names of SB3 and Gymnasium: reached only through one adapter module per package.
PRIVATE_DEPENDENCY_NAMES = re.compile(
    r"\b(_n_updates|_get_torch_save_params|_last_obs|_logger|_current_progress_remaining"
    r"|_ezpickle_args|_ezpickle_kwargs)\b"
)
ADAPTERS = {"c2algos/_sb3.py", "c2envs/_gymnasium.py"}


def test_private_dependency_apis_are_used_in_one_adapter_module_only():
    offenders = [
        f"{path.relative_to(ROOT)}:{number}: {line.strip()}"
        for package in ("c2envs", "c2algos", "c2bench", "benchmarks")
        for path in sorted((ROOT / package).rglob("*.py"))
        if str(path.relative_to(ROOT)) not in ADAPTERS
        for number, line in enumerate(path.read_text().splitlines(), 1)
        if PRIVATE_DEPENDENCY_NAMES.search(line)
    ]
    assert not offenders
    for adapter in ADAPTERS:  # each says which versions it was checked against
        assert re.search(r"Checked against \S+ \d+\.\d+", (ROOT / adapter).read_text())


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
