"""Generation and its files: hostile names refused before anything is written, numbers printed
exactly, an interrupted write never leaves a broken tree, stale or edited files are found."""

import os
import shutil
import stat
import subprocess
import sys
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
    assert main(["generate", "--model", "tests.hostile:float_constant", "--out", str(tmp_path),
                 "--targets", "c,numpy,casadi"]) == 0
    literal = repr(1 / 3)  # 0.3333333333333333, which 15 digits would round
    for path in ("c/quadrotor.c", "numpy/quadrotor.py", "casadi/quadrotor.py"):
        text = (tmp_path / path).read_text()
        assert literal in text, path
        assert "0.333333333333333*" not in text and "0.333333333333333 " not in text


INTERRUPTED = Path(__file__).with_name("interrupted_write.py")


def write_source(folder, tree):
    """A tree of files on disk, for the interrupted writer to write elsewhere."""
    for path, text in tree.items():
        (folder / path).parent.mkdir(parents=True, exist_ok=True)
        (folder / path).write_text(text)
    return folder


def test_an_interrupted_write_leaves_the_old_or_the_new_tree(tmp_path):
    # the new tree keeps one file, changes two, adds two (one in a new folder), and drops one file
    # and a whole folder; numpy/ is not regenerated, and the tree's folder is private (0700)
    old = {"c/file0.c": "same", "c/file1.c": "old 1", "c/gone.c": "old gone", "c/old/deep.c": "old deep",
           "report/r.md": "old report", "numpy/n.py": "kept"}
    new = {"c/file0.c": "same", "c/file1.c": "new 1", "c/file3.c": "new 3", "c/sub/deep.c": "new deep",
           "report/r.md": "new report"}
    source = write_source(tmp_path / "source", new)
    encoded = lambda tree: {k: v.encode() for k, v in tree.items()}  # noqa: E731
    expected_old, expected_new = encoded(old), encoded(new) | {"numpy/n.py": b"kept"}

    def old_tree(name):
        out = tmp_path / name / "generated"
        files.write_tree(out, old, replaced=["c", "report", "numpy"])
        out.chmod(0o700)
        return out

    def interrupted(out, stop_at):
        return subprocess.run([sys.executable, str(INTERRUPTED), str(out), str(source), str(stop_at), "die"],
                              capture_output=True, text=True)

    done = interrupted(old_tree("whole"), 0)
    assert done.returncode == 0, done.stderr
    operations = int(done.stdout.split()[-1])
    assert operations > 20  # the lock, the staged files, the journal, the renames, the clean-up
    outcomes = []
    for stop_at in range(1, operations + 1):
        out = old_tree(f"run{stop_at}")
        done = interrupted(out, stop_at)
        assert done.returncode == 9, (stop_at, done.stderr)
        staging = out.with_name(".generated.staging")
        if staging.exists():  # what `quadgen check` reports until the next generation
            assert any(problem.startswith(f"{staging}: left by a quadgen generate that was stopped")
                       for problem in files.verify(out)), stop_at
        files.recover(out)  # what the next generation does first
        tree = files.read_tree(out)
        assert tree in (expected_old, expected_new), (stop_at, tree)
        assert files.verify(out) == [], stop_at
        assert not staging.exists() and sorted(p.name for p in out.parent.iterdir()) == [".generated.lock", "generated"]
        assert stat.S_IMODE(out.stat().st_mode) == 0o700
        outcomes.append(tree == expected_new)
        files.write_tree(out, new, replaced=["c", "report"])
        assert files.read_tree(out) == expected_new
    # stopped early, the old tree; once the journal is in, the new one; never back again
    assert outcomes[0] is False and outcomes[-1] is True
    assert outcomes == sorted(outcomes)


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
