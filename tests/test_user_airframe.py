"""A user's airframe: `quadgen generate --airframe FILE` derives, checks and generates its model
into the user's models folder, never into the checkout; it loads, builds and shows in the explorer
beside the built-in ones; hostile files get one line and change nothing."""

import importlib.util
import json
import math
import re
import os
import shutil
import subprocess
import sys
import tomllib
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import quadgen
from quadgen import files
from quadgen.cli import main

ROOT = Path(__file__).resolve().parents[1]
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
# Eight rotors at 0°, 45°, …, spins alternating; a description no generated file may run as code.
HOSTILE_TEXT = 'an octocopter"; import os; os.system("false") #\\n */ }'
OCTO = f'''name = "octo"
description = {HOSTILE_TEXT!r}
source = "a test"
''' + "".join(f'[[rotor]]\nangle = {45 * i}\nspin = "{"clockwise" if i % 2 == 0 else "anticlockwise"}"\n' for i in range(8))
DESCRIPTION = tomllib.loads(OCTO)["description"]


def module_from(path: Path):
    spec = importlib.util.spec_from_file_location(f"user_{path.parent.name}_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    """A user's models folder with the octocopter generated into it; the checkout's generated/
    is the same before and after."""
    root = tmp_path_factory.mktemp("user")
    (root / "octo.toml").write_text(OCTO)
    committed = files.read_tree(ROOT / "generated")
    assert main(["generate", "--airframe", str(root / "octo.toml"), "--models", str(root / "models")]) == 0
    assert files.read_tree(ROOT / "generated") == committed
    return root / "models"


def test_the_users_model_goes_to_their_folder_with_a_page_listing_it_beside_the_built_in_ones(tree):
    for path in ("metadata/octo.py", "numpy/octo.py", "casadi/octo.py", "jax/octo.py", "c/octo.c", "c/octo.h",
                 "c/quadgen_rk4.h", "extension/octo.c", "extension/octo.kernels.h", "javascript/octo.js",
                 "firmware/octo.c", "report/octo.md", "explorer/index.html"):
        assert (tree / path).is_file(), path
    assert not (tree / "metadata" / "plus.py").exists()  # the built-in models stay where they are
    assert 'models: ["hexa", "octo", "plus", "x", "x_full"]' in (tree / "explorer/explorer-config.js").read_text()
    assert '<script src="../javascript/octo.js"></script>' in (tree / "explorer/index.html").read_text()
    assert files.verify(tree) == [] and files.recorded_models(tree) == {"octo"}


def test_the_users_model_loads_from_their_folder_beside_the_built_in_ones(tree):
    done = subprocess.run([sys.executable, "-c", LOAD], env={**os.environ, "QUADGEN_MODELS": str(tree)},
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["hexa,octo,plus,x,x_full", "8", "True"]


# What a user runs: the numpy backend of their model, against the notes' model (in u, f is the
# same for every airframe).
LOAD = """
import numpy as np, quadgen
print(",".join(quadgen.airframes()))
model = quadgen.load("numpy", airframe="octo")
p = quadgen.Params.preset("hummingbird").replace(airframe="octo")
print(model.rotor_count)
x, u = np.linspace(-1, 1, 12), np.array([1e-3, -2e-3, 3e-4, 5.0])
print(bool(np.array_equal(model.f(x, u, p), quadgen.load("numpy").f(x, u, quadgen.Params.preset("hummingbird")))))
"""


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(), reason="needs a git checkout")
def test_a_users_airframe_from_the_checkout_goes_to_the_default_folder_and_leaves_git_status_as_it_was(tmp_path):
    """`quadgen generate --airframe` run in the checkout with no folder chosen: the model goes to
    ~/.local/share/quadgen/models, and git sees no file changed or added."""
    def status():
        return subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=ROOT, capture_output=True,
                              text=True, check=True).stdout

    before = status()
    (tmp_path / "octo.toml").write_text(OCTO)
    environment = {**os.environ, "HOME": str(tmp_path / "home"), "XDG_DATA_HOME": "", "QUADGEN_MODELS": ""}
    done = subprocess.run([sys.executable, "-m", "quadgen.cli", "generate", "--airframe", str(tmp_path / "octo.toml")],
                          cwd=ROOT, env=environment, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    folder = tmp_path / "home" / ".local" / "share" / "quadgen" / "models"
    assert files.verify(folder) == [] and files.recorded_models(folder) == {"octo"}
    assert status() == before


def test_airframe_with_out_is_refused_in_one_line(tmp_path, capsys):
    (tmp_path / "octo.toml").write_text(OCTO)
    assert main(["generate", "--airframe", str(tmp_path / "octo.toml"), "--out", str(tmp_path / "generated")]) == 2
    error = capsys.readouterr().err
    assert error.startswith("quadgen: --airframe: a user's model goes to the models folder") and error.count("\n") == 1
    assert not (tmp_path / "generated").exists()


def test_the_users_model_flies_and_carries_its_text_as_data(tree):
    metadata = module_from(tree / "metadata" / "octo.py")
    assert metadata.AIRFRAME["description"] == DESCRIPTION
    assert metadata.NAMES["sigma"] == tuple(f"sigma{i}" for i in range(1, 9))
    octo = module_from(tree / "numpy" / "octo.py")
    p = quadgen.Params.preset("hummingbird").array
    hover = octo.hover_input(p)
    np.testing.assert_allclose(np.sqrt(octo.rotor_speed_squares_from_inputs(hover, p)), math.sqrt(p[0] * p[1] / (8 * p[3])), rtol=1e-14)
    x, u = np.linspace(-1, 1, 12), np.array([1e-3, -2e-3, 3e-4, 5.0])
    np.testing.assert_array_equal(octo.f(x, u, p), quadgen.load("numpy").f(x, u, p))  # in u, as every airframe
    if shutil.which("node"):
        done = subprocess.run(["node", "-e", f"const m = require({str(tree / 'javascript' / 'octo.js')!r}); "
                               "console.log(JSON.stringify(m.AIRFRAME.description))"], capture_output=True, text=True)
        assert done.returncode == 0 and done.stdout.strip() == json.dumps(DESCRIPTION)


def test_the_users_c_library_compiles_warning_free(tree, tmp_path):
    done = subprocess.run(["gcc", *STRICT, "-c", str(tree / "c" / "octo.c"), "-o", str(tmp_path / "octo.o")],
                          capture_output=True, text=True)
    assert done.returncode == 0 and done.stderr == "", done.stderr


def test_check_verifies_the_users_folder_and_names_an_edited_file(tree, capsys):
    assert main(["check", "--airframe", str(tree.parent / "octo.toml"), "--models", str(tree)]) == 0
    assert f"{tree}/ is what the derivation generates, file for file" in capsys.readouterr().out
    edited = tree / "numpy" / "octo.py"
    kept = edited.read_bytes()
    try:
        edited.write_bytes(kept + b"# edited\n")
        assert main(["check", "--airframe", str(tree.parent / "octo.toml"), "--models", str(tree)]) == 1
        assert str(edited) in capsys.readouterr().err
    finally:
        edited.write_bytes(kept)


@pytest.mark.parametrize("text, message", [
    (OCTO.replace('spin = "clockwise"', 'spin = "cw"', 1), "rotor 1: spin must be 'clockwise' or 'anticlockwise'"),
    (OCTO.replace('name = "octo"', 'name = "x"'), "--airframe: the name 'x' is a built-in airframe's; give your airframe another name"),
    (OCTO.replace('name = "octo"', 'name = "X"'), "--airframe: the name 'X' differs from 'x', a built-in airframe, "
                                                  "only by case, and a case-insensitive file system (macOS', "
                                                  "Windows') would take their files for one: give the airframe "
                                                  "another name"),
    (OCTO.replace('name = "octo"', 'name = "Plus"'), "the name 'Plus' differs from 'plus', a built-in airframe, only "
                                                     "by case"),
    (OCTO.replace('name = "octo"', 'name = "class"'), "airframe name must be a plain word"),
    (OCTO.replace('name = "octo"', 'name = "octo\\u202e"'), "airframe name must be a plain word"),
    (OCTO.replace('[[rotor]]\nangle = 45\n', '[[rotor]]\nangle = 0\n'), "rotor 2: position (1, 0, 0) is rotor 1's"),
    ("name = [", "octo.toml"),
])
def test_a_hostile_airframe_file_is_one_line_and_nothing_is_written(tmp_path, capsys, text, message):
    (tmp_path / "octo.toml").write_text(text)
    assert main(["generate", "--airframe", str(tmp_path / "octo.toml"), "--models", str(tmp_path / "models")]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and message in error and "Traceback" not in error, error
    assert not (tmp_path / "models").exists()


def test_explore_serves_the_users_page_with_their_scripts_and_the_built_in_ones(tree):
    server = subprocess.Popen([sys.executable, "-m", "quadgen.cli", "explore", "--port", "0", "--no-browser",
                               "--models", str(tree)], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        url = re.search(r"http://127\.0\.0\.1:\d+/explorer/index\.html", server.stdout.readline()).group(0)
        for name, served in (("index.html", tree / "explorer"), ("explorer-config.js", tree / "explorer"),
                             ("../javascript/octo.js", tree / "explorer"), ("../javascript/plus.js", ROOT / "generated" / "explorer"),
                             ("../javascript/algorithms.js", tree / "explorer")):
            with urllib.request.urlopen(url.replace("index.html", name), timeout=10) as response:
                assert response.read() == (served / name).read_bytes(), name
    finally:
        server.terminate()
        server.wait(timeout=10)


@pytest.mark.slow
def test_build_compiles_the_users_extension_into_their_folder_and_it_flies_as_numpy_does(tree, capsys):
    assert main(["build", "--models", str(tree)]) == 0
    built = capsys.readouterr().out
    assert "s from scratch on" in built.splitlines()[0] and re.search(r"^  octo +compiled +\d+\.\d\d s$", built, re.M), built
    assert list((tree / "lib").glob("_ext_octo*.so"))
    assert main(["build", "--models", str(tree)]) == 0
    assert re.search(r"^  octo +up to date ", capsys.readouterr().out, re.M)
    # built with other flags (say, before jaxlib was installed): compiled again
    (tree / "build" / "octo" / "compile-flags.json").write_text("{}")
    assert main(["build", "--models", str(tree)]) == 0
    assert re.search(r"^  octo +compiled ", capsys.readouterr().out, re.M)
    done = subprocess.run([sys.executable, "-c", FLY], env={**os.environ, "QUADGEN_MODELS": str(tree)},
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["extension", "True", "True"]


# The extension of the user's model against its NumPy module: a step and a closed loop's states.
FLY = """
import numpy as np, quadgen
fast, slow = quadgen.load("extension", airframe="octo"), quadgen.load("numpy", airframe="octo")
p = quadgen.Params.preset("hummingbird").replace(airframe="octo")
x = np.random.default_rng(1).normal(scale=0.3, size=(40, 12))
u = fast.hover_input(p) + np.random.default_rng(2).normal(scale=0.1, size=(40, 4))
print(fast.backend)
print(bool(np.allclose(fast.step(x, u, 0.01, p), slow.step(x, u, 0.01, p), rtol=1e-13, atol=1e-13)))
print(bool(np.allclose(fast.rotor_speeds_from_inputs(fast.hover_input(p), p) ** 2, p.m * p.g / (8 * p.k_f))))
"""


def test_the_explorer_flies_the_users_model(tree, browser):
    """The user's page in Chromium, served by `quadgen explore`: the octocopter is listed, drawn
    with its eight rotors, and steps as its NumPy module does."""
    server = subprocess.Popen([sys.executable, "-m", "quadgen.cli", "explore", "--port", "0", "--no-browser",
                               "--models", str(tree)], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        url = re.search(r"http://127\.0\.0\.1:\d+/explorer/index\.html", server.stdout.readline()).group(0)
        page = browser.new_page()
        errors = []
        page.on("pageerror", lambda error: errors.append(str(error)))
        page.goto(url)
        page.wait_for_function("window.explorer !== undefined")
        assert page.evaluate("explorer.airframes()") == ["hexa", "octo", "plus", "x", "x_full"]
        page.evaluate("explorer.setAirframe('octo')")
        assert page.evaluate("explorer.airframe()") == {"name": "octo", "rotors": 8}
        p = page.evaluate("explorer.params()")
        speeds = [400.0 + 10 * i for i in range(8)]
        page.evaluate(f"explorer.setRotorSpeeds({speeds})")
        x0 = page.evaluate("explorer.state().x")
        x = page.evaluate("explorer.step(20).x")
        dt = page.evaluate("explorer.dt()")
        page.close()
        assert errors == []
    finally:
        server.terminate()
        server.wait(timeout=10)
    octo = module_from(tree / "numpy" / "octo.py")
    params = np.array(p, dtype=float)
    u = octo.inputs_from_rotor_speeds(np.array(speeds), params)
    expected = np.array(x0, dtype=float)
    numpy_model = quadgen.load("numpy")  # f in u is every airframe's; the octo's W made u above
    for _ in range(20):
        expected = numpy_model.step(expected, u, dt, params)
    np.testing.assert_allclose(x, expected, rtol=1e-12, atol=1e-12)


def test_airframes_whose_names_differ_only_by_case_are_refused_and_nothing_is_written(tree, tmp_path, capsys):
    """Two airframes given at once, or one beside a model the tree holds: octo beside Octo would be
    one file on a case-insensitive file system."""
    (tmp_path / "octo.toml").write_text(OCTO)
    (tmp_path / "Octo.toml").write_text(OCTO.replace('name = "octo"', 'name = "Octo"'))
    before = files.read_tree(tree)
    assert main(["generate", "--airframe", str(tmp_path / "octo.toml"), "--airframe", str(tmp_path / "Octo.toml"),
                 "--models", str(tree)]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "--airframe: the name 'Octo' differs from 'octo', another airframe given, " \
                                     "only by case" in error, error
    assert main(["generate", "--airframe", str(tmp_path / "Octo.toml"), "--models", str(tree)]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and f"{tree}: the name 'Octo' differs from 'octo', a model already in {tree}, " \
                                     "only by case" in error, error
    assert files.read_tree(tree) == before


def test_the_users_mixer_inverse_is_the_inverse_of_the_W_of_its_file(tree):
    """The octocopter's W⁺ (numpy and JavaScript) against numpy.linalg.pinv of the W that
    tests/test_oracles.py builds from the rotors of the file itself."""
    from test_oracles import assert_inverse, commands, mixer_of

    octo = module_from(tree / "numpy" / "octo.py")
    rng = np.random.default_rng(8)
    p = quadgen.Params.preset("hummingbird").array
    W = mixer_of(tomllib.loads(OCTO), l=p[2], k_f=p[3], k_m=p[4])
    U = commands(p, rng)
    assert_inverse(octo.rotor_speed_squares_from_inputs(U, p), W, U, 1e-13, "numpy octo")
    if shutil.which("node"):
        from test_javascript import node

        got = node([["rotor_speed_squares_from_inputs", list(u), list(p)] for u in U], tree / "javascript" / "octo.js")
        assert_inverse(np.array(got, dtype=float), W, U, 1e-13, "JavaScript octo")
