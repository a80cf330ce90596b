"""Hostile parameter and scenario files: each gets one line naming the file, from the Python API
(ParamsError, ScenarioError) and from the CLI (`quadgen: …` on stderr, exit 2), never a traceback
and never a hang (see docs/bad-input.md)."""

import contextlib
import os
import threading

import pytest

from quadgen import Params, ParamsError
from quadgen import simulate
from quadgen.cli import main
from quadgen.userfiles import LIMIT

PARAMS = """name = "test"
[params]
m = 1.0
g = 9.81
l = 0.2
k_f = 1e-6
k_m = 1e-8
J1 = 0.1
J2 = 0.1
J3 = 0.2
"""
SCENARIO = 'dt = 0.01\nduration = 0.1\nparams = "crazyflie"\n[[schedule]]\nat = 0.0\nhover = true\n'

# What goes wrong in each file, and the words that say so.
CONTENTS = {
    "an integer beyond float64": (lambda text: text.replace("m = 1.0", "m = 1" + "0" * 400).replace("dt = 0.01", "dt = 1" + "0" * 400),
                                  "expected a finite number, got an integer too large for a float (about 1e400)"),
    "an integer beyond 4300 digits": (lambda text: text + "x = 1" + "1" * 5000 + "\n",
                                      "not valid TOML: Exceeds the limit (4300 digits) for integer string conversion"),
    "arrays nested 5000 deep": (lambda text: "a = " + "[" * 5000 + "]" * 5000 + "\n" + text,
                                "not valid TOML: arrays or tables nested too deeply"),
    "tables nested 3000 deep": (lambda text: "a = " + "{b = " * 3000 + "1" + "}" * 3000 + "\n" + text,
                                "not valid TOML: arrays or tables nested too deeply"),
    "Latin-1 text": (lambda text: text.replace('"crazyflie"', '"caf\xe9"').replace('"test"', '"caf\xe9"'),
                     "not UTF-8 text: byte 0xe9 at offset"),
    "more than the limit": (lambda text: text + "#" * LIMIT, f"larger than {LIMIT} bytes (4 MiB)"),
}


def check_params(path):
    with pytest.raises(ParamsError) as caught:
        Params.from_toml(path)
    return str(caught.value)


def check_scenario(path):
    with pytest.raises(simulate.ScenarioError) as caught:
        simulate.load(path)
    return str(caught.value)


KINDS = {"params": (PARAMS, check_params, "params"), "scenario": (SCENARIO, check_scenario, "simulate")}


@contextlib.contextmanager
def unblocked(fifo, seconds=10):
    """A reader that still waits on `fifo` after `seconds` gets a writer, and so an end of file:
    a test of a reader that blocks then fails instead of hanging. (An alarm would not do: the
    signal may go to a worker thread and leave the blocked open() uninterrupted.)"""
    done, rescued = threading.Event(), []

    def rescue():
        while not done.wait(seconds):
            with contextlib.suppress(OSError):  # ENXIO: no reader waits
                os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
                rescued.append(fifo)

    watchdog = threading.Thread(target=rescue, daemon=True)
    watchdog.start()
    try:
        yield
    finally:
        done.set()
        watchdog.join()
    assert not rescued, f"blocked reading {fifo} for {seconds} s"


def one_line_from_both(kind, path, expected, capsys, tmp_path, fifo=None):
    """The Python API's error and the CLI's, each one line naming the file; returns the API's."""
    _, check, command = KINDS[kind]
    with unblocked(fifo) if fifo else contextlib.nullcontext():
        message = check(path)
        status = main([command, str(path), *(["--out", str(tmp_path / "out")] if command == "simulate" else [])])
    assert message.startswith(f"{path}: ") and expected in message and "\n" not in message, message
    error = capsys.readouterr().err
    assert status == 2 and error == f"quadgen: {message}\n", error
    return message


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("content", CONTENTS)
def test_hostile_contents_get_one_line(kind, content, tmp_path, capsys):
    change, expected = CONTENTS[content]
    path = tmp_path / f"{kind}.toml"
    path.write_bytes(change(KINDS[kind][0]).encode("latin-1"))
    one_line_from_both(kind, path, expected, capsys, tmp_path)


def test_the_byte_offset_and_line_of_bad_utf8_are_named(tmp_path):
    path = tmp_path / "p.toml"
    path.write_bytes(PARAMS.replace('"test"', '"caf\xe9"').encode("latin-1"))
    offset = PARAMS.index('"test"') + 4
    assert check_params(path).endswith(f"byte 0xe9 at offset {offset} (line 1): invalid continuation byte")


@pytest.mark.parametrize("kind", KINDS)
def test_a_fifo_is_refused_without_blocking(kind, tmp_path, capsys):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    one_line_from_both(kind, fifo, "not a regular file (a FIFO)", capsys, tmp_path, fifo=fifo)


@pytest.mark.parametrize("kind", KINDS)
def test_dev_zero_is_refused_without_reading(kind, tmp_path, capsys):
    one_line_from_both(kind, "/dev/zero", "not a regular file (a character device)", capsys, tmp_path)


@pytest.mark.parametrize("kind", KINDS)
def test_a_folder_is_refused(kind, tmp_path, capsys):
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    one_line_from_both(kind, folder, "not a regular file (a folder)", capsys, tmp_path)


def test_a_file_of_exactly_the_limit_is_read(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text(PARAMS + "#" * (LIMIT - len(PARAMS) - 1) + "\n")
    assert path.stat().st_size == LIMIT
    assert Params.from_toml(path).name == "test"


def test_a_parameter_file_named_by_a_scenario_is_read_the_same_way(tmp_path, capsys):
    os.mkfifo(tmp_path / "fifo.toml")
    (tmp_path / "latin.toml").write_bytes(PARAMS.replace('"test"', '"caf\xe9"').encode("latin-1"))
    for name, expected in (("fifo.toml", "not a regular file (a FIFO)"), ("latin.toml", "not UTF-8 text: byte 0xe9")):
        scenario = tmp_path / "s.toml"
        scenario.write_text(SCENARIO.replace('"crazyflie"', f'"{name}"'))
        message = one_line_from_both("scenario", scenario, expected, capsys, tmp_path, fifo=tmp_path / "fifo.toml")
        assert message.startswith(f"{scenario}: key 'params': {tmp_path / name}: "), message


def test_a_file_name_with_escapes_is_printed_escaped(tmp_path, capsys):
    path = tmp_path / "\x1b[2Jbad\x07.toml"  # a file name cannot hold NUL
    path.write_text("[params")
    assert main(["params", str(path)]) == 2
    error = capsys.readouterr().err
    assert "\x1b" not in error and "\x07" not in error
    assert f"{tmp_path}/\\x1b[2Jbad\\x07.toml: not valid TOML" in error
