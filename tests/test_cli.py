"""`quadgen check` and `quadgen generate` as a user runs them: exit codes, messages, and files."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from quadgen import files
from quadgen.cli import main
from quadgen.codegen import TARGETS as CODE_TARGETS

ROOT = Path(__file__).resolve().parents[1]


def run(*args, env=None):
    return subprocess.run(
        [sys.executable, "-m", "quadgen.cli", *args],
        cwd=ROOT, capture_output=True, text=True, env={**os.environ, **(env or {})},
    )


def test_check_passes_on_the_derivation(capsys):
    assert main(["check"]) == 0
    assert "every derived result equals the notes'" in capsys.readouterr().out


def test_failing_check_names_the_equation_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "generated"
    out.mkdir()
    (out / "keep.txt").write_text("the previous generation")
    status = main(["generate", "--model", "tests.wrong_gravity:derive", "--out", str(out)])
    error = capsys.readouterr().err
    assert status == 1
    assert "1.4, the 12 equations of motion" in error
    assert "[6, 1] derived: " in error and "notes: " in error  # both sides of v̇3
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert (out / "keep.txt").read_text() == "the previous generation"


def test_generated_tree_is_fresh_and_independent_of_hash_seed(tmp_path):
    trees = []
    for seed in ("0", "12345"):
        out = tmp_path / f"seed{seed}"
        result = run("generate", "--out", str(out), env={"PYTHONHASHSEED": seed})
        assert result.returncode == 0, result.stderr
        trees.append(files.read_tree(out) | {files.MANIFEST: (out / files.MANIFEST).read_bytes()})
    assert trees[0] == trees[1]
    committed = files.read_tree(ROOT / "generated") | {files.MANIFEST: (ROOT / "generated" / files.MANIFEST).read_bytes()}
    stale = sorted(p for p in set(trees[0]) | set(committed) if trees[0].get(p) != committed.get(p))
    assert not stale, f"generated/ is stale, run `make generate`: {stale}"


def test_generate_prints_a_line_per_step_with_its_time(tmp_path, capsys):
    assert main(["generate", "--out", str(tmp_path / "g")]) == 0
    lines = capsys.readouterr().out.splitlines()
    steps = [line for line in lines if line.endswith(" s")]
    # the code is generated while another process parses the notes; the report shows the verdicts
    assert [line.split()[0] for line in steps] == ["derive", "common-subexpression", *["generate"] * len(CODE_TARGETS),
                                                   "read", "check", "render", "write"]
    assert lines[len(steps)].startswith(f"{tmp_path / 'g'}/: ")


def test_interrupted_swap_is_repaired(tmp_path):
    out = tmp_path / "generated"
    files.write_tree(out, {"report/a.md": "old"}, replaced=["report"])
    out.rename(tmp_path / ".generated.previous")  # as if stopped between the two renames
    files.write_tree(out, {"report/a.md": "new"}, replaced=["report"])
    assert (out / "report" / "a.md").read_text() == "new"
    assert not (tmp_path / ".generated.previous").exists()


def test_write_keeps_folders_not_regenerated_and_records_hashes(tmp_path):
    out = tmp_path / "generated"
    files.write_tree(out, {"c/model.c": "int x;", "report/a.md": "a"}, replaced=["c", "report"])
    files.write_tree(out, {"report/a.md": "b"}, replaced=["report"])
    assert files.read_tree(out) == {"c/model.c": b"int x;", "report/a.md": b"b"}
    assert (out / files.MANIFEST).read_text().splitlines()[1].endswith("  report/a.md")


@pytest.mark.parametrize("path", ["../evil", "/etc/passwd", "report/../../x", files.MANIFEST])
def test_write_refuses_paths_outside_the_tree(tmp_path, path):
    with pytest.raises(ValueError, match="refusing"):
        files.write_tree(tmp_path / "g", {path: "x"}, replaced=["report"])
    assert not (tmp_path / "g").exists()


def test_unknown_target_is_refused():
    result = run("generate", "--targets", "fortran", "--out", "/nonexistent/x")
    assert result.returncode != 0 and "unknown targets ['fortran']" in result.stderr


def test_help_describes_every_command_in_whole_sentences():
    shown = run("--help")
    assert shown.returncode == 0
    description = shown.stdout.split("positional arguments")[0]
    assert description.rstrip().endswith("dynamics explorer.")  # the first paragraph, not a cut line
    for command in ("check", "generate", "build", "params", "simulate", "explore"):
        assert command in shown.stdout


@pytest.mark.parametrize("command", ["check", "generate"])
def test_outside_a_checkout_generation_says_where_to_run_in_one_line(tmp_path, command):
    done = subprocess.run([sys.executable, "-m", "quadgen.cli", command, "--out", str(tmp_path / "g")],
                          cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert "no module 'derivation." in done.stderr and "quadgen checkout" in done.stderr
    assert not (tmp_path / "g").exists()


def test_an_unknown_model_function_is_one_line(tmp_path):
    done = run("check", "--model", "derivation.quadrotor:no_such_thing")
    assert done.returncode == 2 and done.stderr == "quadgen: --model: derivation.quadrotor has no function 'no_such_thing'\n"
