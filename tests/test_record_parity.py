"""The records a run writes match the committed reference (benchmarks/record_parity.py).

A refactor or speed-up must leave every number a run writes unchanged. The reference holds for
the kind of CPU that wrote it (floating-point kernels differ between AVX2 and AVX-512), so on
another kind the test is skipped with the command that makes one. The suite compares the
methods that cover every learner and search (adaptive-BC TD3 + TD3+BC + GP-UCB, SAC + PSO,
TD3 + PSO, random designs); ``python benchmarks/record_parity.py`` compares all of them.
"""

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "record_parity.py"
spec = importlib.util.spec_from_file_location("record_parity", SCRIPT)
record_parity = importlib.util.module_from_spec(spec)
spec.loader.exec_module(record_parity)

REFERENCE = record_parity.REFERENCE_ROOT / record_parity.cpu_key()
CASES = [
    ("C2HalfCheetah-v0", "c2"),
    ("C2HalfCheetah-v0", "coadapt_sp"),
    ("C2HalfCheetah-v0", "coadapt_tp"),
    ("C2HalfCheetah-v0", "random"),
]


@pytest.mark.skipif(
    not REFERENCE.exists(),
    reason=f"no record reference for this CPU ({REFERENCE.name}): "
    "python benchmarks/record_parity.py --write makes one",
)
@pytest.mark.parametrize(("env_id", "method"), CASES)
def test_records_match_the_reference(env_id, method, tmp_path):
    records = record_parity.run_case(env_id, method, tmp_path / "run")
    folder = REFERENCE / env_id / method
    for name in record_parity.RECORD_FILES:
        assert records.get(name) == (folder / name).read_text(), f"{env_id}/{method}: {name}"


def test_timings_are_the_only_thing_normalised_away():
    designs, episodes, _ = record_parity.RECORD_FILES
    line = '{"iteration": 0, "eval_return": 1.5, "timing_s": {"a": 1}, "wall_time_s": 2}\n'
    assert record_parity.normalised(designs, line) == '{"eval_return": 1.5, "iteration": 0}\n'
    csv = "iteration,episode,return\n0,0,1.25\n"
    assert record_parity.normalised(episodes, csv) == csv
