"""`quadgen check` and `quadgen generate` as a user runs them: exit codes, messages, and files."""

import os
import shutil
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
        # --fresh: derived under this seed, not served from a run under another
        result = run("generate", "--fresh", "--out", str(out), env={"PYTHONHASHSEED": seed})
        assert result.returncode == 0, result.stderr
        trees.append(files.read_tree(out) | {files.MANIFEST: (out / files.MANIFEST).read_bytes()})
    assert trees[0] == trees[1]
    committed = files.read_tree(ROOT / "generated") | {files.MANIFEST: (ROOT / "generated" / files.MANIFEST).read_bytes()}
    stale = sorted(p for p in set(trees[0]) | set(committed) if trees[0].get(p) != committed.get(p))
    assert not stale, f"generated/ is stale, run `make generate`: {stale}"


def test_generate_prints_a_line_per_step_with_its_time(tmp_path, capsys):
    assert main(["generate", "--fresh", "--out", str(tmp_path / "g")]) == 0
    lines = capsys.readouterr().out.splitlines()
    steps = [line for line in lines if line.endswith(" s")]
    labels = [line.rsplit(None, 2)[0] for line in steps]  # "<label> <seconds> s"
    # Every airframe's model derived, the notes' own first, while another process parses the
    # notes; each checked; only then code generated (no printer sees a model that fails the
    # check), then the report, which shows the verdicts.
    models = ("plus", "hexa", "x", "x_full")
    generated = ["common-subexpressions", *(f"generate {t}" for t in CODE_TARGETS), "render the report"]
    expected = [*(f"{model}: derive" for model in models),
                *(line for model in models for line in ("read the notes (derivation.notes)", f"{model}: check")),
                *(f"{model}: {what}" for model in models for what in generated), "write"]
    assert len(labels) == len(expected) and all(label.startswith(e) for label, e in zip(labels, expected)), labels
    assert lines[len(steps)].startswith(f"{tmp_path / 'g'}/: ") and lines[-1] == "models: plus, hexa, x, x_full"


def stopped_generation(tmp_path, operation, stop_at):
    """The committed tree with one generated file garbled and one deleted, and a real write of the
    fresh tree into it killed before its `stop_at`-th `os.<operation>`."""
    out = tmp_path / "generated"
    shutil.copytree(ROOT / "generated", out)
    (out / "c" / "plus.c").write_text("garbled")
    (out / "numpy" / "plus.py").unlink()
    writer = Path(__file__).with_name("interrupted_write.py")
    done = subprocess.run([sys.executable, str(writer), str(out), str(ROOT / "generated"), str(stop_at), "die", operation],
                          capture_output=True, text=True)
    assert done.returncode == 9, done.stderr
    return out, tmp_path / ".generated.staging"


def test_a_stopped_write_is_reported_by_check_and_completed_by_generate(tmp_path, capsys):
    # the first rename puts the journal in, the third would replace the second file: one is in place
    out, staging = stopped_generation(tmp_path, "replace", 3)
    assert (out / "c" / "plus.c").read_bytes() == (ROOT / "generated" / "c" / "plus.c").read_bytes()
    assert not (out / "numpy" / "plus.py").exists()
    capsys.readouterr()
    assert main(["check", "--out", str(out)]) == 1
    error = capsys.readouterr().err
    assert f"quadgen: {staging}: left by a quadgen generate that was stopped; the next quadgen generate completes its write\n" in error
    assert f"quadgen: {out / 'numpy' / 'plus.py'}: missing\n" in error
    assert main(["generate", "--out", str(out)]) == 0
    assert f"completed the write to {out} that a stopped quadgen generate had begun\n" in capsys.readouterr().out
    assert not staging.exists()
    assert main(["check", "--out", str(out)]) == 0


def test_a_write_stopped_before_its_journal_changed_nothing_and_its_staging_folder_is_removed(tmp_path, capsys):
    out, staging = stopped_generation(tmp_path, "fsync", 2)  # while the files are staged
    assert (out / "c" / "plus.c").read_text() == "garbled"
    assert staging.is_dir() and not (staging / "journal.json").exists()
    assert f"{staging}: left by a quadgen generate that was stopped; the next quadgen generate removes it" in files.verify(out)
    capsys.readouterr()
    assert main(["generate", "--out", str(out)]) == 0
    assert f"removed {staging}, left by a quadgen generate that was stopped before it changed {out}\n" in capsys.readouterr().out
    assert not staging.exists()
    assert files.read_tree(out) == files.read_tree(ROOT / "generated") and files.verify(out) == []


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


def test_outside_a_checkout_generation_reads_the_derivation_quadgen_carries(tmp_path):
    def command(*args):
        return subprocess.run([sys.executable, "-m", "quadgen.cli", *args, "--out", str(tmp_path / "g")],
                              cwd=tmp_path, capture_output=True, text=True, timeout=600)

    assert command("generate").returncode == 0
    assert files.read_tree(tmp_path / "g") == files.read_tree(ROOT / "generated")  # the same derivation, byte for byte
    checked = command("check")
    assert checked.returncode == 0 and "every derived result equals the notes'" in checked.stdout, checked.stderr
    missing = subprocess.run([sys.executable, "-m", "quadgen.cli", "check", "--notes", "derivation.nothing"],
                             cwd=tmp_path, capture_output=True, text=True)
    assert missing.returncode == 2 and missing.stderr == ("quadgen: no module 'quadgen._derivation.nothing' here "
                                                          "(--notes): pass --notes MODULE, importable from this folder\n")


def test_an_unknown_model_function_is_one_line(tmp_path):
    done = run("check", "--model", "derivation.quadrotor:no_such_thing")
    assert done.returncode == 2 and done.stderr == "quadgen: --model: derivation.quadrotor has no function 'no_such_thing'\n"


def test_params_prints_a_preset_with_its_airframe(capsys):
    assert main(["params", "firefly"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("firefly: RotorS") and lines[1] == "  airframe hexa"
    assert "  m    = 1.5" in lines[2] and lines[-1] == "  rotor speed in [0.0, 838.0] rad/s"


def test_a_reader_gone_from_stdout_ends_the_command_as_sigpipe_would_and_says_nothing():
    """`quadgen params crazyflie | head -0`: the pipe's reader closed before a byte was written;
    the console script ends as a program SIGPIPE ends (a shell's 141), no traceback or report."""
    script = Path(sys.executable).with_name("quadgen")
    if not script.exists():
        pytest.skip("needs the console script (pip install quadgen)")
    child = subprocess.Popen([str(script), "params", "crazyflie"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    child.stdout.close()
    assert child.wait(timeout=60) == 141
    assert child.stderr.read() == b""


def test_the_entry_point_is_imported_before_numpy_or_the_cli():
    """What the console script imports before the entry point's first line takes Ctrl-C in hand
    (quadgen.cli_entry): neither NumPy nor the CLI, whose imports take most of a command's start."""
    code = "import sys, quadgen.cli_entry; print(sorted({'numpy', 'quadgen.cli', 'quadgen.params'} & set(sys.modules)))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout == "[]\n"
