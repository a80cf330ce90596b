"""Hostile uses of `quadgen study`: `--resume` takes only whole chunks flown from the same inputs
(a parameter file edited, another backend, a folder of an earlier format, chunks cut short,
truncated, junk or a pickle), one study writes into a folder at a time (a SIGKILLed one blocks
nothing) and removes what killed ones left, `--out` and `--scheduler` are refused before anything
flies, a full disk and Ctrl-C at any moment are one line, draws that a float64 cannot hold are
refused, and a flight that fails on its attitude alone is a failure."""

from __future__ import annotations

import os
import pickle
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import quadgen
from quadgen.files import temporary_beside
from quadgen.study import chunks, flights, folder
from quadgen.study.cluster import reach
from quadgen.study.draws import draw
from quadgen.study.run import run
from quadgen.study.spec import StudyError, load
from test_study import QUADGEN, same, small


def one_line(done: subprocess.CompletedProcess, code: int = 2) -> str:
    """The one line a refused or stopped command printed on stderr (after any progress bar)."""
    assert done.returncode == code, done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    last = done.stderr.rstrip("\n").split("\n")[-1]
    assert "quadgen: " in last, done.stderr
    return last[last.rindex("quadgen: "):]  # a progress bar stopped mid-line may precede it


def vehicle_file(folder_: Path, m: float) -> Path:
    """The Crazyflie's parameter file with mass m."""
    crazyflie = quadgen.Params.preset("crazyflie")
    names = quadgen.load(airframe="x").metadata.NAMES["p"]
    path = folder_ / "vehicle.params.toml"
    path.write_text("\n".join(['name = "vehicle"', 'airframe = "x"', "[params]",
                               *(f"{name} = {m if name == 'm' else getattr(crazyflie, name)!r}" for name in names),
                               "[rotor_speed]", f"min = {crazyflie.sigma_min!r}", f"max = {crazyflie.sigma_max!r}"]) + "\n")
    return path


# --- the fingerprint: every input the flights depend on ---

def test_resume_refuses_chunks_flown_with_another_parameter_file(tmp_path):
    """The study file names vehicle.params.toml; its m edited between the run and --resume would
    mix two vehicles. Unedited, the same --resume takes every chunk."""
    vehicle = vehicle_file(tmp_path, quadgen.Params.preset("crazyflie").m)
    path = small(tmp_path, flights=50, chunk=25)
    path.write_text(path.read_text().replace('params = "crazyflie"', f'params = "{vehicle.name}"'))
    out = tmp_path / "out"
    first = run(path, out=out)
    same(run(path, out=out, resume=True).columns, first.columns)
    vehicle_file(tmp_path, 0.030)
    with pytest.raises(StudyError, match="holds chunks of another study"):
        run(path, out=out, resume=True)
    done = subprocess.run([*QUADGEN, "study", str(path), "--out", str(out), "--resume"], capture_output=True, text=True)
    assert "holds chunks of another study (or of this file, a file it names" in one_line(done)


def test_resume_refuses_chunks_flown_by_another_backend(tmp_path):
    """The model's code is in the fingerprint: chunks the extension flew are not NumPy's."""
    path = small(tmp_path, flights=30, chunk=10)
    out = tmp_path / "out"
    run(path, out=out)
    with pytest.raises(StudyError, match="holds chunks of another study"):
        run(path, out=out, resume=True, backend="numpy")


def test_resume_refuses_chunks_flown_by_another_version_of_quadgen(tmp_path):
    """quadgen's version is in the fingerprint: the same chunks, resumed where Python finds a
    quadgen 9.9.9 installed first, are another study's."""
    path = small(tmp_path, flights=30, chunk=10)
    out = tmp_path / "out"
    run(path, out=out)
    installed = tmp_path / "site" / "quadgen-9.9.9.dist-info"
    installed.mkdir(parents=True)
    (installed / "METADATA").write_text("Metadata-Version: 2.1\nName: quadgen\nVersion: 9.9.9\n")
    command = [*QUADGEN, "study", str(path), "--out", str(out), "--resume"]
    done = subprocess.run(command, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(installed.parent)})
    assert "holds chunks of another study" in one_line(done)
    assert subprocess.run(command, capture_output=True, text=True).returncode == 0  # this version's: taken


def test_resume_refuses_a_folder_of_the_earlier_format(tmp_path):
    """Chunks as quadgen wrote them before (the study file's hash alone, no record of rows):
    refused in one line that says why and what to do."""
    path = small(tmp_path, flights=30, chunk=10)
    study = load(path)
    columns = run(study).columns
    out = tmp_path / "out"
    (out / chunks.FOLDER).mkdir(parents=True)
    np.savez(chunks.path_of(out, 0, 10), fingerprint=np.array("0123456789abcdef"),
             **{f"column.{name}": values[:10] for name, values in columns.items()})
    done = subprocess.run([*QUADGEN, "study", str(path), "--out", str(out), "--resume"], capture_output=True, text=True)
    line = one_line(done)
    assert "written by an earlier quadgen" in line and "fly the study again into another --out" in line
    assert sorted(p.name for p in (out / chunks.FOLDER).iterdir()) == ["000000000000-000000000010.npz"]


# --- only whole chunks ---

def _cut_short(path: Path, out: Path, study, fingerprint: str) -> str:
    """The chunk rewritten by the chunks' own writer, with its name and fingerprint, but half its rows."""
    columns = chunks.read(path)
    half = {name: values[:12] for name, values in columns.items() if name != "paths"}
    chunks.write(out, fingerprint, 25, 50, half)
    return "12 of its 25 rows"


def _edited(path: Path, out: Path, study, fingerprint: str) -> str:
    """One number of one column changed, the record kept."""
    with np.load(path) as data:
        arrays = {name: data[name] for name in data.files}
    arrays["column.max_position_error"] = arrays["column.max_position_error"] * 0.5
    np.savez(path, **arrays)
    return "checksum"


def _truncated(path: Path, out: Path, study, fingerprint: str) -> str:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return "unreadable: File is not a zip file"


def _pickle(path: Path, out: Path, study, fingerprint: str) -> str:
    """A pickle that, unpickled, would make a file: it is never unpickled."""
    path.write_bytes(pickle.dumps(_Touch(str(out.parent / "unpickled"))))
    return "contains pickled"


class _Touch:
    def __init__(self, marker: str):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (Path(self.marker),))


def _npy(path: Path, out: Path, study, fingerprint: str) -> str:
    with path.open("wb") as file:
        np.save(file, np.arange(25.0))
    return "not an .npz archive"


def _fifo(path: Path, out: Path, study, fingerprint: str) -> str:
    path.unlink()
    os.mkfifo(path)  # read, it would block for ever
    return "not a regular file"


@pytest.mark.parametrize("damage", [_cut_short, _edited, _truncated, _pickle, _npy, _fifo])
def test_resume_flies_again_a_chunk_that_is_not_whole(tmp_path, capsys, damage):
    """The chunk [25, 50) damaged: `--resume` says so and flies its flights again, the others are
    taken, and every row is that of an undisturbed run."""
    path = small(tmp_path, flights=60, chunk=25)
    study = load(path)
    out = tmp_path / "out"
    reference = run(study, out=out)
    fingerprint = chunks.fingerprint(flights.plan(study), "extension")
    damaged = chunks.path_of(out, 25, 50)
    reason = damage(damaged, out, study, fingerprint)
    capsys.readouterr()
    resumed = run(study, out=out, resume=True, progress=True)
    said = capsys.readouterr().err
    assert f"{damaged}: not a whole chunk (" in said and reason in said and "its 25 flights are flown again" in said
    same(resumed.columns, reference.columns)
    for name in reference.paths:
        assert np.array_equal(resumed.paths[name], reference.paths[name]), name
    assert set(chunks.finished(out, study, fingerprint)) == set(chunks.grid(study))
    assert not (tmp_path / "unpickled").exists()


# --- one study per folder ---

def _started(path: Path, out: Path) -> subprocess.Popen:
    """A CLI study into `out`, once it holds the folder."""
    child = subprocess.Popen([*QUADGEN, "study", str(path), "--out", str(out)], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True)
    lock = out / folder.LOCK
    deadline = time.monotonic() + 120
    while not (lock.is_file() and lock.read_text()) and time.monotonic() < deadline:
        time.sleep(0.01)
    return child


def test_a_second_study_into_a_folder_is_refused_and_a_killed_one_blocks_nothing(tmp_path):
    """Refused at once, while the first still flies, in one line naming it; SIGKILLed, the first
    holds the folder no more."""
    path = small(tmp_path, flights=100000, chunk=1000)  # killed long before it ends
    path.write_text(path.read_text().replace("duration = 1.0", "duration = 3.0"))
    out = tmp_path / "out"
    first = _started(path, out)
    second = subprocess.run([*QUADGEN, "study", str(path), "--out", str(out)], capture_output=True, text=True)
    still_running = first.poll() is None
    first.kill()  # SIGKILL: no handler runs, the kernel drops its lock
    first.communicate()
    assert still_running
    line = one_line(second)
    assert f"{out}: another quadgen study is writing into this folder (pid {first.pid} on {socket.gethostname()}, " \
           f"started " in line and "wait for it to end, or choose another --out" in line
    with folder.claimed(out):  # free again, though the lock file still names the killed study
        assert (out / folder.LOCK).read_text().startswith(f"pid {os.getpid()} ")


def test_a_sigkilled_study_is_resumed_into_the_same_folder(tmp_path):
    """Killed mid-study, its lock is gone with it: --resume into the same folder gives the rows
    of an undisturbed run."""
    path = small(tmp_path, flights=6000, chunk=200)
    path.write_text(path.read_text().replace("duration = 1.0", "duration = 3.0"))
    out = tmp_path / "out"
    first = _started(path, out)
    deadline = time.monotonic() + 120
    while len(list((out / chunks.FOLDER).glob("*.npz"))) < 2 and time.monotonic() < deadline:
        time.sleep(0.01)
    first.kill()
    first.communicate()
    assert (out / folder.LOCK).read_text().startswith(f"pid {first.pid} ")  # what it wrote, no longer locked
    resumed = subprocess.run([*QUADGEN, "study", str(path), "--out", str(out), "--resume"], capture_output=True,
                             text=True)
    assert resumed.returncode == 0, resumed.stderr
    import pyarrow.parquet as pq

    table = pq.read_table(out / "flights.parquet").to_pydict()
    same({name: np.array(values) for name, values in table.items()}, run(load(path)).columns)


def test_the_hold_is_re_entrant_in_a_thread_and_refuses_another_thread(tmp_path):
    path = small(tmp_path, flights=20, chunk=10)
    out = tmp_path / "out"
    refused = []
    with folder.claimed(out):
        run(path, out=out)  # run takes the hold it is given

        def other():
            try:
                with folder.claimed(out):
                    pass
            except StudyError as error:
                refused.append(str(error))

        thread = threading.Thread(target=other)
        thread.start()
        thread.join()
    assert len(refused) == 1 and f"(pid {os.getpid()} on " in refused[0]
    with folder.claimed(out):  # released
        pass


def test_a_study_removes_the_temporaries_that_killed_runs_left_and_nothing_else(tmp_path):
    """Files named as `temporary_beside` names them, in the folder and its folders, are what a
    run killed between a write and its rename leaves; the user's files, even ending in .tmp, stay."""
    path = small(tmp_path, flights=20, chunk=10)
    out = tmp_path / "out"
    left = []
    for place in (out / "flights.parquet", out / chunks.FOLDER / "000000000000-000000000010.npz",
                  out / "worst" / "flight-3.toml"):
        place.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = temporary_beside(place)
        os.write(handle, b"half a file")
        os.close(handle)
        left.append(temporary)
    mine = [out / "notes.tmp", out / ".notes.tmp", out / ".flights.parquet.draft.tmp"]
    for path_ in mine:
        path_.write_text("mine")
    done = subprocess.run([*QUADGEN, "study", str(path), "--out", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert f"quadgen: removed 3 temporary files that a stopped study left in {out}" in done.stderr
    assert not any(p.exists() for p in left) and all(p.read_text() == "mine" for p in mine)
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp") and p not in mine]


def test_a_ctrl_c_while_a_file_is_written_comes_after_it_and_leaves_no_temporary(tmp_path):
    """A Ctrl-C that lands inside a study's write (here: at each of its steps) waits for the
    file to be whole and in its place, then stops the study; no temporary is left beside it."""
    from quadgen.study.replaced import replaced

    target = tmp_path / "chunk.npz"
    for moment in range(3):
        def write(file, moment=moment):
            for step in range(3):
                if step == moment:
                    os.kill(os.getpid(), signal.SIGINT)
                file.write(bytes([step]) * 4)

        with pytest.raises(KeyboardInterrupt):
            replaced(target, write, durable=True)
        assert target.read_bytes() == b"\0" * 4 + b"\1" * 4 + b"\2" * 4
        assert sorted(p.name for p in tmp_path.iterdir()) == ["chunk.npz"]


# --- refused before anything flies ---

@pytest.mark.parametrize("kind, message", [
    ("file", "a file, not a folder; a study writes its results into a folder: choose another --out"),
    ("device", "/dev/null: a character device, not a folder"),
    ("below a file", "a path below a file, not a folder; choose another --out"),
    ("dangling link", "a symbolic link to "),
])
def test_an_out_that_cannot_be_a_folder_is_refused_before_anything_flies(tmp_path, kind, message):
    path = small(tmp_path, flights=20, chunk=10)
    (tmp_path / "a file").write_text("mine")
    (tmp_path / "link").symlink_to(tmp_path / "nowhere")
    out = {"file": tmp_path / "a file", "device": Path("/dev/null"), "below a file": tmp_path / "a file" / "out",
           "dangling link": tmp_path / "link"}[kind]
    before = sorted(p.name for p in tmp_path.iterdir())
    done = subprocess.run([*QUADGEN, "study", str(path), "--out", str(out)], capture_output=True, text=True)
    assert message in one_line(done) and "flight/s" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before and (tmp_path / "a file").read_text() == "mine"
    assert (tmp_path / "link").is_symlink() and not (tmp_path / "nowhere").exists()


def test_a_full_disk_is_one_line_and_keeps_the_chunks_written(tmp_path):
    """A real file system that fills up: a 300 kB tmpfs, mounted in a user and mount namespace of
    its own (no root needed where unprivileged namespaces are allowed)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    probe = subprocess.run(["unshare", "--user", "--map-root-user", "--mount", "sh", "-c",
                            f"mount -t tmpfs -o size=300k tmpfs '{disk}'"], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"no tmpfs of our own here (unshare: {probe.stderr.strip() or probe.returncode})")
    path = small(tmp_path, flights=600, chunk=100)
    out = disk / "out"
    command = " ".join(f"'{part}'" for part in [*QUADGEN, "study", str(path), "--out", str(out)])
    script = f"mount -t tmpfs -o size=300k tmpfs '{disk}' && {command}; code=$?; ls -a '{out / chunks.FOLDER}'; exit $code"
    done = subprocess.run(["unshare", "--user", "--map-root-user", "--mount", "sh", "-c", script], capture_output=True,
                          text=True)
    line = one_line(done)
    assert "No space left on device" in line and "chunks are kept in" in line and "--resume" in line
    kept = [name for name in done.stdout.split() if chunks.NAME.fullmatch(name)]
    assert 1 <= len(kept) < 6 and f"{len(kept)} of 6 chunks are kept" in line
    assert not [name for name in done.stdout.split() if name.endswith(".tmp")]  # the half-written one removed


def _listening(reply: bytes | None) -> str:
    """The address of a TCP listener on this host that accepts and then sends `reply` (None: nothing, ever)."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(16)
    if reply is not None:
        def answer():
            while True:
                connection, _ = server.accept()
                connection.sendall(reply)
        threading.Thread(target=answer, daemon=True).start()
    _listening.kept.append(server)
    return f"tcp://127.0.0.1:{server.getsockname()[1]}"


_listening.kept = []


def _closed_port() -> str:
    with socket.socket() as free:
        free.bind(("127.0.0.1", 0))
        return f"tcp://127.0.0.1:{free.getsockname()[1]}"


@pytest.mark.parametrize("scheduler, timeout, message", [
    ("not-a-url", "0.5", "--scheduler not-a-url: expected PROTOCOL://HOST:PORT (e.g. tcp://10.0.0.1:8786)"),
    ("inproc://x", "0.5", "--scheduler inproc://x: an inproc address names a scheduler inside one process"),
    ("carrier-pigeon://loft:1", "0.5", "PROTOCOL one of tcp, tls"),
    ("closed port", "0.5", "no Dask scheduler answered within 0.5 s (QUADGEN_SCHEDULER_TIMEOUT)"),
    ("silent", "0.5", "no Dask scheduler answered within 0.5 s (QUADGEN_SCHEDULER_TIMEOUT)"),
    ("web server", "0.5", "what answered is not a Dask scheduler"),
    ("tcp://127.0.0.1:1", "soon", "QUADGEN_SCHEDULER_TIMEOUT: expected a number of seconds > 0, got soon"),
])
def test_a_scheduler_that_is_not_one_is_one_line_with_nothing_written(tmp_path, scheduler, timeout, message):
    """Checked, and reached within QUADGEN_SCHEDULER_TIMEOUT (shortened here), before the folder
    is made. Dask's own connect would wait for ever on the silent listener, and read a web
    server's reply as a frame of exabytes."""
    pytest.importorskip("distributed")
    address = {"closed port": _closed_port, "silent": lambda: _listening(None),
               "web server": lambda: _listening(b"HTTP/1.1 400 Bad Request\r\n\r\n")}.get(scheduler, lambda: scheduler)()
    path = small(tmp_path, flights=20, chunk=10)
    out = tmp_path / "out"
    done = subprocess.run([*QUADGEN, "study", str(path), "--out", str(out), "--scheduler", address], capture_output=True,
                          text=True, env={**os.environ, "QUADGEN_SCHEDULER_TIMEOUT": timeout})
    assert message in one_line(done)
    assert not out.exists()


def test_a_real_scheduler_is_reached_within_a_short_timeout(monkeypatch):
    distributed = pytest.importorskip("distributed")
    monkeypatch.setenv("QUADGEN_SCHEDULER_TIMEOUT", "2")
    with distributed.LocalCluster(n_workers=1, processes=False, protocol="tcp", dashboard_address=None) as cluster:
        reach(cluster.scheduler_address)


def _interrupted(path: Path, out: Path, when, *options: str) -> subprocess.CompletedProcess:
    """A CLI study sent SIGINT: `when(child)` waits for the moment (the child has imported the CLI
    when it starts, then runs the console script's entry point)."""
    code = ("import sys, quadgen.cli, quadgen.cli_entry; print('ready', flush=True); sys.argv[0] = 'quadgen'; "
            "sys.exit(quadgen.cli_entry.main())")
    child = subprocess.Popen([sys.executable, "-c", code, "study", str(path), "--out", str(out), *options],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.default_int_handler))
    assert child.stdout.readline() == b"ready\n"
    seen = when(child)
    child.send_signal(signal.SIGINT)
    stdout, stderr = child.communicate(timeout=120)  # returns once every worker, holding stderr too, is gone
    return subprocess.CompletedProcess(child.args, child.returncode, stdout.decode(), seen + stderr.decode())


def _finished_before(done: subprocess.CompletedProcess) -> bool:
    """Whether the study had written everything when the signal came: then, as Python exits, it
    ends the process at once (-SIGINT), without a handler's traceback."""
    if done.returncode not in (0, -signal.SIGINT):
        return False
    assert "Traceback" not in done.stderr and "success " in done.stdout and "wrote " in done.stdout, done.stderr
    return True


def _after(seconds: float):
    def wait(child) -> str:
        time.sleep(seconds)
        return ""
    return wait


def _at_the_end(child) -> str:
    """Once the progress bar shows every flight flown: the cluster is being closed."""
    seen = b""
    while b"100%" not in seen:
        byte = child.stderr.read(1)
        assert byte, seen
        seen += byte
    return seen.decode()


def _stopped_in_one_line(done: subprocess.CompletedProcess, chunks: int) -> None:
    line = one_line(done, 130)
    assert line in ("quadgen: interrupted", "quadgen: interrupted; nothing was done",
                    "quadgen: interrupted; nothing was flown") or (
        line.startswith("quadgen: interrupted; ") and f" of {chunks} chunks are kept in " in line and "--resume" in line)
    assert "Exception ignored" not in done.stderr, done.stderr  # a Ctrl-C Python reported and dropped


@pytest.mark.parametrize("seconds", [0.2, 0.4, 0.8])
def test_ctrl_c_at_any_moment_of_a_study_is_one_line(tmp_path, seconds):
    """From reading the file to writing the results (the first instants of a command: the test
    below): exit 130, one line, no traceback."""
    path = small(tmp_path, flights=3000, chunk=100)
    done = _interrupted(path, tmp_path / "out", _after(seconds))
    if _finished_before(done):
        return
    _stopped_in_one_line(done, 30)


CONSOLE_SCRIPT = Path(sys.executable).with_name("quadgen")  # what pip made of [project.scripts]
# A setting: how many instants of the start the test below sends Ctrl-C at (more: a finer sweep).
INSTANTS = int(os.environ.get("QUADGEN_CTRL_C_INSTANTS", "12"))
START = 1.2  # s swept: Python's start, the imports, the file read, the design, the first chunks


def _in_pythons_own_start(done: subprocess.CompletedProcess) -> bool:
    """Whether the signal came before the entry point's first line ran (docs/study.md): the
    process ended by it with nothing said (Python had not yet put in its handler), or Python's own
    report of a KeyboardInterrupt while it imported `site`, or while the console script imported
    the entry point (its first frame the script's import, none the entry point's main)."""
    if done.returncode == 1 and "Fatal Python error: init_import_site" in done.stderr:
        return True
    frames = re.findall(r'^  File "([^"]*)", line \d+, in (.*)$', done.stderr, flags=re.MULTILINE)
    reported = done.stderr.startswith("Traceback") and done.stderr.rstrip().endswith("\nKeyboardInterrupt")
    importing = bool(frames) and frames[0] == (str(CONSOLE_SCRIPT), "<module>") and "from quadgen.cli_entry import " \
        "main" in done.stderr and not any(Path(file).name == "cli_entry.py" and function == "main" for file, function in frames)
    return done.returncode == -signal.SIGINT and (not done.stderr or reported and importing)


@pytest.mark.skipif(not CONSOLE_SCRIPT.exists(), reason="needs the console script (pip install quadgen)")
@pytest.mark.parametrize("instant", range(INSTANTS))
def test_ctrl_c_at_any_instant_of_the_commands_start_is_one_line(tmp_path, instant):
    """The console script sent SIGINT at one of INSTANTS instants evenly spread over its first
    START seconds, from the process's start: as NumPy, the extension and the CLI load, as the
    parser imports, in importlib's weak-reference callbacks (where Python would print it and drop
    it), as the file is read, the LQR designed, the first chunks flown. The study lasts longer
    than that, so a Ctrl-C dropped anywhere would let it finish: exit 0 fails."""
    path = small(tmp_path, flights=6000, chunk=200)
    child = subprocess.Popen([str(CONSOLE_SCRIPT), "study", str(path), "--out", str(tmp_path / "out")],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.default_int_handler))
    time.sleep(START * instant / INSTANTS)
    child.send_signal(signal.SIGINT)
    stdout, stderr = child.communicate(timeout=120)
    done = subprocess.CompletedProcess(child.args, child.returncode, stdout, stderr)
    if not _in_pythons_own_start(done):
        _stopped_in_one_line(done, 30)


DROPPED = """
import os, signal, sys, time
from quadgen import ctrl_c

ctrl_c.installed()


class Dropping:
    def __del__(self):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.01)  # the handler runs here, in __del__, where Python reports what it raises and drops it


stopped = 0
for _ in range(20):
    try:
        Dropping()
        deadline = time.monotonic() + 2  # a bound for a Ctrl-C lost; one sent again comes in AGAIN = 50 ms
        while time.monotonic() < deadline:
            pass
    except KeyboardInterrupt:
        stopped += 1
print(stopped)
"""


def test_a_ctrl_c_python_would_drop_comes_again_and_stops_the_main_code():
    """A Ctrl-C that lands in a `__del__` (as in importlib's weak-reference callbacks) is sent
    again and raised in the code running after it, twenty times of twenty; never in the
    unraisable hook itself, where it would be lost (`Exception ignored in sys.unraisablehook`)."""
    done = subprocess.run([sys.executable, "-c", DROPPED], capture_output=True, text=True, timeout=120,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.default_int_handler))
    assert (done.stdout, done.stderr) == ("20\n", "")


@pytest.mark.parametrize("moment", [0.2, 0.5, 0.8, 1.2, "at the end"])
def test_ctrl_c_while_dask_starts_or_closes_is_one_line(tmp_path, moment):
    """A LocalCluster stopped while it starts or closes would leave Dask's exit handler a
    traceback: Ctrl-C waits until it is up (or closed), then stops the study in one line."""
    pytest.importorskip("distributed")
    path = small(tmp_path, flights=600, chunk=50)
    when = _at_the_end if moment == "at the end" else _after(moment)
    done = _interrupted(path, tmp_path / "out", when, "--workers", "1")
    if moment != "at the end" and _finished_before(done):
        return
    line = one_line(done, 130)
    assert line.startswith("quadgen: interrupted; ") and "--resume" in line


# --- draws a float64 cannot hold, cuts that keep nothing, the metrics' keys ---

@pytest.mark.parametrize("old, new, message", [
    ("m = { relative = 0.15 }", "m = { normal = 1e308 }",
     "key 'vary.params.m.normal': 1e+308 draws values beyond a float64's range (about ±1.8e308); narrow it"),
    ("w3 = { uniform = [-3.0, 3.0] }", "w3 = { uniform = [-1e308, 1e308] }",
     "key 'vary.start.w3.uniform': [-1e+308, 1e+308] draws values beyond a float64's range"),
    ("m = { relative = 0.15 }", "m = { relative = 1e308 }", None),
    ("J1 = { normal = 2e-6, min = 5e-6 }", "J1 = { normal = 2e-6, min = 5e-6, max = 1e-6 }",
     "key 'vary.params.J1': min = 5e-06 is above max = 1e-06; swap them"),
    ("theta2 = { normal = 0.15 }", "theta2 = { normal = 0.15, min = 0.5, max = -0.5 }",
     "key 'vary.start.theta2': min = 0.5 is above max = -0.5; swap them"),
    ("J1 = { normal = 2e-6, min = 5e-6 }", "J1 = { normal = 2e-6, max = -1e-6 }",
     "key 'vary.params.J1': 0 of the distribution lies within what J1 admits (> 0)"),
    ("settle_band = 0.05", "settle_band = -1", "key 'metrics.settle_band': must be > 0 (m), got -1.0"),
    ("settle_band = 0.05", 'settle_band = "0.1"', "key 'metrics.settle_band': expected a number, got str '0.1'"),
])
def test_draws_beyond_a_float64_and_cuts_that_keep_nothing_are_refused_by_key(tmp_path, old, new, message):
    """Refused as the file is read, naming the file and the key; a wide distribution that a
    float64 holds (relative = 1e308 of m = 0.028 kg) is taken, and every draw of it is finite."""
    path = small(tmp_path, flights=200)
    body = path.read_text()
    assert old in body
    path.write_text(body.replace(old, new, 1))
    if message is None:
        drawn = draw(load(path), 0, 200)
        assert all(np.isfinite(values).all() for values in drawn.values()) and (drawn["p.m"] > 0).all()
        return
    with pytest.raises(StudyError) as error:
        load(path)
    assert str(error.value) == f"{path}: {message}" or str(error.value).startswith(f"{path}: {message}")
    done = subprocess.run([*QUADGEN, "study", str(path), "--out", str(tmp_path / "out")], capture_output=True,
                          text=True)
    assert message in one_line(done) and not (tmp_path / "out").exists()


# --- the success test's attitude bound ---

def test_a_flight_that_fails_on_its_attitude_alone_is_a_failure(tmp_path):
    """Hover from a start tilted by about 0.2 rad: the LQR rights every vehicle within centimetres
    of its place, so the position bound of 0.5 m holds, and whether a flight succeeds is whether
    its largest tilt, found here from its path, stays within the attitude bound of 0.2 rad."""
    path = small(tmp_path, flights=40, chunk=40)
    body = path.read_text().replace("[start]\nq1 = 0.5\n", "[start]\ntheta2 = 0.2\n")
    body = body.replace("save_paths = 4", "save_paths = 40")
    success = body[body.index("[success]"):].split("\n[")[0]  # bounds alone: a start at the setpoint has no overshoot
    body = body.replace(success, "[success]\nposition_bound = 0.5\nattitude_bound = 0.2\n")
    body = body.replace("theta2 = { normal = 0.15 }", "theta2 = { normal = 0.03 }")
    path.write_text(body)
    results = run(path)
    x = results.paths["x"]
    names = quadgen.load(airframe="x").state_names
    position = np.sqrt(sum(x[..., names.index(q)] ** 2 for q in ("q1", "q2", "q3"))).max(axis=1)
    yaw = np.angle(np.exp(1j * x[..., names.index("theta1")]))
    tilt = np.max([np.abs(yaw), np.abs(x[..., names.index("theta2")]), np.abs(x[..., names.index("theta3")])],
                  axis=0).max(axis=1)
    assert position.max() < 0.5  # the position bound holds for every flight
    expected = tilt <= 0.2
    assert 5 <= np.count_nonzero(~expected) <= 35  # some fail on attitude, some do not
    assert np.array_equal(results.columns["success"], expected)
    assert results.summary.successes == np.count_nonzero(expected)


def test_a_quaternion_flight_that_fails_on_its_attitude_alone_is_a_failure(tmp_path):
    """The same on x_full (crazyflie_full): vehicles started level at the setpoint, tumbling at
    rates of about 6 rad/s, stay within the position bound; whether a flight succeeds is whether
    its largest rotation from the setpoint's attitude, 2 atan2(|vec q|, |w|) of its quaternion path
    (the setpoint's quaternion is 1), stays within the attitude bound of 0.3 rad."""
    body = (Path(__file__).resolve().parents[1] / "examples" / "crazyflie_full_study.toml").read_text()
    start = body[body.index("[start]"):body.index("[controller]")]
    success = body[body.index("[success]"):]
    for old, new in ((start, "[start]\n\n"), (success, "[success]\nposition_bound = 0.5\nattitude_bound = 0.3\n"),
                     ("flights = 1000", "flights = 40"), ("chunk = 500", "chunk = 40"), ("save_paths = 2", "save_paths = 40"),
                     ("duration = 4.0", "duration = 1.0"), ("w1 = { normal = 1.0 }", "w1 = { normal = 6.0 }"),
                     ("w2 = { normal = 1.0 }", "w2 = { normal = 6.0 }")):
        assert old in body
        body = body.replace(old, new)
    path = tmp_path / "tumbling.toml"
    path.write_text(body)
    results = run(path)
    x = results.paths["x"]
    names = quadgen.load(airframe="x_full").state_names
    position = np.linalg.norm(x[..., [names.index(q) for q in ("q1", "q2", "q3")]], axis=-1).max(axis=1)
    w, vector = x[..., names.index("quat_w")], x[..., [names.index(f"quat_{axis}") for axis in "xyz"]]
    rotation = (2 * np.arctan2(np.linalg.norm(vector, axis=-1), np.abs(w))).max(axis=1)
    assert position.max() < 0.5
    expected = rotation <= 0.3
    assert 5 <= np.count_nonzero(~expected) <= 35
    assert np.array_equal(results.columns["success"], expected)
