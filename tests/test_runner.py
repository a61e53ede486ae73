"""The runner end to end: run folder, determinism, parallel participants, resume after SIGKILL."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from study.errors import RunFolderError
from study.protocol import load_protocol, make_plan
from study.recording import is_complete, read_topics
from study.run.runner import run_study
from tests.helpers import REPO
from tests.recording.test_recording_node import _missing as node_reader_missing
from tests.recording.test_recording_node import _validate as node_validate


def _run(protocol_path, out, **kw):
    opts = {k: kw.pop(k) for k in ("participants", "seed", "overrides") if k in kw}
    protocol = load_protocol(protocol_path, **opts)
    return run_study(protocol, make_plan(protocol), out, **kw)


def _messages(folder: Path) -> dict[str, dict[str, pd.DataFrame]]:
    return {str(p.relative_to(folder)): read_topics(p) for p in sorted(folder.glob("sub-*/*.mcap"))}


def _assert_same_recordings(a: Path, b: Path) -> None:
    ma, mb = _messages(a), _messages(b)
    assert ma.keys() == mb.keys() and ma
    for name in ma:
        assert ma[name].keys() == mb[name].keys()
        for topic in ma[name]:
            pd.testing.assert_frame_equal(ma[name][topic], mb[name][topic], check_exact=True)


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    """One uninterrupted run of the tiny protocol, shared by the comparisons below."""
    from tests.helpers import TINY_PROTOCOL

    base = tmp_path_factory.mktemp("reference")
    protocol = base / "tiny.yaml"
    protocol.write_text(TINY_PROTOCOL)
    out = base / "run"
    summary = _run(protocol, out)
    return protocol, out, summary


def test_run_folder_layout(reference_run):
    protocol, out, summary = reference_run
    assert summary.planned == summary.ran == 24 and summary.already_done == 0
    assert (out / "protocol.yaml").read_text() == protocol.read_text()
    for name in ("plan.csv", "manifest.json", "trials.csv", "sub-01/sub-01_ses-01.mcap",
                 "sub-03/sub-03_ses-01.mcap"):
        assert (out / name).is_file(), name
    trials = pd.read_csv(out / "trials.csv")
    assert list(trials.columns[:13]) == [
        "participant", "session", "block", "trial", "repetition", "condition", "wall", "coupling",
        "seed", "status", "duration_s", "stiffness", "felt_stiffness_n_per_m"]
    assert len(trials) == 24 and set(trials.status) == {"ok"}
    assert trials.stiffness.between(1, 7).all()
    plan = pd.read_csv(out / "plan.csv")
    pd.testing.assert_frame_equal(trials[plan.columns], plan)
    # each trial's duration is what its recording holds
    events = read_topics(out / "sub-01/sub-01_ses-01.mcap")["/trial/events"]
    assert list(events.event[:2]) == ["trial_start", "trial_end"]
    state = read_topics(out / "sub-01/sub-01_ses-01.mcap")["/device/state"]
    sub1 = trials[trials.participant == "sub-01"]
    assert len(state) == sub1.samples.sum()
    assert all(is_complete(p) for p in out.glob("sub-*/*.mcap"))


def test_physics_reaches_the_ratings(reference_run):
    """Harder walls feel stiffer and get higher stiffness ratings on average."""
    _, out, _ = reference_run
    trials = pd.read_csv(out / "trials.csv")
    means = trials.groupby("wall")[["felt_stiffness_n_per_m", "stiffness"]].mean()
    assert means.loc["hard", "felt_stiffness_n_per_m"] > 2 * means.loc["soft", "felt_stiffness_n_per_m"]
    assert means.loc["hard", "stiffness"] > means.loc["soft", "stiffness"]


def test_same_seed_byte_identical(reference_run, tmp_path):
    protocol, out, _ = reference_run
    again = tmp_path / "again"
    _run(protocol, again)
    for name in ("trials.csv", "plan.csv"):
        assert (again / name).read_bytes() == (out / name).read_bytes()
    _assert_same_recordings(out, again)
    for path in out.glob("sub-*/*.mcap"):
        assert (again / path.relative_to(out)).read_bytes() == path.read_bytes()


def test_different_seed_differs(reference_run, tmp_path):
    protocol, out, _ = reference_run
    other = tmp_path / "other"
    _run(protocol, other, seed=8)
    a, b = pd.read_csv(out / "trials.csv"), pd.read_csv(other / "trials.csv")
    assert list(a.condition) != list(b.condition)
    assert list(a.stiffness) != list(b.stiffness)


@pytest.mark.long
@pytest.mark.parametrize("piece", [None, 3], ids=["sessions", "parts_of_sessions"])
def test_parallel_participants_identical(reference_run, tmp_path, monkeypatch, piece):
    """Two worker processes simulate the pieces (whole sessions of the tiny protocol, or three
    trials of one); this process records them: the files of the run in one process."""
    from study.run import session

    if piece is not None:
        monkeypatch.setattr(session, "BATCH_TRIALS", piece)
    protocol, out, _ = reference_run
    par = tmp_path / "par"
    _run(protocol, par, jobs=2)
    assert (par / "trials.csv").read_bytes() == (out / "trials.csv").read_bytes()
    _assert_same_recordings(out, par)


def test_non_empty_folder_refused_untouched(reference_run, tmp_path):
    protocol, _, _ = reference_run
    folder = tmp_path / "busy"
    folder.mkdir()
    (folder / "notes.txt").write_text("keep me")
    with pytest.raises(RunFolderError, match="not empty; use --resume .* or --force"):
        _run(protocol, folder)
    with pytest.raises(RunFolderError, match="not a run folder"):
        _run(protocol, folder, force=True)
    assert [p.name for p in folder.iterdir()] == ["notes.txt"]


def test_force_replaces_and_resume_of_finished_run_does_nothing(reference_run, tmp_path):
    protocol, out, _ = reference_run
    folder = tmp_path / "f"
    _run(protocol, folder, participants=1)
    (folder / "extra.txt").write_text("old")
    summary = _run(protocol, folder, force=True)
    assert not (folder / "extra.txt").exists() and summary.ran == 24
    summary = _run(protocol, folder, resume=True)
    assert summary.ran == 0 and summary.already_done == 24
    assert (folder / "trials.csv").read_bytes() == (out / "trials.csv").read_bytes()


def test_resume_refuses_another_protocol_or_plan(reference_run, tmp_path):
    protocol, _, _ = reference_run
    folder = tmp_path / "r"
    _run(protocol, folder, participants=1)
    with pytest.raises(RunFolderError, match=r"changed: participants \(1 then, 2 now\)"):
        _run(protocol, folder, resume=True, participants=2)
    # a --set changes the trials but not the plan: refused by name (it used to mix two runs)
    with pytest.raises(RunFolderError, match=r"changed: overrides \(\[\] then, "
                                             r"\['environment.damping=2'\] now\)"):
        _run(protocol, folder, resume=True, participants=1, overrides=["environment.damping=2"])
    changed = tmp_path / "changed.yaml"
    changed.write_text(protocol.read_text().replace("seed: 7", "seed: 9"))
    with pytest.raises(RunFolderError, match="protocol.yaml differs"):
        _run(changed, folder, resume=True)


def _killed_after(protocol: Path, folder: Path, rows: int, *options: str) -> int:
    """``study run`` killed with SIGKILL once ``trials.csv`` has ``rows`` rows; the rows it
    then has."""
    proc = subprocess.Popen([sys.executable, "-m", "study.cli", "run", str(protocol), "--out",
                             str(folder), *options],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    trials = folder / "trials.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if trials.exists() and trials.read_text().count("\n") >= rows + 1:  # with the header
            break
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    return trials.read_text().count("\n") - 1


@pytest.mark.long
def test_a_parallel_run_killed_and_resumed_in_parallel_equals_the_uninterrupted_run(
        reference_run, tmp_path):
    """``--jobs 2``: the workers simulate, the killed process recorded; what it recorded is kept,
    the rest is simulated again on resume (with two workers again)."""
    protocol, out, _ = reference_run
    folder = tmp_path / "killed"
    trials = folder / "trials.csv"
    rows = _killed_after(protocol, folder, 3, "--jobs", "2")
    assert 3 <= rows < 24, "the run must be killed mid-way"
    summary = _run(protocol, folder, resume=True, jobs=2)
    assert summary.already_done == rows and summary.already_done + summary.ran == 24
    assert trials.read_bytes() == (out / "trials.csv").read_bytes()
    assert all(is_complete(p) for p in folder.glob("sub-*/*.mcap"))
    _assert_same_recordings(out, folder)


def test_sigkill_then_resume_equals_uninterrupted(reference_run, tmp_path):
    """A run killed with SIGKILL mid-session and resumed equals the uninterrupted run."""
    protocol, out, _ = reference_run
    folder = tmp_path / "killed"
    trials = folder / "trials.csv"
    rows = _killed_after(protocol, folder, 5)
    assert 5 <= rows < 24, "the run must be killed mid-way"
    first = folder / "sub-01/sub-01_ses-01.mcap"
    assert not is_complete(first)
    summary = _run(protocol, folder, resume=True)
    assert summary.already_done == rows and summary.already_done + summary.ran == 24
    assert trials.read_bytes() == (out / "trials.csv").read_bytes()
    assert all(is_complete(p) for p in folder.glob("sub-*/*.mcap"))
    assert not list(folder.glob("sub-*/*.interrupted"))
    _assert_same_recordings(out, folder)
    if node_reader_missing() is None:  # another MCAP implementation reads the repaired file
        result = node_validate(first)
        counts = {topic: len(frame) for topic, frame in read_topics(first).items()}
        assert result["stream"]["done"] and result["stream"]["messages"] == counts
        assert result["indexed"]["messages"] == counts


@pytest.mark.xdist_group("dask")
def test_dask_cluster_identical(reference_run, tmp_path, dask_scheduler):
    """Sessions simulated on a dask.distributed LocalCluster equal the in-process run."""
    protocol, out, _ = reference_run
    folder = tmp_path / "dask"
    _run(protocol, folder, dask=dask_scheduler)
    assert (folder / "trials.csv").read_bytes() == (out / "trials.csv").read_bytes()
    _assert_same_recordings(out, folder)


# -- one process owns a run folder -------------------------------------------------------------


def test_a_second_process_is_refused_with_the_holders_pid(tiny_protocol, tmp_path):
    from study.run.folder import RunLock

    folder = tmp_path / "held"
    script = ("import sys, time; from pathlib import Path; from study.run.folder import RunLock\n"
              "with RunLock(Path(sys.argv[1])):\n    print('locked', flush=True); time.sleep(30)\n")
    holder = subprocess.Popen([sys.executable, "-c", script, str(folder)], stdout=subprocess.PIPE,
                              text=True, cwd=REPO)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(RunFolderError, match=f"in use by process {holder.pid}; wait"):
            _run(tiny_protocol, folder, resume=True)
        with pytest.raises(RunFolderError, match=f"in use by process {holder.pid}"):
            with RunLock(folder):
                pass
    finally:
        holder.kill()
        holder.wait()
    # the kernel released the lock with the process: the folder can be used again
    summary = _run(tiny_protocol, folder, resume=True)
    assert summary.ran == summary.planned


def test_force_refuses_what_it_cannot_replace(tiny_protocol, tmp_path, monkeypatch):
    run = tmp_path / "run"
    _run(tiny_protocol, run, participants=1)
    (run / "notes.txt").write_text("mine")
    link = tmp_path / "link"
    link.symlink_to(run)
    with pytest.raises(RunFolderError, match="is a symbolic link"):
        _run(tiny_protocol, link, force=True, participants=1)
    monkeypatch.chdir(run / "sub-01")
    with pytest.raises(RunFolderError, match="current folder or one of its parents"):
        _run(tiny_protocol, run, force=True, participants=1)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(RunFolderError, match="current folder or one of its parents"):
        _run(tiny_protocol, Path("."), force=True, participants=1)
    assert (run / "notes.txt").read_text() == "mine"  # nothing was touched
    other = tmp_path / "other"
    other.mkdir()
    (other / "data.csv").write_text("1,2\n")
    with pytest.raises(RunFolderError, match="not a run folder"):
        _run(tiny_protocol, other, force=True, participants=1)
    assert sorted(p.name for p in other.iterdir()) == ["data.csv"]  # no lock left behind


def test_force_keeps_the_old_run_until_the_new_one_is_on_disk(tiny_protocol, tmp_path):
    from study.run.folder import REPLACED_FOLDER

    run = tmp_path / "run"
    _run(tiny_protocol, run, participants=1)
    # a --force killed after moving the old run aside, before the new run began
    aside = run / REPLACED_FOLDER
    aside.mkdir()
    for entry in list(run.iterdir()):
        if entry.name not in (".lock", REPLACED_FOLDER):
            entry.rename(aside / entry.name)
    with pytest.raises(RunFolderError, match="a --force was interrupted"):
        _run(tiny_protocol, run, resume=True, participants=1)
    summary = _run(tiny_protocol, run, force=True, participants=1)
    assert summary.ran == summary.planned and not aside.exists()


def _pool_processes(children: list) -> list:
    """The processes of ``children`` that are not multiprocessing's resource tracker."""
    import psutil

    out = []
    for child in children:
        try:
            if "resource_tracker" not in " ".join(child.cmdline()):
                out.append(child)
        except psutil.Error:  # ended meanwhile
            pass
    return out


@pytest.mark.long
def test_workers_die_with_a_killed_runner(tiny_protocol, tmp_path):
    import psutil

    runner = subprocess.Popen([sys.executable, "-m", "study.cli", "run", str(tiny_protocol),
                               "--out", str(tmp_path / "run"), "--jobs", "2", "--participants",
                               "40"], cwd=REPO, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        children: list = []
        # the fork server and two workers (beside multiprocessing's resource tracker)
        while time.monotonic() < deadline and len(_pool_processes(children)) < 3:
            children = psutil.Process(runner.pid).children(recursive=True)
            time.sleep(0.2)
        trials = tmp_path / "run" / "trials.csv"
        while time.monotonic() < deadline and (not trials.exists()
                                               or len(trials.read_text().splitlines()) < 3):
            time.sleep(0.1)
        assert len(children) >= 3
    finally:
        runner.send_signal(signal.SIGKILL)
        runner.wait()
    deadline = time.monotonic() + 1.5  # each worker polls its parent every 0.2 s

    def running() -> list:
        out = []
        for child in children:
            try:
                if child.status() != psutil.STATUS_ZOMBIE:  # a zombie has ended: only unreaped
                    out.append(child.pid)
            except psutil.NoSuchProcess:
                pass
        return out

    while running() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert running() == []


def test_resume_rebuilds_a_session_whose_recording_lost_finished_trials(tiny_protocol, tmp_path,
                                                                       reference_run):
    """A deleted recording and one cut to a third are rebuilt by simulating their sessions
    again, and each rebuilt trial must give its row again. Reference: the uninterrupted run of
    the same protocol (same trials.csv bytes, same messages), and the damaged file kept."""
    _, reference, _ = reference_run
    folder = tmp_path / "run"
    _run(tiny_protocol, folder)
    deleted = folder / "sub-02" / "sub-02_ses-01.mcap"
    deleted.unlink()
    cut = folder / "sub-01" / "sub-01_ses-01.mcap"
    damaged = cut.read_bytes()[: cut.stat().st_size // 3]
    cut.write_bytes(damaged)
    notes: list[str] = []
    summary = _run(tiny_protocol, folder, resume=True, notice=notes.append)
    assert summary.ran == 0 and summary.already_done == summary.planned
    assert len(notes) == 2, notes
    assert re.match(r"sub-01/sub-01_ses-01.mcap (lacks messages of trial\(s\) .*|cannot be read "
                    r".*): rebuilding it by simulating the session's 8 finished trial\(s\) again, "
                    r".*; the damaged file is kept as sub-01_ses-01.mcap.damaged$", notes[0])
    assert notes[1].startswith("sub-02/sub-02_ses-01.mcap is missing, but trials.csv has "
                               "finished trials 1-8 of its session: rebuilding it")
    assert (folder / "trials.csv").read_bytes() == (reference / "trials.csv").read_bytes()
    _assert_same_recordings(reference, folder)
    assert (cut.parent / "sub-01_ses-01.mcap.damaged").read_bytes() == damaged
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["status"] == "complete" and manifest["runs"][-1]["repaired"] == notes


@pytest.mark.parametrize("left", [b"", b"\x89MC"], ids=["empty", "cut_in_its_magic"])
def test_resume_after_a_stop_while_a_session_file_was_created(tiny_protocol, tmp_path,
                                                             reference_run, left):
    """A run stopped (SIGTERM, a kill) just after it created the second session's recording,
    before that file held its first bytes: the session has no finished trial, so resuming
    starts it afresh instead of reading the file. Reference: the uninterrupted run."""
    _, reference, _ = reference_run
    folder = tmp_path / "run"
    _run(tiny_protocol, folder)
    lines = (folder / "trials.csv").read_text().splitlines(keepends=True)
    kept = [line for line in lines if not line.startswith("sub-02,")]
    assert len(kept) < len(lines)
    (folder / "trials.csv").write_text("".join(kept))
    (folder / "sub-02" / "sub-02_ses-01.mcap").write_bytes(left)
    summary = _run(tiny_protocol, folder, resume=True)
    assert summary.ran == len(lines) - len(kept)
    assert (folder / "trials.csv").read_bytes() == (reference / "trials.csv").read_bytes()
    _assert_same_recordings(reference, folder)
    assert not list(folder.glob("sub-*/*.interrupted"))


def test_a_rebuilt_trial_must_give_its_row_again(tiny_protocol, tmp_path):
    """trials.csv rows that the protocol and seed do not give (edited by hand, or from another
    run) are not silently joined to a rebuilt recording."""
    folder = tmp_path / "run"
    _run(tiny_protocol, folder, participants=1)
    trials = folder / "trials.csv"
    lines = trials.read_text().splitlines(keepends=True)
    header = lines[0].rstrip("\n").split(",")
    cells = lines[3].rstrip("\n").split(",")
    cells[header.index("duration_s")] = "9.5"
    lines[3] = ",".join(cells) + "\n"
    trials.write_text("".join(lines))
    (folder / "sub-01" / "sub-01_ses-01.mcap").unlink()
    with pytest.raises(RunFolderError, match=r"sub-01_ses-01.mcap: rebuilding its recording, "
                                             r"trial 3 gave duration_s = '[0-9.]+' where trials.csv "
                                             r"has '9.5'; the rows did not come from this protocol"):
        _run(tiny_protocol, folder, resume=True, participants=1)
    assert json.loads((folder / "manifest.json").read_text())["status"] == "failed"
    assert trials.read_text() == "".join(lines)  # nothing the user wrote is changed


@pytest.mark.long
@pytest.mark.parametrize("jobs", [1, 2])
def test_sigterm_leaves_an_interrupted_run_that_resumes(tiny_protocol, tmp_path, reference_run,
                                                         jobs):
    """With workers, SIGTERM ends them at once (they only simulate) instead of waiting for
    their pieces: a signal that landed while the pool waited for them once left the process
    hanging at its exit."""
    import psutil

    folder = tmp_path / "run"
    runner = subprocess.Popen([sys.executable, "-m", "study.cli", "run", str(tiny_protocol),
                               "--out", str(folder), "--jobs", str(jobs)], cwd=REPO,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    trials = folder / "trials.csv"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not trials.exists()
                                           or len(trials.read_text().splitlines()) < 4):
        time.sleep(0.05)
    children = psutil.Process(runner.pid).children(recursive=True)
    runner.send_signal(signal.SIGTERM)
    sent = time.monotonic()
    _, err = runner.communicate(timeout=30)
    assert time.monotonic() - sent < 10.0
    assert runner.returncode == 143, err
    gone, alive = psutil.wait_procs(children, timeout=5.0)
    assert alive == []
    assert "terminated; finish the run with --resume" in err and "Traceback" not in err
    import json

    assert json.loads((folder / "manifest.json").read_text())["status"] == "interrupted"
    assert not list(folder.rglob("*.tmp"))
    _run(tiny_protocol, folder, resume=True)
    assert json.loads((folder / "manifest.json").read_text())["status"] == "complete"


def test_a_full_disk_fails_the_run_on_one_line(tiny_protocol, tmp_path, monkeypatch, capsys):
    import errno
    import json

    from study.cli import main
    import study.run.runner

    def full(job, report):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "run" / "x.mcap"))

    monkeypatch.setattr(study.run.runner, "run_session", full)
    assert main(["run", str(tiny_protocol), "--out", str(tmp_path / "run")]) == 1
    err = capsys.readouterr().err
    assert "x.mcap: No space left on device; free the space" in err and "Traceback" not in err
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["status"] == "failed"
    assert manifest["runs"][-1]["error"].startswith("OSError: [Errno 28]")
    monkeypatch.undo()
    _run(tiny_protocol, tmp_path / "run", resume=True)  # the space is back: --resume finishes


@pytest.mark.parametrize("number, code, fragment", [
    (30, 1, "cannot write the run folder (Read-only file system); choose a folder you can write"),
    (13, 1, "cannot write the run folder (Permission denied)"),
    (20, 2, "cannot create the run folder there (Not a directory)"),
])
def test_a_folder_the_machine_refuses_is_one_line(tiny_protocol, tmp_path, monkeypatch, capsys,
                                                  number, code, fragment):
    """A read-only or forbidden folder is the machine's doing (exit 1), a path through a file is
    the input's (exit 2); either way one line, and nothing is left behind. (The refusal is made
    by hand: the tests may run as root, whom file modes do not stop.)"""
    import os

    from study.cli import main
    import study.run.folder

    real_open = os.open

    def refuse(path, *args, **kwargs):
        if str(path).endswith(".lock"):
            raise OSError(number, os.strerror(number), str(path))
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(study.run.folder.os, "open", refuse)
    out = tmp_path / "run"
    assert main(["run", str(tiny_protocol), "--out", str(out)]) == code
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1, err
    assert not any(out.iterdir())


def test_out_naming_a_file_is_refused(tiny_protocol, tmp_path, capsys):
    from study.cli import main

    file = tmp_path / "results.csv"
    file.write_text("mine\n")
    assert main(["run", str(tiny_protocol), "--out", str(file)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err
    assert file.read_text() == "mine\n"
