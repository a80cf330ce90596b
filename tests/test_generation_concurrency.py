"""Generations and checks of one tree at once, as real processes: writers take turns under the
lock beside the tree, a waiting one says whose turn it is, and a check reads a whole tree."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from quadgen import files

ROOT = Path(__file__).resolve().parents[1]
WRITER = Path(__file__).with_name("interrupted_write.py")
COMMITTED = files.read_tree(ROOT / "generated")


def quadgen(*args):
    return subprocess.Popen([sys.executable, "-m", "quadgen.cli", *args], cwd=ROOT, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def lines_until(process, wanted):
    """The lines `process` prints up to and including `wanted` (all of them, if it never does)."""
    seen = []
    for line in process.stdout:
        seen.append(line)
        if line == wanted:
            break
    return seen


def test_a_generate_and_a_check_wait_for_a_write_in_progress_and_say_whose(tmp_path):
    out = tmp_path / "generated"
    shutil.copytree(ROOT / "generated", out)
    for path in ("c/plus.c", "numpy/plus.py", "report/plus.md"):
        (out / path).write_text("garbled")
    # a real write of the fresh tree, paused between its file renames: the tree is half new
    writer = subprocess.Popen([sys.executable, str(WRITER), str(out), str(ROOT / "generated"), "3", "pause", "replace"],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert writer.stdout.readline() == f"paused before os.replace (pid {writer.pid})\n"
    assert sum(files.read_tree(out)[p] == COMMITTED[p] for p in COMMITTED) == len(COMMITTED) - 2
    waiting = f"waiting for quadgen generate (pid {writer.pid}) to finish\n"
    generate, check = quadgen("generate", "--out", str(out)), quadgen("check", "--out", str(out))
    before = {name: lines_until(process, waiting) for name, process in (("generate", generate), ("check", check))}
    for name, seen in before.items():
        assert seen[-1] == waiting, (name, seen)
    writer.stdin.write("\n")
    writer.stdin.close()
    assert writer.wait() == 0
    outputs = {name: (before[name] + process.stdout.readlines(), process.stderr.read(), process.wait())
               for name, process in (("generate", generate), ("check", check))}
    for name, (lines, error, status) in outputs.items():
        assert status == 0 and error == "", (name, error)
        assert lines.count(waiting) == 1, name  # said once
    assert f"{out}/: 0 of {len(COMMITTED)} files changed\n" in outputs["generate"][0]  # the writer's work, found done
    assert f"{out}/ is what the derivation generates, file for file\n" in outputs["check"][0]
    assert files.read_tree(out) == COMMITTED and files.verify(out) == []


def test_six_rounds_of_two_generates_at_once_with_a_check_beside_them(tmp_path):
    for round in range(6):
        out = tmp_path / f"round{round}" / "generated"
        processes = [quadgen("generate", "--out", str(out)), quadgen("generate", "--out", str(out)),
                     quadgen("check", "--out", str(out))]
        (first, second, check) = [(*process.communicate(), process.returncode) for process in processes]
        for output, error, status in (first, second):
            assert status == 0 and error == "", (round, error)
        # one writer wrote everything, the other waited and found nothing left to do
        changed = sorted(re.search(rf"^{re.escape(str(out))}/: (\d+) of {len(COMMITTED)} files changed$", output, re.M)[1]
                         for output, _, _ in (first, second))
        assert changed == ["0", str(len(COMMITTED))], (round, first, second)
        assert files.read_tree(out) == COMMITTED and files.verify(out) == [], round
        assert sorted(os.listdir(out.parent)) == [".generated.lock", "generated"]
        # the check saw the whole tree or none of it, never a part
        output, error, status = check
        if status == 0:
            assert f"{out}/ is what the derivation generates, file for file" in output, round
        else:
            assert status == 1, (round, error)
            assert error.splitlines() == [
                f"quadgen: {out / files.MANIFEST}: missing (an interrupted or foreign generation; run `make generate`)",
                *(f"quadgen: {out / p}: stale, not what the derivation generates now (run `make generate`)"
                  for p in sorted(COMMITTED))], round
