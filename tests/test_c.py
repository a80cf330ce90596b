"""The C99 library: compiled with strict flags, run by a small C program with no Python in it,
and its numbers compared with the derivation and with the extension."""

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import quadgen
from quadgen import Params
from reference import assert_close, evaluate, step

ROOT = Path(__file__).resolve().parents[1]
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


@pytest.fixture(scope="module")
def program(tmp_path_factory):
    binary = tmp_path_factory.mktemp("c") / "exercise"
    subprocess.run(["gcc", *STRICT, "-O2", f"-I{ROOT / 'generated/c'}", str(ROOT / "generated/c/plus.c"),
                    str(ROOT / "tests/c/exercise.c"), "-lm", "-o", str(binary)], check=True, capture_output=True, text=True)
    return binary


@pytest.mark.parametrize("model", ["plus", "x", "hexa"])
@pytest.mark.parametrize("flags", [["-O0"], ["-O3"], ["-Os", "-ffp-contract=off"]])
def test_library_compiles_warning_free_with_strict_flags(tmp_path, flags, model):
    done = subprocess.run(["gcc", *STRICT, *flags, "-c", str(ROOT / f"generated/c/{model}.c"), "-o", str(tmp_path / "q.o")],
                          capture_output=True, text=True)
    assert done.returncode == 0 and done.stderr == "", done.stderr


def test_every_model_links_into_one_program_with_its_own_prefix(tmp_path):
    """A program flying a plus, an X and a hexacopter at once: the hover thrust of each is m g,
    and each model's hover input is the same in u (the dynamics in u are the airframe's own
    only through the mixer)."""
    source = tmp_path / "three.c"
    source.write_text("""#include <stdio.h>
#include "plus.h"
#include "x.h"
#include "hexa.h"
int main(void) {
    const double p[8] = {0.68, 9.80665, 0.17, 8.54858e-06, 1.3677728e-07, 0.007, 0.007, 0.012};
    double a[4], b[4], c[4], sigma[6], u[4];
    quadgen_plus_hover_input(p, a); quadgen_x_hover_input(p, b); quadgen_hexa_hover_input(p, c);
    quadgen_hexa_rotor_speeds_from_inputs(c, p, sigma);
    quadgen_hexa_inputs_from_rotor_speeds(sigma, p, u);
    printf("%d %d %d %.17g %.17g %.17g\\n", QUADGEN_PLUS_NSIGMA, QUADGEN_X_NSIGMA, QUADGEN_HEXA_NSIGMA, a[3], b[3], u[3]);
    return 0;
}
""")
    binary = tmp_path / "three"
    subprocess.run(["gcc", *STRICT, f"-I{ROOT / 'generated/c'}", str(source), *(str(ROOT / f"generated/c/{m}.c") for m in ("plus", "x", "hexa")),
                    "-lm", "-o", str(binary)], check=True, capture_output=True, text=True)
    counts_and_thrusts = subprocess.run([str(binary)], check=True, capture_output=True, text=True).stdout.split()
    assert counts_and_thrusts[:3] == ["4", "4", "6"]
    np.testing.assert_allclose([float(t) for t in counts_and_thrusts[3:]], 0.68 * 9.80665, rtol=1e-15)


def test_header_compiles_as_cpp(tmp_path):
    if shutil.which("g++") is None:
        pytest.skip("needs g++")
    source = tmp_path / "use.cpp"
    source.write_text('#include "plus.h"\nint main() { double o[4]; const double p[8] = {1, 9.8, 1, 1, 1, 1, 1, 1}; quadgen_plus_hover_input(p, o); return o[3] > 0 ? 0 : 1; }\n')
    done = subprocess.run(["g++", "-Wall", "-Wextra", "-Werror", f"-I{ROOT / 'generated/c'}", "-c", str(source), "-o", str(tmp_path / "use.o")],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def points():
    rng = np.random.default_rng(11)
    rows = []
    for preset in ("crazyflie", "hummingbird"):
        p = Params.preset(preset)
        for _ in range(10):
            x = rng.uniform(-3, 3, 12)
            x[7] = rng.uniform(-1.4, 1.4)
            hover = p.m * p.g
            u = np.r_[rng.normal(scale=1e-3 * hover * p.l, size=3), hover * rng.uniform(0.2, 2)]
            sigma = rng.uniform(0, p.sigma_max, 4)
            rows.append((x, u, p.array, sigma))
    p = Params.preset("crazyflie")
    rows.append((np.zeros(12), np.array([0.0, 0.0, 0.01, 0.0]), p.array, np.zeros(4)))  # infeasible: yaw torque, no thrust
    return rows


def run(program, rows, dt):
    text = f"{dt!r}\n" + "\n".join(" ".join(repr(float(v)) for v in np.concatenate(r)) for r in rows) + "\n"
    done = subprocess.run([str(program)], input=text, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    results, current = [], {}
    for line in done.stdout.splitlines():
        name, *values = line.split()
        current[name] = np.array([float(v) for v in values])
        if name == "mask":
            results.append(current)
            current = {}
    assert len(results) == len(rows)
    return results


def test_c_program_agrees_with_the_derivation_and_the_extension(program):
    rows, dt = points(), 0.002
    results = run(program, rows, dt)
    ext = quadgen.load()
    for (x, u, p, sigma), out in zip(rows, results):
        assert_close(out["f"], *evaluate("f", x, u, p), "C f")
        assert_close(out["A"].reshape(12, 12), *evaluate("A", x, u, p), "C A")
        assert_close(out["B"].reshape(12, 4), *evaluate("B", x, u, p), "C B")
        assert_close(out["step"], *step(x, u, dt, p), "C step")
        assert_close(out["mixer"], *evaluate("inputs_from_rotor_speeds", sigma, p), "C mixer")
        assert_close(out["squares"], *evaluate("rotor_speed_squares_from_inputs", u, p), "C W⁻¹u")
        # The library uses libm's sin and cos, the extension's kernels their own (within 3 ulp).
        np.testing.assert_allclose(out["step"], ext.step(x, u, dt, p), rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(out["A"], ext.A(x, u, p).ravel(), rtol=1e-13, atol=1e-15)
    assert [int(r["mask"][0]) for r in results[:-1]] == [0] * (len(rows) - 1)
    assert int(results[-1]["mask"][0]) == 0b0101  # rotors 1 and 3 would need σ² < 0
