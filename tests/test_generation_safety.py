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
    # The constant changes the exported f, which the model's identities refuse: this is about printing.
    assert main(["generate", "--model", "tests.hostile:float_constant", "--identities", "", "--out", str(tmp_path),
                 "--targets", "c,numpy,casadi"]) == 0
    literal = repr(1 / 3)  # 0.3333333333333333, which 15 digits would round
    for path in ("c/plus.c", "numpy/plus.py", "casadi/plus.py"):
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


@pytest.mark.slow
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
    edited = out / "c" / "plus.h"
    edited.write_text(edited.read_text() + "/* a hand edit */\n")
    stale = out / "numpy" / "plus.py"
    stale.write_text(stale.read_text().replace("notes 1.4", "notes 1.3"))
    (out / files.MANIFEST).write_text(files.manifest(files.read_tree(out) | {"c/plus.h": (ROOT / "generated/c/plus.h").read_bytes()}))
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


def snapshot(root):
    """Everything at and under `root` as lstat sees it, with contents and link targets: what
    "nothing was touched" compares."""
    def entry(path):
        status = os.lstat(path)
        content = (os.readlink(path) if stat.S_ISLNK(status.st_mode) else
                   path.read_bytes() if stat.S_ISREG(status.st_mode) else None)
        return stat.S_IFMT(status.st_mode), stat.S_IMODE(status.st_mode), status.st_ino, status.st_mtime_ns, \
            status.st_rdev, content
    entries = {".": entry(root)}
    for folder, names, file_names in os.walk(root):  # links to folders are listed, not followed
        for name in names + file_names:
            entries[os.path.relpath(os.path.join(folder, name), root)] = entry(Path(folder, name))
    return entries


def make_device(path):
    if os.geteuid() != 0:
        pytest.skip("making a device node needs root")
    os.mknod(path, stat.S_IFCHR | 0o600, os.makedev(1, 3))  # the null device's numbers, in a temporary folder


NOT_FOLDERS = {
    "file": ("a file", lambda path: path.write_text("the user's notes")),
    "fifo": ("a FIFO", os.mkfifo),
    "link to a file": ("a symbolic link", lambda path: path.symlink_to(path.with_name("elsewhere.txt"))),
    "dangling link": ("a symbolic link", lambda path: path.symlink_to(path.with_name("nowhere"))),
    "device": ("a character device", make_device),
}


@pytest.mark.parametrize("case", NOT_FOLDERS)
def test_out_that_is_not_a_folder_is_refused_and_untouched(tmp_path, capsys, case):
    (tmp_path / "elsewhere.txt").write_text("linked to")
    out = tmp_path / "notes.txt"
    kind, make = NOT_FOLDERS[case]
    make(out)
    before = snapshot(tmp_path)
    assert main(["generate", "--out", str(out), "--targets", "c"]) == 2
    assert capsys.readouterr().err == (f"quadgen: {out}: {kind}, not a folder; a generated tree is a folder, "
                                       "and quadgen replaces only files it wrote: choose another --out\n")
    with pytest.raises(files.TreeError, match=f"^{out}: {kind}, not a folder"):  # the same below the command
        files.write_tree(out, {"c/a.c": "int a;"}, replaced=["c"])
    assert snapshot(tmp_path) == before  # no lock, no staging folder, the thing itself as it was


def test_out_a_link_to_a_folder_is_written_through_and_stays_a_link(tmp_path):
    real = tmp_path / "disk" / "generated"
    real.mkdir(parents=True)
    link = tmp_path / "generated"
    link.symlink_to(real)
    files.write_tree(link, {"c/a.c": "int a;"}, replaced=["c"])
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert files.read_tree(real) == {"c/a.c": b"int a;"} and files.verify(link) == []
    assert sorted(os.listdir(real.parent)) == [".generated.lock", "generated"]  # beside the folder itself


def generated_tree(tmp_path):
    """A copy of the committed tree, and the fresh files of its c folder."""
    out = tmp_path / "generated"
    shutil.copytree(ROOT / "generated", out, symlinks=True)
    fresh = {p: data.decode() for p, data in files.read_tree(ROOT / "generated").items() if p.startswith("c/")}
    return out, fresh


def test_what_generation_does_not_own_is_kept_as_it_is(tmp_path, capsys):
    # the case of the issue: a private folder holding, beside the generated files, an empty folder,
    # a FIFO, links to a folder and to a file, and the user's own files, one in a folder not regenerated
    out, _ = generated_tree(tmp_path)
    (tmp_path / "notes.txt").write_text("the user's notes")
    (out / "empty").mkdir()
    os.mkfifo(out / "fifo")
    (out / "link-to-c").symlink_to("c")
    (out / "notes-link").symlink_to(tmp_path / "notes.txt")
    (out / "NOTES.md").write_text("mine")
    (out / "numpy" / "mine.py").write_text("mine too")
    out.chmod(0o700)
    generated = out / "c" / "plus.c"
    generated.write_text("garbled")
    generated.chmod(0o640)
    before = snapshot(out)
    assert main(["generate", "--out", str(out), "--targets", "c"]) == 0
    after = snapshot(out)
    assert generated.read_bytes() == (ROOT / "generated" / "c" / "plus.c").read_bytes()
    assert stat.S_IMODE(generated.stat().st_mode) == 0o640  # a replaced file keeps its permissions
    assert after.pop("c")[:3] == before.pop("c")[:3]  # the same folder (a file was renamed into it), its mode kept
    assert {p: e for p, e in after.items() if p != "c/plus.c"} == {p: e for p, e in before.items() if p != "c/plus.c"}
    capsys.readouterr()
    assert main(["check", "--out", str(out)]) == 1  # check names each, and only these
    assert sorted(capsys.readouterr().err.splitlines()) == sorted(
        f"quadgen: {out / name}: {what}, not made by quadgen generate (not in MANIFEST.sha256)" if what else
        f"quadgen: {out / name}: not made by quadgen generate (not in MANIFEST.sha256)"
        for name, what in [("NOTES.md", None), ("numpy/mine.py", None), ("fifo", "a FIFO"),
                           ("link-to-c", "a symbolic link"), ("notes-link", "a symbolic link")])


def in_the_way_of_c(out):
    """Situations in the folders being regenerated that generation did not make, each with the
    path and the words its refusal must name."""
    c = out / "c"
    return {
        "a user's file": (lambda: (c / "mine.c").write_text("mine"), c / "mine.c", "a file, not made by quadgen generate"),
        "an empty folder": (lambda: (c / "empty").mkdir(), c / "empty", "a folder that quadgen generate did not make"),
        "a FIFO": (lambda: os.mkfifo(c / "fifo"), c / "fifo", "a FIFO, not made by quadgen generate"),
        "a link": (lambda: (c / "link.h").symlink_to("plus.h"), c / "link.h", "a symbolic link, not made by"),
        "a generated file now a link": (
            lambda: ((out / "mine.h").write_bytes((c / "plus.h").read_bytes()), (c / "plus.h").unlink(),
                     (c / "plus.h").symlink_to(out / "mine.h")),
            c / "plus.h", "a symbolic link where MANIFEST.sha256 records a file that quadgen generate wrote"),
        "a generated file now a FIFO": (lambda: ((c / "plus.h").unlink(), os.mkfifo(c / "plus.h")),
                                        c / "plus.h", "a FIFO where MANIFEST.sha256 records a file"),
        "the folder now a link": (lambda: (c.rename(out / "mine"), c.symlink_to("mine")), c,
                                  "a symbolic link, not made by quadgen generate"),
        "the manifest a link": (lambda: ((out / "MANIFEST.sha256").rename(out / "mine.sha256"),
                                         (out / "MANIFEST.sha256").symlink_to("mine.sha256")),
                                out / "MANIFEST.sha256", "a symbolic link where quadgen generate keeps its manifest"),
        "the manifest a line it did not write": (
            lambda: (out / "MANIFEST.sha256").write_text("0" * 64 + "  ../../etc/passwd\n"),
            out / "MANIFEST.sha256", "line 1 is not `sha256  relative/path`"),
        "no manifest, in a folder not empty": (lambda: (out / "MANIFEST.sha256").unlink(), out,
                                               "a folder that is not empty and has no MANIFEST.sha256"),
    }


@pytest.mark.parametrize("situation", in_the_way_of_c(Path("generated")))
def test_anything_in_the_way_is_refused_by_name_and_nothing_is_touched(tmp_path, situation):
    out, fresh = generated_tree(tmp_path)
    make, named, words = in_the_way_of_c(out)[situation]
    make()
    (out / "c" / "plus.c").write_text("garbled")  # so that the write would have work to do
    before, beside = snapshot(out), set(os.listdir(tmp_path))
    with pytest.raises(files.TreeError) as refusal:
        files.write_tree(out, fresh, replaced=["c"])
    message = str(refusal.value)
    assert message.startswith(f"{named}: ") and words in message and "\n" not in message, message
    assert "nothing was written" in message
    assert snapshot(out) == before
    assert set(os.listdir(tmp_path)) == beside | {".generated.lock"}  # the lock, taken to look; no staging folder


def test_a_users_file_in_a_regenerated_folder_fails_the_command_in_one_line(tmp_path, capsys):
    out, _ = generated_tree(tmp_path)
    (out / "c" / "mine.c").write_text("mine")
    before = snapshot(out)
    assert main(["generate", "--out", str(out), "--targets", "c"]) == 2
    error = capsys.readouterr().err
    assert error == (f"quadgen: {out / 'c' / 'mine.c'}: a file, not made by quadgen generate (not in MANIFEST.sha256); "
                     f"nothing was written: move it out of {out} or choose another --out\n")
    assert snapshot(out) == before


@pytest.mark.parametrize("name, make, words", [
    (".generated.lock", lambda path: path.write_text("my notes"), "holds something other than the pid"),
    (".generated.lock", os.mkfifo, "a FIFO where quadgen keeps the lock"),
    (".generated.staging", lambda path: (path.mkdir(), (path / "mine.txt").write_text("mine")),
     "a folder that quadgen generate did not make, where it stages"),
])
def test_its_own_names_beside_the_tree_are_not_taken_from_the_user(tmp_path, name, make, words):
    out, fresh = generated_tree(tmp_path)
    make(tmp_path / name)
    (out / "c" / "plus.c").write_text("garbled")
    before, theirs = snapshot(out), snapshot(tmp_path / name)
    with pytest.raises(files.TreeError, match=f"^{tmp_path / name}: {words}"):
        files.write_tree(out, fresh, replaced=["c"])
    assert snapshot(out) == before and snapshot(tmp_path / name) == theirs
    assert set(os.listdir(tmp_path)) == {"generated", ".generated.lock", name}
