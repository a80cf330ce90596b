"""`pip wheel .` builds a wheel with the compiled extension, the generated modules and the
explorer page, which installs into a fresh virtual environment and runs outside the checkout with
NumPy alone: the Python API and the commands that need only the model. Neither it nor an editable
install changes the checkout's own extensions, which keep their XLA handlers."""

import os
import re
import subprocess
import sys
import urllib.request
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

USE = """
import numpy as np, quadgen, sys
assert "sympy" not in sys.modules and "casadi" not in sys.modules
p = quadgen.Params.preset("hummingbird")  # the plus airframe's own
for backend in ("extension", "numpy"):
    model = quadgen.load(backend)
    x = np.zeros(12); x[6] = 0.3
    assert np.allclose(model.f(x, model.hover_input(p), p), 0, atol=1e-15)
    print(backend, repr(model.step(np.linspace(0, 1, 12), [0, 0, 0, 0.2], 0.01, p)[5]))
assert quadgen.airframes() == ("hexa", "plus", "x", "x_full")
for preset, rotors in (("crazyflie", 4), ("firefly", 6)):  # every model's extension is in the wheel
    model, q = quadgen.vehicle(preset)
    assert model.backend == "extension" and model.rotor_count == rotors
    assert np.allclose(model.rotor_speeds_from_inputs(model.hover_input(q), q) ** 2, q.m * q.g / (rotors * q.k_f))
print("sympy" in sys.modules, quadgen.__file__)
"""


# Hovering open loop from a 0.4 rad roll: every flight drifts out of its 0.5 m bound within 2 s.
OPEN_LOOP_STUDY = """
params = "crazyflie"
dt = 0.005
duration = 2.0
flights = 20
seed = 1
[start]
theta3 = 0.4
[[schedule]]
at = 0.0
hover = true
[vary.params]
m = { relative = 0.05 }
[success]
position_bound = 0.5
"""


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """The wheel the README builds (`pip wheel --no-deps -w dist .`, in an isolated build environment)."""
    dist = tmp_path_factory.mktemp("dist")
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-w", str(dist), "."], cwd=ROOT,
                           capture_output=True, text=True)
    assert built.returncode == 0, built.stderr[-3000:]
    return next(dist.glob("quadgen-*.whl"))


@pytest.mark.slow
def test_wheel_installs_and_runs_with_numpy_alone(tmp_path, wheel):
    assert "-cp3" in wheel.name  # a platform wheel: the extension is inside
    venv.create(tmp_path / "env", with_pip=True)
    python = tmp_path / "env" / "bin" / "python"
    installed = subprocess.run([str(python), "-m", "pip", "install", "--quiet", str(wheel)], capture_output=True, text=True)
    assert installed.returncode == 0, installed.stderr[-3000:]
    listed = subprocess.run([str(python), "-m", "pip", "list", "--format=freeze"], capture_output=True, text=True).stdout
    assert {line.split("==")[0].lower() for line in listed.split()} <= {"quadgen", "numpy", "pip", "setuptools"}
    run = subprocess.run([str(python), "-c", USE], cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[0].split()[1] == lines[1].split()[1]  # the extension and the NumPy module agree
    assert lines[2].startswith("False ") and str(tmp_path / "env") in lines[2]

    quadgen = tmp_path / "env" / "bin" / "quadgen"

    def command(*args):
        return subprocess.run([str(quadgen), *args], cwd=tmp_path, capture_output=True, text=True, timeout=120)

    assert command("--help").returncode == 0
    shown = command("params", "crazyflie")
    assert shown.returncode == 0 and "m    = 0.027" in shown.stdout
    for generation in ("generate", "check"):
        refused = command(generation)
        assert refused.returncode == 2 and refused.stderr.count("\n") == 1, refused.stderr
        assert "needs the generate extra" in refused.stderr and "pip install 'quadgen[generate]'" in refused.stderr
    # a study in this process needs NumPy alone (open loop: no LQR to design); its files, the study extra
    study_file = tmp_path / "open_loop_study.toml"
    study_file.write_text(OPEN_LOOP_STUDY)
    studied = subprocess.run([str(python), "-c", "import quadgen.study as s; r = s.run('open_loop_study.toml'); "
                              "print(r.summary.flights, r.summary.successes)"], cwd=tmp_path, capture_output=True, text=True)
    assert studied.returncode == 0 and studied.stdout.split() == ["20", "0"], studied.stderr
    refused = command("study", str(study_file))
    assert refused.returncode == 2 and refused.stderr.count("\n") == 1, refused.stderr
    assert "pip install 'quadgen[study]'" in refused.stderr and not (tmp_path / "study").exists()
    server = subprocess.Popen([str(quadgen), "explore", "--port", "0", "--no-browser"], cwd=tmp_path,
                              stdout=subprocess.PIPE, text=True)
    try:
        url = re.search(r"http://\S+", server.stdout.readline()).group(0)
        for name in ("index.html", "explorer-config.js", "explorer.js", "three.js", "../javascript/plus.js",
                     "../javascript/algorithms.js"):
            with urllib.request.urlopen(url.replace("index.html", name), timeout=30) as page:
                assert page.status == 200 and len(page.read()) > 1000
    finally:
        server.terminate()
        server.wait(timeout=30)


# An octocopter of the user's, outside any checkout.
OCTO = 'name = "octo"\n' + "".join(f'[[rotor]]\nangle = {45 * i}\nspin = "{("clockwise", "anticlockwise")[i % 2]}"\n'
                                   for i in range(8))
FLY_OCTO = """
import numpy as np, quadgen
print(",".join(quadgen.airframes()))
p = quadgen.Params.preset("hummingbird").replace(airframe="octo")
fast, slow = quadgen.load("extension", airframe="octo"), quadgen.load("numpy", airframe="octo")
x = np.random.default_rng(1).normal(scale=0.3, size=(16, 12))
u = fast.hover_input(p) + np.random.default_rng(2).normal(scale=0.1, size=(16, 4))
print(bool(np.allclose(fast.step(x, u, 0.01, p), slow.step(x, u, 0.01, p), rtol=1e-13, atol=1e-13)))
"""


@pytest.mark.slow
def test_a_users_airframe_generates_builds_and_flies_from_the_wheel_outside_a_checkout(tmp_path, wheel):
    venv.create(tmp_path / "env", with_pip=True)
    python, quadgen = tmp_path / "env" / "bin" / "python", tmp_path / "env" / "bin" / "quadgen"
    installed = subprocess.run([str(python), "-m", "pip", "install", "--quiet", f"{wheel}[generate]"],
                               capture_output=True, text=True)
    assert installed.returncode == 0, installed.stderr[-3000:]
    (tmp_path / "octo.toml").write_text(OCTO)
    environment = {**os.environ, "HOME": str(tmp_path / "home"), "XDG_DATA_HOME": "", "QUADGEN_MODELS": "",
                   "QUADGEN_GENERATE_CACHE": ""}
    folder = tmp_path / "home" / ".local" / "share" / "quadgen" / "models"  # the documented default
    for command in (["generate", "--airframe", "octo.toml"], ["build"]):
        done = subprocess.run([str(quadgen), *command], cwd=tmp_path, env=environment, capture_output=True, text=True,
                              timeout=600)
        assert done.returncode == 0, done.stdout + done.stderr
    assert (folder / "metadata" / "octo.py").is_file() and list((folder / "lib").glob("_ext_octo*.so"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["env", "home", "octo.toml"]  # nothing else written here
    flown = subprocess.run([str(python), "-c", FLY_OCTO], cwd=tmp_path, env=environment, capture_output=True, text=True)
    assert flown.returncode == 0 and flown.stdout.split() == ["hexa,octo,plus,x,x_full", "True"], flown.stderr


HANDLERS = "import importlib, sys; print(len(importlib.import_module(sys.argv[1]).XLA_HANDLERS))"


@pytest.mark.slow
def test_building_the_wheel_leaves_the_checkouts_extensions_their_xla_handlers(wheel):
    """The wheel's build (pip's isolated environment: no jaxlib, no XLA handlers) writes build/lib.*
    in the checkout; `quadgen build` afterwards keeps the checkout's own modules, handlers and all,
    where `setup.py build_ext --inplace` took the wheel's up-to-date ones as its own and copied
    them into src/quadgen/."""
    pytest.importorskip("jaxlib")
    from quadgen import ext_build, pipeline

    built = {model: ext_build.module_file(ROOT / "src" / "quadgen", model).read_bytes() for model in ext_build.models(ROOT / "generated")}
    (wheels,) = (ROOT / "build").glob(f"lib.*-{sys.implementation.cache_tag}")
    for model in built:
        handlers = subprocess.run([sys.executable, "-c", HANDLERS, f"_ext_{model}"], cwd=wheels / "quadgen",
                                  capture_output=True, text=True)
        assert handlers.stdout.split() == ["0"], handlers.stderr  # what would have been copied in
    assert pipeline.build() == []
    for model, module in built.items():
        assert ext_build.module_file(ROOT / "src" / "quadgen", model).read_bytes() == module
        handlers = subprocess.run([sys.executable, "-c", HANDLERS, f"quadgen._ext_{model}"], capture_output=True, text=True)
        assert int(handlers.stdout) > 0, handlers.stderr


@pytest.mark.slow
def test_an_editable_install_compiles_nothing_into_the_checkout(tmp_path):
    """`pip install -e .` builds in pip's isolated environment, without jaxlib: it leaves the
    checkout's extensions to `quadgen build` (which the Makefile runs after it)."""
    built = {path: path.read_bytes() for path in (ROOT / "src" / "quadgen").glob("_ext_*.so")}
    venv.create(tmp_path / "env", with_pip=True)
    installed = subprocess.run([str(tmp_path / "env" / "bin" / "python"), "-m", "pip", "install", "--no-deps", "-v", "-e",
                                str(ROOT)], capture_output=True, text=True)
    assert installed.returncode == 0, installed.stderr[-3000:]
    assert "gcc" not in installed.stdout and "building '" not in installed.stdout
    assert {path: path.read_bytes() for path in (ROOT / "src" / "quadgen").glob("_ext_*.so")} == built


def test_a_change_of_flags_rebuilds_an_extension(tmp_path):
    """The file of the flags an extension depends on is written when they change (jaxlib's header
    found or gone), and only then: setuptools rebuilds by the files' times alone."""
    from quadgen import ext_build

    path = Path(ext_build.flags_file(tmp_path, ()))
    written = path.read_text()
    assert '"QG_XLA_FFI"' in written if ext_build.XLA_INCLUDE else '"QG_XLA_FFI"' not in written
    os.utime(path, ns=(1, 1))
    assert ext_build.flags_file(tmp_path, ()) == str(path) and path.stat().st_mtime_ns == 1  # the same: kept
    ext_build.flags_file(tmp_path, ("QG_BASELINE_ONLY",))
    assert path.stat().st_mtime_ns > 1 and '"QG_BASELINE_ONLY"' in path.read_text()
