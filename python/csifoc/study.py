"""Monte Carlo studies of a scenario, distributed over a Dask cluster.

``python -m csifoc.study SCENARIO.toml [--scheduler ADDRESS] [--workers N] [--runs N]
[--out DIR] [--fmu-dir DIR] [--quiet]`` runs the study of a scenario file that carries a
``[study]`` table: one co-simulation per parameter draw, each judged against the table's
pass criteria, and the results (runs.csv, summary.json, figures, the worst runs as
scenario files) in ``target/study/<name>/`` or ``--out DIR``.

Everything about the study itself is Rust, in ``csifoc._native``: reading and checking
the ``[study]`` table (``study_plan``: every mistake is reported as ``file:line:`` before
any run), drawing the parameters from the seed, running and judging one draw
(``study_case``), and writing the results (``write_study``). This module owns only the
execution:

* the cluster: by default a :class:`distributed.LocalCluster` of one single-threaded
  worker process per core (``--workers N`` to choose), started after the plan and shut
  down at the end, also on errors and Ctrl-C (its workers ignore Ctrl-C and leave the
  shutdown to this process; a Ctrl-C in the second the cluster takes to start is lost);
  or, with ``--scheduler ADDRESS``, an existing cluster, which is left running (its
  workers need this package installed, the same version: the FMUs travel with the
  tasks, the code does not);
* the FMU archives, sent to the workers without a shared file system: each archive is
  one pure task ``csifoc-fmu-<sha256>`` holding its bytes (the scheduler can recompute it
  when the worker holding it dies), every run depends on it, and a worker writes the
  bytes once to its own content-addressed cache
  ``<tempdir>/csifoc-fmu-cache/<sha256>/<file name>`` (:func:`fmu_cache_dir`);
* one task per group of consecutive runs (:func:`runs_per_task`: 1 for a small study, up
  to 20, so that the scheduler's few milliseconds per task are spread over seconds of
  simulation), with a key fixed by the study and the runs' indices; a run whose
  simulation fails (``SimulationError``) or raises, and the runs of a task Dask gives up
  on (``KilledWorker`` after repeated worker deaths, ...), are recorded as ``{"index": i,
  "error": ...}`` (failures are results, never lost); a worker that dies mid-study costs
  nothing but time, Dask runs its tasks again elsewhere;
* the progress bar on stderr (runs done, failures so far, time left);
* handing the records to ``write_study`` in the order of their index, so that the
  results do not depend on the number of workers or the order in which runs finish.

From Python: :func:`run_study` (and :func:`plan_study`); from the shell: :func:`main`.
Exit codes of the command: 0 when the study ran (failed runs included), 2 for a bad
scenario or study table, 1 for anything else (no scheduler at the address, ...).
"""

from __future__ import annotations

import argparse
import atexit
import hashlib
import json
import logging
import os
import signal
import sys
import tempfile
import threading
import time
from contextlib import contextmanager, suppress
from os import PathLike, fspath
from pathlib import Path
from typing import Any, Callable, Iterator, TextIO

from . import _native
from ._native import SimulationError

__all__ = ["Progress", "SimulationError", "StudyError", "cached_fmu", "fmu_cache_dir", "main", "plan_study",
           "run_study"]

#: how long to wait for a scheduler given by ``--scheduler`` to answer [s]
CONNECT_TIMEOUT_S = 10

#: preloaded by the local cluster's worker processes: Ctrl-C goes to the whole process
#: group, and the workers leave it to this process, which shuts the cluster down
_WORKER_IGNORES_SIGINT = """
import signal, threading
if threading.current_thread() is threading.main_thread():
    signal.signal(signal.SIGINT, signal.SIG_IGN)
"""


class StudyError(RuntimeError):
    """The study could not be executed (no scheduler at the address, a run cancelled by
    someone else, an FMU archive that arrived damaged, ...). Not raised for failed runs:
    those are results."""


# ------------------------------------------------------------------------------------
# What runs on the workers


def fmu_cache_dir() -> Path:
    """The folder of this machine's FMU cache: ``<tempdir>/csifoc-fmu-cache``."""
    return Path(tempfile.gettempdir()) / "csifoc-fmu-cache"


#: (sha256, file name) -> path of a cached archive whose content was checked by this process
_CHECKED: dict[tuple[str, str], str] = {}


def _sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def cached_fmu(sha256: str, name: str, data: bytes) -> str:
    """The path of the FMU archive ``data`` (SHA-256 ``sha256``) in this machine's cache,
    ``<tempdir>/csifoc-fmu-cache/<sha256>/<name>``, written there first if it is not there
    yet (a temporary file in the same folder, then renamed: a process never sees half a
    file). Raises :class:`StudyError` when ``data`` does not have that SHA-256."""
    key = (sha256, name)
    known = _CHECKED.get(key)
    if known is not None and os.path.isfile(known):
        return known
    folder = fmu_cache_dir() / sha256
    path = folder / Path(name).name
    if not (path.is_file() and _sha256_file(path) == sha256):
        actual = hashlib.sha256(data).hexdigest()
        if actual != sha256:
            raise StudyError(f"the FMU archive {name} arrived damaged: SHA-256 {actual}, expected {sha256}")
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=folder)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.chmod(tmp, 0o644)  # mkstemp's 0600 would make it private for no reason
            os.replace(tmp, path)
        except BaseException:
            with suppress(OSError):
                os.unlink(tmp)
            raise
    _CHECKED[key] = str(path)
    return str(path)


def _identity(x: Any) -> Any:
    """The task that holds an FMU archive's bytes (key ``csifoc-fmu-<sha256>``)."""
    return x


#: whether this process removes the FMUs it unpacked when it exits
_RELEASE_AT_EXIT = False


def _run_cases(text: str, origin: str, first: int, draws: list, specs: list, *archives: bytes) -> list[str]:
    """Runs ``first``, ``first + 1``, ... (one per entry of ``draws``) on a worker: the FMU
    archives into the local cache, then the simulations, one after the other. ``specs`` are
    (instance, sha256, file name) in stepping order, ``archives`` their bytes. Returns each
    run's record (JSON text); a run that raises is a record too (``error``: a failed
    simulation's message, or the exception's type and message), and the others still run."""
    fmus = {inst: cached_fmu(sha, name, data) for (inst, sha, name), data in zip(specs, archives)}
    global _RELEASE_AT_EXIT
    if not _RELEASE_AT_EXIT:  # the FMUs this process opened are unpacked in temporary folders
        atexit.register(_native.release_fmus)
        _RELEASE_AT_EXIT = True
    records = []
    for index, values in enumerate(draws, start=first):
        try:
            records.append(_native.study_case(text, origin, index, list(values), fmus))
        except SimulationError as e:
            records.append(json.dumps({"index": index, "error": str(e)}))
        except Exception as e:  # noqa: BLE001 - recorded, like a task that raised
            records.append(json.dumps({"index": index, "error": f"{type(e).__name__}: {e}"}))
    return records


#: the most runs one task carries: enough to spread the scheduler's work per task (a few
#: milliseconds) over seconds of simulation, few enough that a lost worker loses little
RUNS_PER_TASK_MAX = 20
#: tasks per worker at least, so that the workers finish together and the bar moves
TASKS_PER_WORKER_MIN = 16


def runs_per_task(runs: int, workers: int) -> int:
    """How many consecutive runs one task carries: ``runs`` over 16 tasks per worker, at
    least 1 and at most 20 (a study of 40 runs on 2 workers runs one run per task, one of
    10,000 runs 20)."""
    return max(1, min(RUNS_PER_TASK_MAX, runs // (max(workers, 1) * TASKS_PER_WORKER_MIN)))


# ------------------------------------------------------------------------------------
# Progress


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    h, rest = divmod(s, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    """The progress bar: ``[#########...........] 412/1000  failed 7  0:38 left``.

    On a terminal one line is redrawn (``\\r``) at most 10 times a second; elsewhere (CI
    logs, files) a plain line is written at every tenth of the runs."""

    WIDTH = 20

    def __init__(self, total: int, stream: TextIO | None = None, enabled: bool = True):
        self.total, self.done, self.failed = total, 0, 0
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled and total > 0
        try:
            self.tty = self.enabled and self.stream.isatty()
        except (AttributeError, ValueError):
            self.tty = False
        self.start = time.monotonic()
        self._drawn_at = None  # monotonic time of the last redraw (terminal)
        self._width = 0
        self._tenth = 0

    def line(self, now: float | None = None) -> str:
        now = time.monotonic() if now is None else now
        filled = self.done * self.WIDTH // self.total
        bar = "#" * filled + "." * (self.WIDTH - filled)
        elapsed = now - self.start
        if self.done >= self.total:
            tail = f"{_clock(elapsed)} total"
        elif self.done:
            tail = f"{_clock(elapsed / self.done * (self.total - self.done))} left"
        else:
            tail = "-:-- left"
        return f"[{bar}] {self.done}/{self.total}  failed {self.failed}  {tail}"

    def begin(self) -> None:
        self.start = time.monotonic()
        if self.tty:
            self._draw(self.start)

    def update(self, failed: bool) -> None:
        self.done += 1
        self.failed += bool(failed)
        if not self.enabled:
            return
        now = time.monotonic()
        if self.tty:
            if self.done >= self.total or self._drawn_at is None or now - self._drawn_at >= 0.1:
                self._draw(now)
        else:
            tenth = self.done * 10 // self.total
            if tenth > self._tenth:
                self._tenth = tenth
                self.stream.write(self.line(now) + "\n")
                self.stream.flush()

    def end(self) -> None:
        if self.tty and self._drawn_at is not None:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn_at = None

    def _draw(self, now: float) -> None:
        text = self.line(now)
        self.stream.write("\r" + text + " " * max(0, self._width - len(text)))
        self.stream.flush()
        self._width = len(text)
        self._drawn_at = now


# ------------------------------------------------------------------------------------
# The client side


def _native_function(name: str) -> Callable:
    f = getattr(_native, name, None)
    if f is None:
        raise StudyError(f"csifoc._native has no `{name}`: the installed extension predates the study "
                         "functions; rebuild it (cd python && maturin develop --release)")
    return f


def _text(scenario: str | PathLike) -> str:
    return fspath(scenario) if isinstance(scenario, PathLike) else scenario


def _opt(path: str | PathLike | None) -> str | None:
    return None if path is None else fspath(path)


def plan_study(scenario: str | PathLike, *, fmu_dir: str | PathLike | None = None,
               runs: int | None = None) -> dict:
    """The study's plan (``csifoc._native.study_plan``): the checked scenario, the draws of
    every run, the FMU archives. Raises :class:`SimulationError` (``file:line: ...``) for any
    mistake in the scenario or its ``[study]`` table; nothing has run yet."""
    if fmu_dir is None:
        from . import fmu_dir as default_fmu_dir  # the wheel's FMUs, else the checkout's

        fmu_dir = default_fmu_dir()
    return _native_function("study_plan")(_text(scenario), _opt(fmu_dir), runs)


@contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while the local cluster starts: the worker processes spawned meanwhile
    inherit that, so a Ctrl-C then does not hit them half-way through their imports,
    before their preload ignores it (a Ctrl-C in that second is lost; one after it stops
    the study and shuts the cluster down)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


class _DropAll(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return False


@contextmanager
def _dask_quiet() -> Iterator[None]:
    """Dask's log handlers mute while what this module opened shuts down (after a Ctrl-C,
    the scheduler complains at length about the client it is losing)."""
    drop, muted = _DropAll(), []
    names = ["distributed", *(n for n in list(logging.root.manager.loggerDict) if n.startswith("distributed."))]
    for name in names:
        for handler in logging.getLogger(name).handlers:
            handler.addFilter(drop)
            muted.append(handler)
    try:
        yield
    finally:
        for handler in muted:
            handler.removeFilter(drop)


@contextmanager
def _cluster(client: Any, scheduler: str | None, workers: int | None) -> Iterator[tuple[Any, str]]:
    """A connected client and the name of its scheduler; what this opens, it closes."""
    from distributed import Client, LocalCluster

    if client is not None:
        yield client, client.scheduler.address
        return
    if scheduler is not None:
        is_file = os.path.isfile(scheduler)
        try:
            if is_file:
                c = Client(scheduler_file=scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
            else:
                c = Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except Exception as e:  # OSError (refused, timed out), ValueError (a malformed address)
            start = (f"`dask scheduler --scheduler-file {scheduler}`, workers with `dask worker --scheduler-file "
                     f"{scheduler}`" if is_file else f"`dask scheduler`, workers with `dask worker {scheduler}`")
            raise StudyError(
                f"cannot reach the Dask scheduler at {scheduler} ({type(e).__name__}: {e}); start one there "
                f"({start}), give the right address to --scheduler, or leave --scheduler out to run on a "
                "cluster of this machine's cores") from e
        try:
            yield c, c.scheduler.address  # the address, also when given a scheduler file
        finally:
            with _dask_quiet():
                c.close()
        return
    n = workers or os.cpu_count() or 1
    with _sigint_ignored():
        # no dashboard (bokeh is not needed); the scheduler's HTTP server (health checks)
        # on any free port of 127.0.0.1, not on 8787, which another cluster may hold
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
                               silence_logs=logging.ERROR, preload=[_WORKER_IGNORES_SIGINT])
    c = None
    try:
        c = Client(cluster, set_as_default=False)
        yield c, "local"
    finally:
        with _dask_quiet():
            if c is not None:
                c.close()
            cluster.close()


def _wait_for_workers(client: Any, wanted: int | None, where: str, stream: TextIO | None) -> int:
    have = len(client.scheduler_info().get("workers", {}))
    need = max(wanted or 1, 1)
    if have < need:
        if stream is not None:
            print(f"waiting for {need - have} more worker(s) to join the scheduler at {where} "
                  f"(start them with `dask worker {where}`)", file=stream, flush=True)
        client.wait_for_workers(need)
        have = len(client.scheduler_info().get("workers", {}))
    return have


def _run_key_prefix(plan: dict, shas: list[str]) -> str:
    h = hashlib.sha256()
    for part in (plan["text"], plan["origin"], json.dumps(plan["draws"]), *shas):
        h.update(part.encode())
        h.update(b"\0")
    name = "".join(c if c.isalnum() or c in "-_." else "_" for c in plan["name"])
    return f"csifoc-run-{name}-{h.hexdigest()[:12]}"


def _failed(record: dict) -> bool:
    return "error" in record or record.get("pass") is False


def _execute(client: Any, plan: dict, progress: Progress, on_record: Callable | None, workers: int) -> list[str]:
    """Runs every draw of ``plan`` on ``client``'s cluster, :func:`runs_per_task` consecutive
    draws per task; the records by index."""
    import dask
    from distributed import as_completed

    specs, archives, shas = [], {}, []
    for inst, path in plan["fmus"].items():
        data = Path(path).read_bytes()
        sha = hashlib.sha256(data).hexdigest()
        if sha not in archives:
            # the bytes in the task itself (not scattered data): the scheduler can then
            # compute it again when the worker holding it dies; no warning that the graph
            # is large, which it is by design, once per archive
            with dask.config.set({"distributed.admin.large-graph-warning-threshold": "64GiB"}):
                archives[sha] = client.submit(_identity, data, key=f"csifoc-fmu-{sha}", pure=True)
        specs.append((inst, sha, Path(path).name))
        shas.append(sha)
    blobs = [archives[sha] for _, sha, _ in specs]
    prefix = _run_key_prefix(plan, shas)
    total = plan["runs"]
    records: list[str | None] = [None] * total
    outstanding: dict[str, Any] = {}
    runs_of: dict[str, range] = {}
    per_task = runs_per_task(total, workers)
    try:
        for first in range(0, total, per_task):
            ran = range(first, min(first + per_task, total))
            key = f"{prefix}-{ran.start}" if len(ran) == 1 else f"{prefix}-{ran.start}-{ran.stop - 1}"
            outstanding[key] = client.submit(_run_cases, plan["text"], plan["origin"], first,
                                             plan["draws"][ran.start:ran.stop], specs, *blobs,
                                             key=key, pure=False, retries=0)
            runs_of[key] = ran
        progress.begin()
        done = as_completed(list(outstanding.values()), with_results=True, raise_errors=False, loop=client.loop)
        for future, result in done:
            ran = runs_of[future.key]
            outstanding.pop(future.key, None)
            if future.status == "finished":
                texts = [r if isinstance(r, str) else json.dumps(r) for r in result]
                if len(texts) != len(ran):
                    texts = [json.dumps({"index": i, "error": f"the task of runs {ran.start}-{ran.stop - 1} "
                                         f"returned {len(texts)} records"}) for i in ran]
            elif future.status == "error":
                exc = result[1] if isinstance(result, tuple) else result
                texts = [json.dumps({"index": i, "error": f"{type(exc).__name__}: {exc}"}) for i in ran]
            else:  # cancelled: not a result of the model, the study is incomplete
                raise StudyError(f"runs {ran.start}-{ran.stop - 1} ({future.key}) were cancelled on the scheduler "
                                 f"(restarted, or cancelled by another client): the study is incomplete")
            del future
            for i, text in zip(ran, texts):
                try:
                    record = json.loads(text)
                except ValueError:
                    record = {"index": i, "error": f"study_case returned no JSON record: {text[:200]!r}"}
                    text = json.dumps(record)
                records[i] = text
                progress.update(_failed(record))
                if on_record is not None:
                    on_record(record, progress.done, total)
    except BaseException:
        with suppress(Exception), _dask_quiet():
            client.cancel(list(outstanding.values()))
        raise
    finally:
        progress.end()
        outstanding.clear()
        archives.clear()
        blobs.clear()
    missing = [i for i, r in enumerate(records) if r is None]
    if missing:  # as_completed yields every future once; this would be a Dask bug
        raise StudyError(f"no record for the runs {missing[:10]}")
    return records  # type: ignore[return-value]


def run_study(scenario: str | PathLike, *, client: Any = None, scheduler: str | None = None,
              workers: int | None = None, runs: int | None = None, out: str | PathLike | None = None,
              fmu_dir: str | PathLike | None = None, progress: bool = True,
              on_record: Callable[[dict, int, int], Any] | None = None, plan: dict | None = None,
              stream: TextIO | None = None) -> dict:
    """Runs the Monte Carlo study of ``scenario`` (a path, or TOML text, with a ``[study]``
    table) and writes its results (``write_study``).

    The cluster: ``client`` (a connected :class:`distributed.Client`, left open), else
    ``scheduler`` (the address of a running scheduler, or its scheduler file; with
    ``workers``, wait until that many workers have joined), else a LocalCluster of
    ``workers`` (default: one per core) single-threaded worker processes, shut down at the
    end. ``runs`` overrides ``[study].runs``; ``out`` is the output folder (default
    ``target/study/<name>/``). ``progress``: the progress bar on ``stream`` (stderr).
    ``on_record(record, done, total)`` is called on this thread with each record (a dict)
    as it arrives. ``plan``: the result of :func:`plan_study` for these arguments, if made
    already.

    Returns ``write_study``'s result — ``table``, ``files``, ``passed``, ``failed``,
    ``pass_rate`` — with ``records`` (the records, dicts, by index), ``out`` (the output
    folder), ``plan``, ``scheduler``, ``workers`` and ``wall_s`` (the runs' wall time).
    Raises :class:`SimulationError` for a bad scenario (before any cluster is touched) and
    :class:`StudyError` when the study cannot be executed."""
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be at least 1, not {workers}")
    if plan is None:
        plan = plan_study(scenario, fmu_dir=fmu_dir, runs=runs)
    write = _native_function("write_study")
    _native_function("study_case")
    err = stream if stream is not None else sys.stderr
    bar = Progress(plan["runs"], err, progress)
    with _cluster(client, scheduler, workers) as (c, where):
        if client is None and scheduler is None:
            nworkers = workers or os.cpu_count() or 1
        else:
            nworkers = _wait_for_workers(c, workers, where, err if progress else None)
        t0 = time.monotonic()
        records = _execute(c, plan, bar, on_record, nworkers)
        wall = time.monotonic() - t0
    info = json.dumps({"scheduler": where, "workers": nworkers, "wall_s": round(wall, 3)})
    # the results of what ran: the plan's text, FMU archives and number of runs
    result = dict(write(plan["text"], plan["origin"], plan["fmus"], plan["runs"], records, _opt(out), info))
    result.update(records=[json.loads(r) for r in records], out=fspath(out) if out is not None else plan["out"],
                  plan=plan, scheduler=where, workers=nworkers, wall_s=wall)
    return result


# ------------------------------------------------------------------------------------
# The command


def _positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, not {n}")
    return n


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m csifoc.study",
        description="Run the Monte Carlo study of a scenario (its [study] table) on a Dask cluster.")
    p.add_argument("scenario", help="the scenario file, with a [study] table, or the name of a shipped one (monte-carlo, monte-carlo-demanding)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on the Dask cluster of this scheduler (tcp://host:port, or a scheduler file); "
                        "default: a local cluster of one worker process per core")
    p.add_argument("--workers", type=_positive, metavar="N",
                   help="worker processes of the local cluster (default: one per core); with --scheduler, "
                        "wait until N workers have joined")
    p.add_argument("--runs", type=_positive, metavar="N", help="number of runs (default: [study].runs)")
    p.add_argument("--out", metavar="DIR", help="output folder (default: target/study/<name>/)")
    p.add_argument("--fmu-dir", metavar="DIR",
                   help="folder of the FMU archives (default: csifoc.fmu_dir(): the wheel's, else target/fmu/)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def main(argv: list[str] | None = None) -> int:
    """The command ``python -m csifoc.study``; returns the exit code."""
    args = _parser().parse_args(argv)
    try:
        try:
            plan = plan_study(args.scenario, fmu_dir=args.fmu_dir, runs=args.runs)
        except SimulationError as e:  # the scenario or its [study] table: file:line: ...
            print(e, file=sys.stderr)
            return 2
        result = run_study(args.scenario, scheduler=args.scheduler, workers=args.workers, runs=args.runs,
                           out=args.out, fmu_dir=args.fmu_dir, progress=not args.quiet, plan=plan)
    except KeyboardInterrupt:
        print("interrupted: the study was not written", file=sys.stderr)
        return 130
    except (SimulationError, StudyError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(result["table"].rstrip("\n"))
    print(f"results in {result['out']}")
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    # The tasks must name this module as `csifoc.study`, not `__main__` (which the workers
    # do not have): run main from the imported module.
    from csifoc.study import main as _main

    sys.exit(_main())
