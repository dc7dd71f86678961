"""One resumable co-design run in a run directory: :class:`c2algos.codesign.CoDesign` on disk.

:class:`CoDesignRun` holds the directory's lock for the run's life, writes every finished
episode (its transitions, its table row, a checkpoint) and design iteration, and on resume
restores exactly what the newest good checkpoint covers, after checking everything it relies
on (a refused resume changes nothing; a refused start leaves no files). SIGINT and SIGTERM
stop the run at the next safe point (after the episode's checkpoint) and raise
:class:`Interrupted`; the first one says so at once on stderr, and a second one stops the run
at once, wherever it is: the checkpoint protocol survives a kill at any point, so the last
completed checkpoint stays the one a resume continues from. During :meth:`CoDesignRun._finish`
(the plots and ``summary.json``, after the last checkpoint) a first signal lets it complete.
"""

from __future__ import annotations

import shutil
import signal
import sys
import time
import warnings
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import torch

from c2algos.codesign import CoDesign, RunConfig
from c2algos.codesign.loop import check_config
from c2algos.codesign.records import (
    RUN_KEYS,
    DesignRecord,
    EpisodeRecord,
    ProbeRecord,
    SummaryRecord,
)
from c2algos.codesign.trainer import Chunk
from c2bench.history import add_design, rebuild_history
from c2bench.run_plots import plot_beta, plot_designs
from c2bench.run_settings import RunSettings
from c2bench.rundir import (
    RunDataError,
    RunDirectory,
    chain_sha256,
    is_run_folder,
)


class Interrupted(Exception):
    """The run stopped on a signal after checkpointing; ``--resume`` continues it."""


class _StopNow(BaseException):
    """A second SIGINT/SIGTERM: raised by the handler wherever the run is (a BaseException,
    so that no ``except Exception`` on the way swallows it)."""


class CoDesignRun:
    """A co-design run writing into ``out_dir`` (layout: :mod:`c2bench.rundir`).

    Args:
        config: the run's config, with its profile's labels (a bare
            :class:`~c2algos.codesign.RunConfig` is labelled ``"custom"``).
        out_dir: the run directory.
        resume: continue the run already in ``out_dir``.
        progress: show a progress bar.
        overwrite: a fresh start may replace the run already in ``out_dir`` (its files only;
            refused where the folder holds anything else).

    Raises:
        ValueError: invalid config, env, designs or device (nothing is written),
            ``out_dir`` is an empty string, holds another run's config, or lies inside
            another run's folder.
        FileExistsError: a fresh start (``resume`` false) into a folder that holds a run
            (without ``overwrite``) or anything a run does not write: a fresh run starts only
            in a new or empty folder, or one holding only a run's own files.
        FileNotFoundError: ``resume`` without a run in ``out_dir``.
        RunLockedError: another process runs ``out_dir``.
        RunDataError: the directory is damaged beyond what a checkpoint can restore, its
            checkpoint belongs to another run, or one of its paths leads outside it (nothing
            is changed).
    """

    def __init__(
        self,
        config: RunSettings | RunConfig,
        out_dir: Path | str,
        resume: bool = False,
        progress: bool = True,
        overwrite: bool = False,
    ) -> None:
        self.settings = RunSettings.of(config)
        config = self.settings.config
        if isinstance(out_dir, str) and not out_dir.strip():
            raise ValueError(
                f"out_dir = {out_dir!r} is empty (an unset variable?): name the run directory"
            )
        if overwrite and resume:
            raise ValueError("overwrite (--overwrite) and resume (--resume) exclude each other")
        self.dir = RunDirectory(out_dir)
        self._overwrite = overwrite
        self._check_presence(resume)
        # Before anything is written: method, env, designs, device, checked once for the run.
        self._checked = check_config(config)
        self._stack = ExitStack()
        # The loop closes the env too; closing twice is harmless.
        self._stack.callback(self._checked.env.close)
        self.config = config
        self.show_progress = progress
        self._stop_signal: int | None = None
        self._stopping = self._finishing = False
        self._refused = False
        self._stop_after: int | None = None
        self.checkpoint_s = 0.0
        self._bar = None
        try:
            self._open(resume, new_folder=not self.dir.root.exists())
        except BaseException as err:
            # An error refuses the start; a kill (SystemExit, Ctrl-C) leaves a resumable run.
            self._refused = isinstance(err, Exception)
            self._stack.close()
            raise

    def _check_presence(self, resume: bool) -> None:
        root = self.dir.root
        if root.exists() and not root.is_dir():
            raise FileExistsError(f"{root} is a file, not a folder: choose another --out")
        if resume and not self.dir.exists():
            hint = ""
            if root.is_dir() and not self.dir.foreign_entries():
                hint = (
                    "; it holds only what a start stopped before writing config.json left "
                    "behind: start the run there again without --resume"
                )
            raise FileNotFoundError(f"{root} holds no run to resume (no config.json){hint}")
        if resume:
            return
        outer = next((p for p in root.resolve().parents if is_run_folder(p)), None)
        if outer is not None:
            raise ValueError(
                f"{root} is inside the run folder {outer}: a run folder holds one run (and "
                "c2 bench report reads it as one): choose an --out outside it"
            )
        if self.dir.exists() and not self._overwrite:
            raise FileExistsError(
                f"{root} already holds a run; pass --resume to continue it, --overwrite to "
                "replace it, or choose another --out"
            )
        foreign = self.dir.foreign_entries()
        if foreign:
            names = [f"{p}/" if (root / p).is_dir() else str(p) for p in foreign]
            runs = [str(p) for p in foreign if is_run_folder(root / p)]
            shown = ", ".join(names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")
            what = f" (the run folders {', '.join(runs)})" if runs else ""
            raise FileExistsError(
                f"{root} holds files that are not a run's ({shown}){what}; a run starts only "
                "in a new or empty folder, and never deletes what it did not write: choose "
                "another --out"
            )

    def _remove_if_refused(self) -> None:
        """A start refused after its folder was made leaves no folder behind."""
        if self._refused:
            shutil.rmtree(self.dir.root, ignore_errors=True)

    def _open(self, resume: bool, new_folder: bool) -> None:
        self._stack.enter_context(self.dir.lock())
        if new_folder and not resume:
            self._stack.callback(self._remove_if_refused)  # runs before the lock is released
        self._check_presence(resume)  # again, now that no other process can start it
        self.dir.check_contained()
        # Every check reads only; the directory changes after the last one passed.
        if resume:
            self._check_saved_config()
        # The run's one loop: no files yet (its logs and study storage come below), and a
        # fresh state the checkpoint's tensor shapes are checked against.
        self.codesign = CoDesign(self._checked)
        self._stack.callback(self.codesign.close)
        loaded = self._verified_checkpoint() if resume else None
        if not resume and self._overwrite and self.dir.exists():
            self.dir.remove_run()  # checked above: the folder holds the run's files only
        if loaded is None:  # nothing to resume from: forget any partial results first
            # A fresh run never continues a checkpoint: one left in a directory without a
            # config.json (deleted, or written by a dying process) belongs to an unknown run.
            self.dir.start_over()
        else:  # a torn last line (a write cut short) would make every resume fail
            repaired = self.dir.repair_study()
            if repaired:
                warnings.warn(repaired, stacklevel=3)
        self.codesign.trainer.set_log_dir(self.dir.log_dir())
        self.codesign.study_storage = self.dir.study_storage()
        if not resume:
            self.dir.create(self.settings.to_dict(), torch_threads=torch.get_num_threads())
        if loaded is None:
            self.coverage: dict[str, Any] = self.dir.new_coverage()
            self._checkpoint()
        else:
            state, self.coverage, warning = loaded
            if warning:
                warnings.warn(f"{self.dir.root}: {warning}", stacklevel=2)
            started, now = self.dir.torch_threads(), torch.get_num_threads()
            if started is not None and started != now:
                warnings.warn(
                    f"{self.dir.root}: the run started with {started} torch threads and "
                    f"resumes with {now}: its floats, and so its later designs, may differ "
                    f"from an uninterrupted run's (c2 run --resume --threads {started} "
                    "reproduces it)",
                    stacklevel=2,
                )
            self.dir.restore(self.coverage)
            self.dir.complete_coverage(self.coverage)  # a checkpoint from before the hashes
            self.codesign.load_state_dict(state, self.dir.load_chunks(self.coverage["chunks"]))
            best = self.codesign.progress.best
            if best is not None:
                self.dir.restore_best_policy(best["iteration"])
        cfg, space = self.config, self.codesign.space
        self.bounds = {
            name: (float(lo), float(hi))
            for name, lo, hi in zip(self.codesign.names, space.low, space.high, strict=True)
        }
        identity = {**{k: getattr(cfg, k) for k in RUN_KEYS}, "profile": self.settings.profile}
        designs = self.dir.read_designs()
        try:
            self.history = rebuild_history(self.dir.study_storage(), identity, self.bounds, designs)
        except RunDataError:
            raise
        except Exception as err:  # noqa: BLE001 - Optuna reading a damaged journal
            raise RunDataError(
                f"{self.dir.study}: unreadable ({type(err).__name__}: {err}); it holds only "
                "the studies for optuna-dashboard: move it away and start again"
            ) from None

    def _check_saved_config(self) -> None:
        """Refuse a resume under another run's config; the run keeps its saved labels.

        Raises:
            ValueError: the directory holds another run's config.
        """
        # A key added since that run began counts as what that run did (RunConfig.from_saved).
        # The labels (profile, description) say where the values came from, not what runs: a
        # run resumes under any label, and keeps its own.
        saved = RunSettings.from_saved(self.dir.read_config())
        theirs, mine = saved.config.to_dict(), self.config.to_dict()
        differing = sorted(
            k for k in set(mine) | set(theirs) if k != "device" and mine.get(k) != theirs.get(k)
        )
        if differing:
            raise ValueError(
                f"{self.dir.root} holds another run's config (differs in {differing}); "
                "it is not overwritten: choose another --out"
            )
        self.settings = RunSettings(self.config, saved.profile, saved.description)

    def _verified_checkpoint(self) -> tuple[dict[str, Any], dict[str, Any], str | None] | None:
        """The checkpoint to resume from, with every check done and nothing changed yet: the
        checkpoint's hash and identity, the tables, chunks and policies it covers, and the
        shapes of its tensors against the fresh state of this run's loop (``self.codesign``,
        not yet loaded).

        Raises:
            RunDataError: naming what fails.
        """
        loaded = self.dir.load_checkpoint()
        if loaded is None:
            return None
        state, coverage, _ = loaded
        self.dir.verify_coverage(coverage)
        mismatch = _shape_mismatch(self.codesign.state_dict(), state, "state")
        if mismatch:
            raise RunDataError(
                f"{self.dir.checkpoint}: {mismatch}: it was not written by a run of this "
                f"config ({self.config.env_id}, {self.config.method}); nothing was changed"
            )
        return loaded

    # ------------------------------------------------------------------ callback
    def on_episode(self, row: EpisodeRecord, chunk: Chunk) -> None:
        name = self.dir.chunk_path(row.iteration, row.episode).name
        self.coverage["chunks"][name] = self.dir.save_chunk(row.iteration, row.episode, chunk)
        self._chain(self.dir.episodes, self.dir.append_episode(row))
        self.coverage["episode_rows"] += 1
        self._checkpoint()
        if self._bar is not None:
            self._bar.update(1)

    def on_design(self, record: DesignRecord, is_best: bool) -> None:
        record.timing_s["checkpointing"] = self.checkpoint_s
        self.checkpoint_s = 0.0
        record.policy = self.dir.save_policy(
            record.iteration, self.codesign.trainer.individual.save, is_best
        )
        record.policy_class = _qualified_name(type(self.codesign.trainer.individual))
        self.dir.cover_policy(self.coverage, record.policy)
        self._chain(self.dir.designs, self.dir.append_design(record))
        self.coverage["design_rows"] += 1
        add_design(self.history, self.bounds, record)
        self._checkpoint()
        from c2bench.live import after_design  # the run's figures and scalars, live

        after_design(self, record)
        if self._bar is not None:
            pop, surrogate = record.eval_return_population, record.surrogate
            self._bar.write(
                f"iteration {record.iteration} ({record.source}): eval return "
                f"{record.eval_return:.1f}"
                + ("" if pop is None else f", population {pop:.1f}")
                + ("" if surrogate is None else f", surrogate {surrogate:.4g}")
            )

    def on_probe(self, record: ProbeRecord) -> None:
        # Before its design row: a resume truncates probe.jsonl to the rows designs.jsonl has.
        self._chain(self.dir.probe, self.dir.append_probe(record))

    def _chain(self, table: Path, lines: list[str]) -> None:
        """Grow the table's hash in the coverage by the lines just appended."""
        digests = self.coverage["sha256"]
        digests[table.name] = chain_sha256(lines, digests[table.name])

    def should_stop(self) -> bool:
        if self._stop_signal is not None:
            return True
        return self._stop_after is not None and self.codesign.progress.iteration >= self._stop_after

    def _checkpoint(self) -> None:
        start = time.perf_counter()
        self.dir.save_checkpoint(self.codesign.state_dict(), self.coverage)
        self.checkpoint_s += time.perf_counter() - start

    # ------------------------------------------------------------------ running
    def _on_signal(self, signum: int, frame: Any) -> None:
        if self._stopping:
            return  # stopping already: the cleanup on the way out is not interrupted
        name = signal.Signals(signum).name
        if self._stop_signal is None:
            self._stop_signal = signum
            what = (
                "writing the summary"
                if self._finishing
                else "finishing this episode, then saving a checkpoint"
            )
            print(
                f"\nc2: {name}: {what}; Ctrl-C again to stop now, from the last checkpoint",
                file=sys.stderr,
                flush=True,
            )
            return
        self._stopping = True
        raise _StopNow(name)

    def run(self) -> SummaryRecord:
        """Run (or continue) to the end and return the summary.

        Raises:
            Interrupted: SIGINT or SIGTERM arrived; the run stopped at a checkpoint (the
                first signal: after the episode's; a second: at once, from the last one).
        """
        summary = self._run()
        assert summary is not None  # no stop_after: the run ran to its end
        return summary

    def run_until(self, iterations: int) -> None:
        """Run (or continue) the first ``iterations`` design iterations and stop at the
        checkpoint written after the last one's design row (where a sweep branches a shared
        initial-design phase: :mod:`c2bench.leaderboard.prefixes`); the lock is released and
        the directory is an ordinary partial run, which ``--resume`` continues.

        Raises:
            ValueError: ``iterations`` is not in ``[0, design_iterations)``, or the run is
                already past that point (nothing is changed).
            Interrupted: as :meth:`run`.
        """
        last = self.config.design_iterations
        if not isinstance(iterations, int) or not 0 <= iterations < last:
            self._stack.close()
            raise ValueError(f"iterations = {iterations!r} must be an int in [0, {last})")
        p = self.codesign.progress
        if p.iteration > iterations or (p.iteration == iterations and p.design is not None):
            self._stack.close()
            raise ValueError(
                f"{self.dir.root} is past design iteration {iterations} (at iteration "
                f"{p.iteration}, episode {p.episode}): it cannot stop there"
            )
        if p.iteration == iterations:  # there already: nothing to run
            self._stack.close()
            return
        self._stop_after = iterations
        self._run()

    def _run(self) -> SummaryRecord | None:
        """:meth:`run`, or ``None`` where ``_stop_after`` stopped it."""
        from tqdm.auto import tqdm

        with self._stack:
            previous = {
                s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)
            }
            try:
                with tqdm(
                    total=self.codesign.total_episodes,
                    initial=self.codesign.done_episodes,
                    disable=not self.show_progress,
                    unit="ep",
                ) as self._bar:
                    finished = self.codesign.run(self)
                self._bar = None
                if not finished and self._stop_signal is None:
                    return None  # stop_after: stopped at its design row's checkpoint
                if not finished:
                    raise Interrupted(signal.Signals(self._stop_signal).name)
                self._finishing = True  # a first signal now lets the summary be written
                return self._finish()
            except _StopNow as stop:
                self._stopping = True
                raise Interrupted(
                    f"{stop}, twice: stopped at once, from the last checkpoint"
                ) from None
            finally:
                self._stopping = True
                self._bar = None
                for s, handler in previous.items():
                    signal.signal(s, handler)

    def _finish(self) -> SummaryRecord:
        codesign, best = self.codesign, self.codesign.progress.best
        unwrapped = codesign.env.unwrapped
        unwrapped.set_morph(best["morph"])
        suffix = getattr(unwrapped, "design_file_suffix", ".xml")
        design_file = self.dir.best_design_path(suffix)
        exported = unwrapped.export_design(design_file)
        exported.pop("path", None)  # absolute; the file is best_design_file in the run dir
        title = f"{self.config.method} on {self.config.env_id}"
        plot_designs(self.dir.read_designs(), self.dir.plot, title=title)
        plot_beta(self.dir.read_episodes(), self.dir.beta_plot, title=title)
        # As config.json: the precision the networks ran in, where it is not the requested
        # one (bf16 on a CPU without bf16 runs in fp32); this process's, which finished it.
        effective = self.settings.effective_precision()
        summary = SummaryRecord(
            status="complete",
            **{k: getattr(self.config, k) for k in RUN_KEYS},
            profile=self.settings.profile,
            best=best,
            best_design_file=design_file.name,
            best_design_export=exported,
            individual_class=type(codesign.trainer.individual).__name__,
            policy_class=_qualified_name(type(codesign.trainer.individual)),
            best_policy=self.dir.best_policy.name,
            env_steps=codesign.progress.env_steps,
            integrity=self.dir.integrity(self.coverage),
            precision=self.config.precision,
            precision_effective=None if effective == self.config.precision else effective,
        )
        self.dir.write_summary(summary)
        return summary


def _shape_mismatch(expected: Any, found: Any, where: str) -> str | None:
    """The first tensor of ``found`` whose shape differs from the one at the same place in
    ``expected`` (a fresh state of this config), or ``None``. Entries present in only one
    are skipped: a state fills in as it runs (optimiser moments, histories)."""
    import torch as th

    if isinstance(expected, th.Tensor):
        if not isinstance(found, th.Tensor):
            return f"{where} is not a tensor"
        if found.shape != expected.shape:
            return f"{where} has shape {tuple(found.shape)}, this run's {tuple(expected.shape)}"
        return None
    if isinstance(expected, dict) and isinstance(found, dict):
        pairs = [(expected[k], found[k], f"{where}.{k}") for k in expected if k in found]
    elif isinstance(expected, list | tuple) and isinstance(found, list | tuple):
        pairs = [
            (e, f, f"{where}[{i}]") for i, (e, f) in enumerate(zip(expected, found, strict=False))
        ]
    else:
        return None
    for e, f, w in pairs:
        problem = _shape_mismatch(e, f, w)
        if problem:
            return problem
    return None


def _qualified_name(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def run_codesign(
    config: RunSettings | RunConfig,
    out_dir: Path | str,
    resume: bool = False,
    progress: bool = True,
    overwrite: bool = False,
    threads: int | None = 1,
) -> SummaryRecord:
    """Run a co-design experiment to completion in ``out_dir``; see :class:`CoDesignRun`.
    ``threads``: torch's intra-op threads during the run, as ``c2 run --threads`` (``None``:
    the caller's), the caller's count restored after (:mod:`c2bench.threads`)."""
    from c2bench.threads import torch_threads

    with torch_threads(threads):
        run = CoDesignRun(config, out_dir, resume=resume, progress=progress, overwrite=overwrite)
        return run.run()


__all__ = ["CoDesignRun", "Interrupted", "RunDataError", "run_codesign"]
