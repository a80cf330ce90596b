"""Generation and its files: hostile names refused before anything is written, numbers printed
exactly, an interrupted write never leaves a broken tree, stale or edited files are found."""

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from hostile import HOSTILE, HOSTILE_TEXT
from quadgen import files
from quadgen.cli import main

ROOT = Path(__file__).resolve().parents[1]


def previous_generation(tmp_path):
    out = tmp_path / "generated"
    shutil.copytree(ROOT / "generated", out)
    return out, files.read_tree(out)


@pytest.mark.parametrize("kind", [*(f"name_{k}" for k in HOSTILE), *(f"text_{k}" for k in HOSTILE_TEXT)])
def test_hostile_names_and_texts_are_refused_before_anything_is_written(tmp_path, capsys, kind):
    out, before = previous_generation(tmp_path)
    assert main(["generate", "--model", f"tests.hostile:{kind}", "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.startswith("quadgen: ") and error.count("\n") == 1 + error.strip().count("\n")
    assert "must be one line" in error or "identifier" in error or "reserved word" in error or "clash" in error
    assert files.read_tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["generated"]


def test_float_constants_are_printed_to_read_back_exactly(tmp_path):
    # The constant changes the exported f, which the model's identities refuse: this is about printing.
    assert main(["generate", "--model", "tests.hostile:float_constant", "--identities", "", "--out", str(tmp_path),
                 "--targets", "c,numpy,casadi"]) == 0
    literal = repr(1 / 3)  # 0.3333333333333333, which 15 digits would round
    for path in ("c/quadrotor.c", "numpy/quadrotor.py", "casadi/quadrotor.py"):
        text = (tmp_path / path).read_text()
        assert literal in text, path
        assert "0.333333333333333*" not in text and "0.333333333333333 " not in text


KILLER = textwrap.dedent("""
    import os, shutil, sys
    from pathlib import Path
    from quadgen import files

    budget = int(sys.argv[2])
    def dying(original):
        def call(*args, **kwargs):
            global budget
            budget -= 1
            if budget < 0:
                os._exit(9)  # a hard stop: no cleanup, no finally
            return original(*args, **kwargs)
        return call
    Path.write_bytes = dying(Path.write_bytes)
    Path.rename = dying(Path.rename)
    shutil.copy2 = dying(shutil.copy2)
    new = {f"c/file{i}.c": f"new {i}" for i in range(4)} | {"report/r.md": "new report"}
    files.write_tree(Path(sys.argv[1]), new, replaced=["c", "report"])
""")


def test_an_interrupted_write_leaves_the_old_or_the_new_tree(tmp_path):
    script = tmp_path / "killer.py"
    script.write_text(KILLER)
    old = {f"c/file{i}.c": f"old {i}" for i in range(3)} | {"report/r.md": "old report"}
    new = {f"c/file{i}.c": f"new {i}" for i in range(4)} | {"report/r.md": "new report"}
    encoded = lambda tree: {k: v.encode() for k, v in tree.items()}  # noqa: E731
    outcomes = set()
    for budget in range(0, 12):
        out = tmp_path / f"run{budget}" / "generated"
        files.write_tree(out, old, replaced=["c", "report"])
        done = subprocess.run([sys.executable, str(script), str(out), str(budget)], capture_output=True)
        assert done.returncode in (0, 9), done.stderr
        files.recover(out)  # what the next generation does first
        tree = files.read_tree(out)
        assert tree in (encoded(old), encoded(new)), (budget, tree)
        assert files.verify(out) == []
        outcomes.add((done.returncode, tree == encoded(new)))
        files.write_tree(out, new, replaced=["c", "report"])
        assert files.read_tree(out) == encoded(new)
    assert outcomes == {(9, False), (0, True)} | ({(9, True)} & outcomes)


def test_check_finds_edited_and_stale_files_by_name(tmp_path, capsys):
    out, _ = previous_generation(tmp_path)
    assert main(["check", "--out", str(out)]) == 0
    edited = out / "c" / "quadrotor.h"
    edited.write_text(edited.read_text() + "/* a hand edit */\n")
    stale = out / "numpy" / "quadrotor.py"
    stale.write_text(stale.read_text().replace("notes 1.4", "notes 1.3"))
    (out / files.MANIFEST).write_text(files.manifest(files.read_tree(out) | {"c/quadrotor.h": (ROOT / "generated/c/quadrotor.h").read_bytes()}))
    capsys.readouterr()
    assert main(["check", "--out", str(out)]) == 1
    error = capsys.readouterr().err
    assert f"{edited}: edited since it was generated" in error
    assert f"{stale}: stale, not what the derivation generates now" in error
    (out / files.MANIFEST).unlink()
    assert main(["check", "--out", str(out)]) == 1
    assert "MANIFEST.sha256: missing" in capsys.readouterr().err


def test_malformed_parameter_file_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[params]\nm = '0.027 kg'\ng = 9.81\nl = 0.046\nk_f = 2.9e-8\nk_m = 7.2e-10\n"
                   "J1 = 1.4e-5\nJ2 = 1.4e-5\nJ3 = 2.2e-5\n")
    done = subprocess.run([sys.executable, "-m", "quadgen.cli", "params", str(bad)], capture_output=True, text=True,
                          cwd=ROOT, env={**os.environ})
    assert done.returncode == 2
    assert done.stderr == f"quadgen: {bad}: key 'params.m': expected a number, got str '0.027 kg'\n"
    assert "Traceback" not in done.stderr
