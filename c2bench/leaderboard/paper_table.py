"""The paper's Table "Morphology optimization results", as data.

Transcribed from ``c2-paper.tex`` (tests/test_leaderboard.py re-parses the LaTeX, when the
paper is present beside the repository, and checks every number). Each row gives, for the
design chosen at design iterations #2, #4, ..., #20, the evaluation return as mean and
standard deviation (the paper does not say over how many seeds), and the row's "Mean" (the
mean of its ten cells). The paper prints a p-value between consecutive rows, for the pairs in
:data:`PAPER_COMPARISONS`; they are reproduced to every printed digit by a Student
(equal-variance) t-test on the ten cell means of the two rows,
``scipy.stats.ttest_ind(row_a.means, row_b.means)`` (checked in the tests), i.e. the paper
treats the ten design iterations as independent samples.

Env ids and method names are this project's: the paper's "HalfCheetah", "Ant" and
"Four-legged robot" are ``C2HalfCheetah-v0``, ``C2Ant-v0`` and ``C2Quadruped-v0``; its
"Proposed method" is ``c2`` and "Random Sampling" is ``random``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PaperRow:
    """One method's row of the paper's table."""

    means: tuple[float, ...]
    stds: tuple[float, ...]
    mean: float


PAPER_ITERATIONS: tuple[int, ...] = tuple(range(2, 21, 2))
"""The table's columns: design iterations #2, #4, ..., #20 (1-based)."""

PAPER_ENV_NAMES: dict[str, str] = {
    "C2HalfCheetah-v0": "HalfCheetah",
    "C2Ant-v0": "Ant",
    "C2Quadruped-v0": "Four-legged robot",
}

PAPER_METHOD_NAMES: dict[str, str] = {
    "coadapt_sp": "Coadapt_SP",
    "coadapt_tp": "Coadapt_TP",
    "coadapt_tb": "Coadapt_TB",
    "c2": "Proposed method",
    "random": "Random Sampling",
}

PAPER_COMPARISONS: tuple[tuple[str, str], ...] = (
    ("coadapt_sp", "coadapt_tp"),
    ("coadapt_tp", "coadapt_tb"),
    ("coadapt_tb", "c2"),
    ("c2", "random"),
)
"""The pairs the paper tests (consecutive rows of its table)."""

# One row per method: the ten cells' means, their standard deviations, the row's Mean.
# fmt: off
PAPER_TABLE: dict[str, dict[str, PaperRow]] = {
    "C2HalfCheetah-v0": {
        "coadapt_sp": PaperRow(
            means=(5924.76, 5655.03, 5812.25, 7015.14, 6728.55, 7170.83, 7287.99, 7369.74, 7626.74, 7614.88),
            stds=(374.5, 644.03, 1260.22, 339.66, 172.12, 107.02, 139.61, 30.23, 419.68, 192.26),
            mean=6820.6,
        ),
        "coadapt_tp": PaperRow(
            means=(7178.99, 7129.19, 7436.12, 7433.26, 6778.18, 6910.45, 7347.12, 7285.93, 6977.98, 7071.89),
            stds=(629.97, 706.58, 433.62, 322.11, 103.72, 442.8, 372.43, 44.24, 353.95, 414.43),
            mean=7154.92,
        ),
        "coadapt_tb": PaperRow(
            means=(6930.2, 7738.43, 8122.24, 8235.96, 8021.7, 7980.29, 7676.38, 7433.61, 7681.02, 7545.66),
            stds=(394.19, 960.86, 614.25, 343.09, 257.36, 58.02, 142.35, 207.37, 422.12, 131.21),
            mean=7736.55,
        ),
        "c2": PaperRow(
            means=(7144.15, 7524.32, 8341.74, 9129.2, 9133.28, 9231.53, 9294.37, 9373.68, 9115.31, 9127.19),
            stds=(227.66, 261.51, 405.17, 433.11, 385.74, 517.56, 521.32, 420.81, 495.18, 484.34),
            mean=8741.48,
        ),
        "random": PaperRow(
            means=(4238.71, 4838.95, 5100.78, 4148.0, 4400.39, 4567.07, 4585.07, 4458.3, 4504.45, 4756.85),
            stds=(369.64, 190.7, 1062.57, 660.25, 101.54, 584.55, 66.55, 1190.42, 722.85, 1027.57),
            mean=4559.86,
        ),
    },
    "C2Ant-v0": {
        "coadapt_sp": PaperRow(
            means=(3148.73, 3116.11, 3810.01, 4178.09, 4170.36, 4400.92, 4249.47, 3933.58, 3713.71, 2938.52),
            stds=(319.88, 528.07, 237.98, 356.03, 347.52, 365.0, 405.0, 259.84, 225.22, 679.3),
            mean=3765.95,
        ),
        "coadapt_tp": PaperRow(
            means=(3507.22, 3678.96, 3761.81, 3565.2, 3914.69, 4165.95, 4018.89, 4144.58, 4033.96, 3844.03),
            stds=(238.45, 227.16, 287.83, 225.75, 330.73, 202.42, 316.82, 180.11, 282.52, 175.74),
            mean=3863.53,
        ),
        "coadapt_tb": PaperRow(
            means=(3243.3, 3741.11, 4046.61, 3964.59, 4260.58, 4082.87, 4108.96, 3883.07, 3905.95, 3585.5),
            stds=(347.53, 276.01, 218.76, 44.86, 289.96, 321.4, 353.13, 381.47, 463.52, 358.13),
            mean=3882.25,
        ),
        "c2": PaperRow(
            means=(4200.89, 4496.12, 4675.72, 4733.33, 4984.87, 4846.29, 4936.87, 5057.18, 5001.5, 5094.02),
            stds=(429.03, 116.18, 226.38, 318.72, 322.91, 271.03, 195.32, 51.42, 185.93, 163.47),
            mean=4802.68,
        ),
        "random": PaperRow(
            means=(2832.19, 2349.64, 2972.7, 3003.18, 3368.03, 3322.97, 3342.69, 2810.71, 2871.9, 3089.62),
            stds=(193.83, 201.47, 193.05, 51.14, 240.22, 175.37, 37.4, 137.81, 173.53, 222.96),
            mean=2996.36,
        ),
    },
    "C2Quadruped-v0": {
        "coadapt_sp": PaperRow(
            means=(5387.32, 6191.51, 6101.63, 6527.56, 6747.27, 6964.32, 6292.54, 6116.06, 6162.8, 4808.85),
            stds=(1190.59, 708.47, 544.73, 478.78, 673.71, 212.86, 543.68, 501.15, 624.79, 2522.27),
            mean=6129.98,
        ),
        "coadapt_tp": PaperRow(
            means=(6097.78, 6627.54, 6172.61, 6074.53, 6545.82, 6237.02, 6492.5, 5827.08, 6184.13, 6470.44),
            stds=(367.85, 138.04, 862.58, 1162.6, 487.69, 722.41, 464.2, 1223.99, 932.55, 415.83),
            mean=6272.94,
        ),
        "coadapt_tb": PaperRow(
            means=(6461.69, 6572.23, 6452.36, 6669.88, 6640.23, 6337.23, 6682.14, 6872.21, 6772.9, 6994.41),
            stds=(190.38, 434.52, 234.14, 330.47, 380.55, 263.05, 395.27, 329.48, 218.83, 208.39),
            mean=6645.53,
        ),
        "c2": PaperRow(
            means=(7496.97, 7841.4, 8055.03, 8103.69, 8103.93, 8264.59, 8396.84, 8525.23, 8273.15, 8640.0),
            stds=(549.98, 332.96, 660.95, 398.92, 155.72, 318.35, 88.05, 252.8, 163.17, 169.7),
            mean=8170.09,
        ),
        "random": PaperRow(
            means=(3303.81, 4109.96, 2247.02, 4334.36, 4808.8, 2795.1, 4048.07, 2440.1, 4390.83, 4680.92),
            stds=(1885.33, 2447.13, 589.59, 2581.22, 2136.08, 1872.26, 1153.41, 1668.91, 1777.4, 2524.79),
            mean=3715.9,
        ),
    },
}
# fmt: on

PAPER_P_VALUES: dict[str, dict[tuple[str, str], float]] = {
    "C2HalfCheetah-v0": dict(
        zip(PAPER_COMPARISONS, (0.1968, 0.00061399, 0.0020961, 6.5502e-12), strict=True)
    ),
    "C2Ant-v0": dict(zip(PAPER_COMPARISONS, (0.5982, 0.8766, 1.2397e-06, 6.5943e-11), strict=True)),
    "C2Quadruped-v0": dict(
        zip(PAPER_COMPARISONS, (0.5135, 0.0018359, 3.0324e-10, 3.7904e-11), strict=True)
    ),
}

PAPER_BUDGET = (
    "20 design iterations per run (the table shows #2, #4, ..., #20); low-level training "
    'with "the number of epochs set to 300" (the paper\'s words; the reference schedule it '
    "builds on, Coadaptation, trains 300 episodes on each initial design and 100 on each later "
    "one); episodes of 1000 steps; one GTX 2080 Ti GPU; the number of seeds behind the table's "
    "+- is not stated (its learning-curve figures use 3 and 5 runs)."
)


def paper_ordering(env_id: str) -> list[str]:
    """The paper's methods on ``env_id`` from best to worst by the table's "Mean" column."""
    rows = PAPER_TABLE.get(env_id, {})
    return sorted(rows, key=lambda method: rows[method].mean, reverse=True)


@dataclass(frozen=True)
class PaperAblation:
    """One of the paper's ablation figures: what it compares and what the paper says of it.

    The figures plot the return of each training episode ("low-level episode") on a fixed
    sequence of hand-set designs, one panel per design, mean and std over seeds.
    """

    title: str
    figure: str  # the figure's \\label in the paper
    labels: dict[str, str]  # method -> the paper's legend entry, in the legend's order
    claims: tuple[tuple[str, str], ...]  # (a, b): the paper says a's returns exceed b's
    quantity: str  # "population": the population policy's returns; "individual": the individual's
    skip_first_design: bool  # the paper leaves the sequence's first design out of its reading
    text: str  # the paper's reading of its figure


PAPER_ABLATIONS: dict[str, PaperAblation] = {
    "population": PaperAblation(
        title="Policy-constraint method analysis: the population network trained by TD3+BC, "
        "BCQ or TD3 (individual: TD3, not initialized from the population)",
        figure="offline",
        labels={
            "c2_no_copy": "Population-TD3BC",
            "c2_pop_bcq": "Population-BCQ",
            "c2_pop_td3": "Population-TD3",
        },
        claims=(
            ("c2_no_copy", "c2_pop_td3"),
            ("c2_no_copy", "c2_pop_bcq"),
            ("c2_pop_td3", "c2_pop_bcq"),
        ),
        quantity="population",
        skip_first_design=True,
        text="on the first design the individual is best (all networks saw the same data); "
        "on the later designs Population-TD3BC's returns approach the individual's and even "
        "pass them, and Population-BCQ's are below Population-TD3's",
    ),
    "initialisation": PaperAblation(
        title="Adaptive behavior cloning term analysis: how the individual network starts "
        "each design",
        figure="transfer",
        labels={
            "c2_no_copy": "No Copy",
            "c2_direct_copy": "Direct Copy",
            "c2_fixed_bc": "Fixed Term",
            "c2": "Adaptive Term",
        },
        claims=(("c2", "c2_fixed_bc"), ("c2", "c2_direct_copy"), ("c2", "c2_no_copy")),
        quantity="individual",
        skip_first_design=True,
        text="the first design is left out (nothing is copied into it); No Copy starts each "
        "design lowest, Direct Copy not much higher, Fixed and Adaptive Term start high, and "
        "Adaptive Term ends with higher returns than the other three",
    ),
    "networks": PaperAblation(
        title="Dual network vs single network (four quadruped designs)",
        figure="single_vs_dual",
        labels={"c2_single": "Single network", "c2": "Dual network"},
        claims=(("c2", "c2_single"),),
        quantity="individual",
        skip_first_design=False,
        text="the dual network's individual gets higher returns than the single network on "
        "every design",
    ),
}
"""The paper's three ablation figures, keyed by the experiment file's ``ablation`` value."""
