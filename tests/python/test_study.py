"""The Monte Carlo study runner ``csifoc.study`` (``python -m csifoc.study``) on Dask.

The study's logic is Rust (``csifoc._native``: the plan, one run, the results); what these
tests check is the execution: the same study gives the same ``runs.csv`` and
``summary.json`` (apart from its ``execution`` part, which says how it ran) on a
LocalCluster of one or two workers and on an external cluster of ``dask scheduler`` +
two ``dask worker`` processes on 127.0.0.1 started here; a worker killed mid-study loses
no run; a bad study table is refused with ``file:line:`` before any cluster starts; and
the command's output. Every process a test starts, the test stops.

Also: a run that raises is a record with its error, the worker-side FMU cache, the
progress bar, and the message when no scheduler answers at ``--scheduler``.

Studies of ``scenarios/monte-carlo.toml`` with 40 runs (each run: a 5 s startup, well
under a second of CPU): the file takes 20-30 s on two cores.
"""

import csv
import hashlib
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import psutil
import pytest
from distributed import Client, LocalCluster

import csifoc
from conftest import REPO_ROOT, fmu_dir
from csifoc import study as study_module
from csifoc.study import Progress, StudyError, cached_fmu, run_study

MONTE_CARLO = REPO_ROOT / "scenarios" / "monte-carlo.toml"
DASK = Path(sys.executable).parent / "dask"
RUNS = 40
#: every wait on a process or a cluster is bounded by this [s]
TIMEOUT = 60
PROGRESS_LINE = re.compile(r"^\[[#.]{20}\] (\d+)/(\d+)  failed (\d+)  \d+:\d\d(:\d\d)? (left|total)$")


def results(out: Path) -> tuple[bytes, dict]:
    """runs.csv's bytes and summary.json without its ``execution`` part (the only part that
    depends on the cluster and the machine)."""
    runs = (out / "runs.csv").read_bytes()
    summary = json.loads((out / "summary.json").read_text())
    execution = summary.pop("execution")
    assert set(execution) >= {"scheduler", "workers", "wall_s"}, execution
    return runs, summary


def execution(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())["execution"]


def study(out: Path, **kw) -> dict:
    return run_study(MONTE_CARLO, runs=RUNS, out=out, fmu_dir=fmu_dir(), progress=False, **kw)


def check_records(r: dict) -> None:
    assert [rec["index"] for rec in r["records"]] == list(range(RUNS)), "one record per run, by index"
    assert r["passed"] + r["failed"] == RUNS, r
    assert r["out"] and Path(r["out"]).is_dir()


# ------------------------------------------------------------------------------------
# An external cluster: `dask scheduler` and two `dask worker` processes on 127.0.0.1


class ExternalCluster:
    def __init__(self, logs: Path):
        self.logs = logs
        self.scheduler_file = logs / "scheduler.json"
        self.procs: list[tuple[str, subprocess.Popen]] = []
        self.workers: list[subprocess.Popen] = []
        self.address = ""
        self.client: Client | None = None

    def start(self, name: str, args: list[str]) -> subprocess.Popen:
        log = (self.logs / f"{name}.log").open("w")
        # its own process group (start_new_session): stopped as a whole, and out of reach
        # of a Ctrl-C given to pytest
        p = subprocess.Popen([str(DASK), *args], stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                             start_new_session=True, cwd=self.logs)
        log.close()
        self.procs.append((name, p))
        return p

    def log_text(self) -> str:
        return "\n".join(f"--- {f.name}\n{f.read_text()[-3000:]}" for f in sorted(self.logs.glob("*.log")))

    def scheduler_address(self) -> str | None:
        """The address in the scheduler file, or None while it is missing or incomplete."""
        try:
            return json.loads(self.scheduler_file.read_text())["address"]
        except (OSError, ValueError, KeyError):
            return None

    def up(self) -> None:
        sched = self.start("scheduler", ["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                         "--dashboard-address", "127.0.0.1:0",
                                         "--scheduler-file", str(self.scheduler_file), "--idle-timeout", "600"])
        # the condition, not a time: the scheduler file parses and names the address (it may
        # be caught half written); the scheduler still runs; a deadline
        deadline = time.monotonic() + TIMEOUT
        while (address := self.scheduler_address()) is None:
            assert sched.poll() is None, f"the scheduler exited with {sched.returncode}\n{self.log_text()}"
            assert time.monotonic() < deadline, f"no scheduler file after {TIMEOUT} s\n{self.log_text()}"
            time.sleep(0.05)  # poll interval of the condition above
        self.address = address
        assert self.address.startswith("tcp://127.0.0.1:"), self.address
        for k in range(2):
            self.workers.append(self.start(f"worker{k}", [
                "worker", "--scheduler-file", str(self.scheduler_file), "--nthreads", "1", "--no-nanny",
                "--no-dashboard", "--host", "127.0.0.1", "--name", f"worker{k}", "--death-timeout", "60"]))
        self.client = Client(self.address, timeout=TIMEOUT, set_as_default=False)
        try:
            self.client.wait_for_workers(2, timeout=TIMEOUT)
        except TimeoutError:
            pytest.fail(f"the two workers did not join in {TIMEOUT} s\n{self.log_text()}")

    def down(self) -> None:
        if self.client is not None:
            try:
                self.client.close(timeout=10)
            except Exception:
                pass
        # the workers (they say goodbye to the scheduler), then the scheduler
        for stage in ([p for n, p in self.procs if n != "scheduler"], [p for n, p in self.procs if n == "scheduler"]):
            for p in stage:
                if p.poll() is None:
                    with_group(p, signal.SIGTERM)
            for p in stage:
                try:
                    p.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    with_group(p, signal.SIGKILL)
                    p.wait(timeout=15)


def with_group(p: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(p.pid, sig)
    except ProcessLookupError:
        pass


@pytest.fixture
def external_cluster(tmp_path):
    """``dask scheduler`` + two single-threaded ``dask worker`` processes (no nanny, so a
    killed worker stays dead) on 127.0.0.1, with a connected client; stopped afterwards
    (SIGTERM, then SIGKILL), whatever happened."""
    logs = tmp_path / "dask"
    logs.mkdir()
    cluster = ExternalCluster(logs)
    try:
        cluster.up()
        yield cluster
    finally:
        cluster.down()
    left = [(n, p.pid) for n, p in cluster.procs if p.poll() is None]
    assert not left, f"processes still running after the teardown: {left}"


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The 40-run study on a LocalCluster of one worker: (its folder, its result)."""
    out = tmp_path_factory.mktemp("local-1-worker")
    r = study(out, workers=1)
    return out, r


# ------------------------------------------------------------------------------------


def test_the_results_are_the_same_on_one_or_two_local_workers_and_on_an_external_cluster(
        reference, external_cluster, tmp_path):
    ref_out, ref = reference
    check_records(ref)
    assert execution(ref_out)["scheduler"] == "local" and execution(ref_out)["workers"] == 1
    ref_results = results(ref_out)
    assert ref_results[1]["runs"] == RUNS and ref_results[0].count(b"\n") == RUNS + 1, "a header and 40 rows"

    two = tmp_path / "local-2-workers"
    r2 = study(two, workers=2)
    check_records(r2)
    assert execution(two)["workers"] == 2
    assert results(two) == ref_results, "LocalCluster of two workers vs one"
    mine = {p.pid for p in external_cluster.workers} | {p.pid for _, p in external_cluster.procs}
    left = [c.cmdline() for c in psutil.Process().children(recursive=True)
            if c.pid not in mine and "resource_tracker" not in " ".join(c.cmdline())]
    assert not left, f"the LocalClusters' processes outlive their study: {left}"

    ext = tmp_path / "external"
    re_ = study(ext, scheduler=external_cluster.address)
    check_records(re_)
    assert execution(ext)["scheduler"] == external_cluster.address and execution(ext)["workers"] == 2
    assert results(ext) == ref_results, "external cluster vs LocalCluster"
    assert all(p.poll() is None for p in external_cluster.workers), "the runner leaves the external cluster running"


def test_a_worker_killed_in_the_middle_of_the_study_loses_no_run(reference, external_cluster, tmp_path):
    ref_out, _ = reference
    c = external_cluster.client
    pid_of = c.run(os.getpid)  # worker address -> pid (no nanny: the `dask worker` process itself)
    assert sorted(pid_of.values()) == sorted(p.pid for p in external_cluster.workers)
    c.get_task_stream()  # starts the scheduler's record of which worker ran what
    killed: dict = {}

    def on_record(record, done, total):
        if killed or done < 8:
            return
        ran = Counter(t["worker"] for t in c.get_task_stream() if str(t["key"]).startswith("csifoc-run-"))
        busy = sorted(w for w, keys in c.processing().items() if any(str(k).startswith("csifoc-run-") for k in keys))
        if len(ran) == 2 and busy:  # both workers have run runs, and one is running one now
            os.kill(pid_of[busy[0]], signal.SIGKILL)
            killed.update(worker=busy[0], done=done, ran=dict(ran))

    out = tmp_path / "killed"
    r = study(out, client=c, on_record=on_record)
    assert killed, "no moment with both workers busy: the worker was never killed"
    assert killed["done"] < RUNS - 4, f"killed too late to matter: {killed}"
    victim = next(p for p in external_cluster.workers if p.pid == pid_of[killed["worker"]])
    assert victim.wait(timeout=TIMEOUT) == -signal.SIGKILL
    check_records(r)
    assert not any("error" in rec for rec in r["records"]), "a rescheduled run is not a failure"
    assert results(out) == results(ref_out), "all 40 runs, the same results as on the LocalCluster"
    assert list(c.scheduler_info()["workers"]) == [w for w in pid_of if w != killed["worker"]], "one worker left"


@pytest.mark.parametrize("mistake", ["unknown variable", "negative spread", "no runs"])
def test_a_bad_study_table_fails_with_file_and_line_before_any_cluster_starts(tmp_path, mistake):
    lines = MONTE_CARLO.read_text().splitlines(keepends=True)

    def change(prefix: str, old: str, new: str) -> int:
        at = next(i for i, line in enumerate(lines) if line.startswith(prefix))
        assert old in lines[at]
        lines[at] = lines[at].replace(old, new, 1)
        return at + 1

    if mistake == "unknown variable":
        line = change('"plant.J" =', '"plant.J"', '"plant.J_rotor"')
        expect = r"J_rotor"
    elif mistake == "negative spread":
        line = change('"plant.psi_f" =', "sd = 0.05", "sd = -0.05")
        expect = r"sd"
    else:
        line = change("runs =", "runs = 1000", "runs = 0")
        expect = r"runs"
    bad = tmp_path / "bad-study.toml"
    bad.write_text("".join(lines))
    out = tmp_path / "out"
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "csifoc.study", str(bad), "--out", str(out), "--fmu-dir", str(fmu_dir())],
                       capture_output=True, text=True, timeout=TIMEOUT, cwd=tmp_path)
    took = time.monotonic() - t0
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    first = r.stderr.strip().splitlines()[0] if r.stderr.strip() else ""
    assert first.startswith(f"{bad}:{line}:"), f"expected `{bad}:{line}: ...`, got: {r.stderr!r}"
    assert re.search(expect, r.stderr), r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""
    assert not out.exists(), "no output folder for a study that did not run"
    assert took < 15, f"{took:.1f} s: a refused study should return at once, without a cluster"


def test_a_bad_study_table_raises_before_the_runner_touches_dask(tmp_path, monkeypatch):
    import distributed

    def no_cluster(*a, **k):
        raise AssertionError("a cluster was started for a study that cannot run")

    monkeypatch.setattr(distributed, "LocalCluster", no_cluster)
    monkeypatch.setattr(distributed, "Client", no_cluster)
    bad = tmp_path / "runs-0.toml"
    bad.write_text(MONTE_CARLO.read_text().replace("runs = 1000", "runs = 0", 1))
    with pytest.raises(csifoc.SimulationError, match=rf"^{re.escape(str(bad))}:\d+:"):
        run_study(bad, fmu_dir=fmu_dir(), out=tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()


def test_the_command_runs_a_small_study_and_prints_its_table(tmp_path):
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "csifoc.study", str(MONTE_CARLO), "--runs", "8", "--workers", "2",
                        "--out", str(out), "--fmu-dir", str(fmu_dir())],
                       capture_output=True, text=True, timeout=5 * TIMEOUT, cwd=tmp_path)
    assert r.returncode == 0, (r.stdout, r.stderr)
    # stderr is not a terminal: a plain progress line at every tenth, and nothing else
    # (no Dask logs, no warnings)
    err = r.stderr.splitlines()
    assert err, "no progress lines"
    bad = [line for line in err if not PROGRESS_LINE.match(line)]
    assert not bad, f"stderr has more than progress lines: {bad}"
    done = [int(PROGRESS_LINE.match(line).group(1)) for line in err]
    assert done == sorted(done) and done[-1] == 8 and len(done) == 8, done
    assert all(PROGRESS_LINE.match(line).group(2) == "8" for line in err)
    assert err[-1].endswith("total") and "\r" not in r.stderr
    # the summary table, then the folder
    with (out / "runs.csv").open(newline="") as f:
        rows = list(csv.reader(f))
    assert len(rows) == 1 + 8, rows[:2]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 8 and summary["passed"] + summary["failed"] == 8
    assert summary["execution"]["scheduler"] == "local" and summary["execution"]["workers"] == 2
    lines = r.stdout.rstrip("\n").splitlines()
    assert lines[-1] == f"results in {out}", lines[-1:]
    table = "\n".join(lines[:-1])
    assert table.strip(), "no table"
    failed = int(PROGRESS_LINE.match(err[-1]).group(3))
    assert failed == summary["failed"], (err[-1], summary["failed"])
    assert "monte-carlo" in table or str(summary.get("scenario")) in table, table


def test_a_worst_run_written_by_a_study_reproduces_its_figures_exactly_through_the_cli(reference, tmp_path):
    ref_out, ref = reference
    summary = json.loads((ref_out / "summary.json").read_text())
    worst = summary["worst"][0]
    with (ref_out / "runs.csv").open(newline="") as f:
        row = next(r for r in csv.DictReader(f) if int(r["run"]) == worst["run"])
    exe = REPO_ROOT / "target" / "release" / "csifoc"
    assert exe.is_file(), f"{exe} missing: run `cargo build --release` first"
    cli = subprocess.run([str(exe), "run", str(ref_out / worst["file"]), "--out", str(tmp_path), "--fmu-dir",
                          str(fmu_dir()), "--quiet"], capture_output=True, text=True, timeout=TIMEOUT)
    assert cli.returncode == 0, cli.stderr
    metrics = json.loads((tmp_path / f"monte-carlo-run-{worst['run']}" / "metrics.json").read_text())
    method = next(r for r in metrics["runs"] if r["name"] == "method")
    for key in ["dn_t12", "dn_t23", "dn_switch", "di_osc", "t_conv", "angle_err_deg"]:
        value = method["startup"][key]["value"]  # None: n/a (runs.csv: empty)
        assert (float(row[key]) if row[key] else None) == value, (key, row[key], value)
    drawn = {k: v for k, v in row.items() if k.startswith("plant.")}
    in_effect = method["parameters"]
    for k, v in drawn.items():
        assert in_effect[k] == float(v), (k, v, in_effect[k])


def test_no_scheduler_at_the_address_is_exit_code_1_naming_the_address(tmp_path, monkeypatch, capsys):
    with socket.socket() as sock:  # a port nobody listens on
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    monkeypatch.setattr(study_module, "CONNECT_TIMEOUT_S", 2)  # 10 s by default
    code = study_module.main([str(MONTE_CARLO), "--runs", "2", "--scheduler", address,
                              "--out", str(tmp_path / "out"), "--fmu-dir", str(fmu_dir()), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1, err
    assert f"cannot reach the Dask scheduler at {address}" in err and "dask scheduler" in err, err
    assert "Traceback" not in err and not (tmp_path / "out").exists()


def test_runs_that_raise_are_recorded_as_errors_not_lost(tmp_path, monkeypatch):
    # workers as threads of this process, so that they see the patched study_case: run 3
    # fails in the master (SimulationError, caught in the task), run 5 with another
    # exception (a failed task, recorded on the client)
    real = csifoc._native.study_case

    def study_case(text, origin, index, values, fmus):
        if index == 3:
            raise csifoc.SimulationError(f"{origin}: run 3: the plant refused fmi2DoStep at t = 1.25 s")
        if index == 5:
            raise RuntimeError("the worker ran out of luck")
        return real(text, origin, index, values, fmus)

    monkeypatch.setattr(csifoc._native, "study_case", study_case)
    seen = []
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None,
                      scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"}) as cluster, \
            Client(cluster, set_as_default=False) as client:
        r = run_study(MONTE_CARLO, client=client, runs=8, out=tmp_path / "out", fmu_dir=fmu_dir(), progress=False,
                      on_record=lambda rec, done, total: seen.append((rec["index"], done, total)))
        assert client.status == "running", "a client given to run_study is left open"
    assert sorted(i for i, _, _ in seen) == list(range(8)) and [d for _, d, _ in seen] == list(range(1, 9))
    recs = r["records"]
    assert [rec["index"] for rec in recs] == list(range(8))
    assert recs[3] == {"index": 3, "error": f"{MONTE_CARLO}: run 3: the plant refused fmi2DoStep at t = 1.25 s"}
    assert recs[5] == {"index": 5, "error": "RuntimeError: the worker ran out of luck"}
    assert all("error" not in rec for i, rec in enumerate(recs) if i not in (3, 5))
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["raised"] == 2 and summary["failed"] >= 2 and r["failed"] == summary["failed"], summary
    with (tmp_path / "out" / "runs.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 8 and "fmi2DoStep" in " ".join(rows[3].values()), rows[3]


def test_a_run_the_plant_fmu_refuses_is_a_failed_run_with_the_fmus_message(tmp_path):
    # L_s = 0 is within the modelDescription's range [0, 10] (so the plan accepts it), but
    # the plant FMU refuses it (>= 1e-6 H): those runs raise in the master, on the worker
    text = MONTE_CARLO.read_text()
    vary_at = text.index("[study.vary]")
    pass_at = text.index("[study.pass]")
    text = (text[:vary_at] + '[study.vary]\n"plant.L_s" = { distribution = "choice", values = [0.0, 0.00456] }\n\n'
            + text[pass_at:])
    scenario = tmp_path / "refused.toml"
    scenario.write_text(text)
    r = run_study(scenario, workers=2, runs=6, out=tmp_path / "out", fmu_dir=fmu_dir(), progress=False)
    plan = r["plan"]
    refused = [i for i, (l_s,) in enumerate(plan["draws"]) if l_s == 0.0]
    assert refused and len(refused) < 6, f"the draws of this seed give both values: {plan['draws']}"
    for rec in r["records"]:
        if rec["index"] in refused:
            assert "error" in rec and "L_s" in rec["error"], rec
        else:
            assert "error" not in rec and rec["pass"], rec
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["raised"] == len(refused) and summary["failed"] == len(refused), summary
    assert [w["run"] for w in summary["worst"][:len(refused)]] == refused, "the runs that raised are the worst"


def test_the_fmu_cache_is_content_addressed_and_written_once(tmp_path, monkeypatch):
    monkeypatch.setattr(study_module.tempfile, "tempdir", str(tmp_path))
    monkeypatch.setattr(study_module, "_CHECKED", {})
    data = Path(fmu_dir(), "CsiPmsmPlant.fmu").read_bytes()
    sha = hashlib.sha256(data).hexdigest()
    path = Path(cached_fmu(sha, "CsiPmsmPlant.fmu", data))
    assert path == tmp_path / "csifoc-fmu-cache" / sha / "CsiPmsmPlant.fmu" and path.read_bytes() == data
    written = path.stat().st_mtime_ns
    assert cached_fmu(sha, "CsiPmsmPlant.fmu", data) == str(path) and path.stat().st_mtime_ns == written
    assert [f.name for f in path.parent.iterdir()] == ["CsiPmsmPlant.fmu"], "no temporary file left"
    # another process (an empty memo) checks the file it finds, and replaces a bad one
    monkeypatch.setattr(study_module, "_CHECKED", {})
    path.write_bytes(b"half an archive")
    assert Path(cached_fmu(sha, "CsiPmsmPlant.fmu", data)).read_bytes() == data
    # a changed FMU goes to a folder of its own; bytes that do not match their hash are refused
    other = data + b"\0"
    other_sha = hashlib.sha256(other).hexdigest()
    assert Path(cached_fmu(other_sha, "CsiPmsmPlant.fmu", other)).parent.name == other_sha
    with pytest.raises(StudyError, match="damaged"):
        cached_fmu(sha, "X.fmu", other)


class Stream:
    def __init__(self, tty: bool):
        self.tty, self.text = tty, ""

    def isatty(self) -> bool:
        return self.tty

    def write(self, s: str) -> None:
        self.text += s

    def flush(self) -> None:
        pass


def test_the_progress_bar_redraws_one_line_on_a_terminal_and_logs_tenths_elsewhere():
    log = Stream(tty=False)
    bar = Progress(1000, log)
    bar.begin()
    for k in range(1000):
        bar.update(failed=k % 100 == 0)
    bar.end()
    lines = log.text.splitlines()
    assert len(lines) == 10 and all(PROGRESS_LINE.match(line) for line in lines), lines
    assert lines[0].startswith("[##..................] 100/1000  failed 1  ") and lines[0].endswith(" left")
    assert lines[-1].startswith("[####################] 1000/1000  failed 10  ") and lines[-1].endswith(" total")

    term = Stream(tty=True)
    bar = Progress(1000, term)
    bar.begin()
    for _ in range(1000):  # in far less than 0.1 s: the first and the last are drawn
        bar.update(failed=False)
    bar.end()
    draws = term.text.split("\r")[1:]
    assert 2 <= len(draws) <= 4, draws
    assert draws[0].startswith("[....................] 0/1000  failed 0  -:-- left")
    assert draws[-1].rstrip().endswith("total") and term.text.endswith("\n") and term.text.count("\n") == 1
    quiet = Stream(tty=True)
    bar = Progress(10, quiet, enabled=False)
    bar.begin()
    bar.update(failed=True)
    bar.end()
    assert quiet.text == "" and bar.failed == 1


DEMANDING = REPO_ROOT / "scenarios" / "monte-carlo-demanding.toml"
DEMANDING_SLICE = 200


def test_the_first_200_installations_of_the_demanding_study_all_start_without_a_retry(external_cluster, tmp_path):
    """issue 19: the switched, noisy plant with sensor gain and offset errors, every
    tolerance drawn, the controller's defaults; on the test's external Dask cluster."""
    out = tmp_path / "demanding"
    r = run_study(DEMANDING, runs=DEMANDING_SLICE, out=out, fmu_dir=fmu_dir(), progress=False,
                  scheduler=external_cluster.address)
    summary = json.loads((out / "summary.json").read_text())
    failed = [(rec["index"], rec["why"]) for rec in r["records"] if not rec["pass"]]
    assert summary["passed"] == DEMANDING_SLICE, f"{summary['passed']}/{DEMANDING_SLICE} passed: {failed}"
    assert summary["started_after_retry"] == 0
    q = {x["name"]: x for x in summary["quantities"]}
    assert q["final.controller.restarts"]["max"] == 0.0
    # achieved on 22 Dec 2026: dn_t23 max 8.4 rpm, angle max 0.92 deg over 1000 draws
    assert q["dn_t23"]["max"] <= 11.0 and q["angle_err_deg"]["max"] <= 3.0, (q["dn_t23"], q["angle_err_deg"])
