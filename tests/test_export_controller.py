"""`quadgen export-controller`: the files a firmware build includes, compiled with the firmware
target's strict flags into a program that flies the design, against quadgen.control in float64."""

import os
import stat
import subprocess
from pathlib import Path

import numpy as np
import pytest

import quadgen
from quadgen import control
from quadgen.cli import main

EXPORTED = ("x.h", "x.c", "quadgen_control.h", "x_gains.h", "quadgen_design.h", "quadgen_example.c")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion", "-Wfloat-conversion"]
PROGRAM = r"""
#include <stdio.h>
#include "x_gains.h"

int main(void) {
    float x[12];
    for (int i = 0; i < 12; ++i) if (scanf("%f", &x[i]) != 1) return 2;
    float sigma[QUADGEN_X_F32_NSIGMA];
    unsigned clipped = quadgen_x_f32_control_rotor_speeds(x, QUADGEN_X_F32_X_REF, QUADGEN_X_F32_U_REF,
        QUADGEN_X_F32_K, QUADGEN_X_F32_P, QUADGEN_X_F32_SIGMA_MIN, QUADGEN_X_F32_SIGMA_MAX, sigma);
    printf("%u", clipped);
    for (int i = 0; i < QUADGEN_X_F32_NSIGMA; ++i) printf(" %.9g", (double)sigma[i]);
    printf(" %.9g\n", (double)QUADGEN_X_F32_DT);
    return 0;
}
"""


def test_the_exported_controller_flies_the_design_in_single_precision(tmp_path, capsys):
    out = tmp_path / "firmware"
    assert main(["export-controller", "crazyflie", "--out", str(out), "--dt", "0.002", "--setpoint", "q3=-1",
                 "--tolerance", "position=0.3"]) == 0
    assert [line.split()[-1] for line in capsys.readouterr().out.splitlines()[1:]] == [
        str(out / name) for name in EXPORTED]
    (tmp_path / "program.c").write_text(PROGRAM)
    build = subprocess.run(["gcc", *STRICT, "-O2", f"-I{out}", str(tmp_path / "program.c"), str(out / "x.c"), "-lm",
                            "-o", str(tmp_path / "program")], capture_output=True, text=True)
    assert build.returncode == 0 and build.stderr == "", build.stderr

    model, p = quadgen.vehicle("crazyflie")
    setpoint = np.zeros(12)
    setpoint[2] = -1.0
    Q, R = control.bryson(model, p, control.Tolerances(position=0.3))
    design = control.lqr(model, p, Q, R, dt=0.002, x_ref=setpoint)
    limits = np.array([p.sigma_min, p.sigma_max])
    rng = np.random.default_rng(5)
    for trial in range(20):
        x = setpoint + rng.normal(size=12) * np.r_[0.3, 0.3, 0.3, 0.5, 0.5, 0.5, 0.5, 0.2, 0.2, 2, 2, 2] * (trial % 4) / 3
        x = x.astype(np.float32).astype(float)  # what the program reads
        run = subprocess.run([str(tmp_path / "program")], input=" ".join(repr(float(v)) for v in x), capture_output=True,
                             text=True, check=True)
        mask, *speeds, dt = run.stdout.split()
        squares = model.rotor_speed_squares_from_inputs(design.u(x), p)
        clipped = np.clip(squares, limits[0] ** 2, limits[1] ** 2)
        saturated, sigma = bool((clipped != squares).any()), np.sqrt(clipped)
        assert float(dt) == np.float32(0.002)
        assert (int(mask) != 0) == saturated, trial
        # the float design against the double one: gains and state rounded to float, sums of 12 products
        assert np.allclose([float(s) for s in speeds], sigma, rtol=2e-4, atol=1e-3 * p.sigma_max), (trial, speeds, sigma)


@pytest.mark.parametrize("arguments, message", [
    (["--tolerance", "speed=1"], "--tolerance: expected NAME=VALUE with NAME one of position, velocity"),
    (["--tolerance", "position=fast"], "--tolerance: position must be a number, got 'fast'"),
    (["--tolerance", "position=-1"], "--tolerance: position must be a number from 0.001 to 1000 (m), got -1.0"),
    (["--tolerance", "position=1e-300"], "--tolerance: position must be a number from 0.001 to 1000 (m), got 1e-300"),
    (["--tolerance", "attitude=4"], "--tolerance: attitude must be a number from 0.001 to pi (rad), got 4.0"),
    (["--tolerance", "rotor_thrust=0.01"], "--tolerance: rotor_thrust must be a number from 0.02 to 10 (a fraction of "
                                           "the hover thrust), got 0.01"),
    (["--setpoint", "v1=1"], "--setpoint: expected NAME=VALUE with NAME one of q1, q2, q3, yaw"),
    (["--setpoint", "theta1=1e20"], "--setpoint: expected NAME=VALUE with NAME one of q1, q2, q3, yaw, got "
                                    "'theta1=1e20'"),
    (["--setpoint", "q3=1e308"], "--setpoint: q3 must be within ±10000 m (where a float resolves a millimetre), "
                                 "got 1e+308"),
    (["--setpoint", "q1=-10000.5"], "--setpoint: q1 must be within ±10000 m"),
    (["--setpoint", "yaw=1e20"], "--setpoint: yaw must be within ±pi rad (the yaw error is wrapped into "
                                    "(-pi, pi]), got 1e+20"),
    (["--setpoint", "yaw=nan"], "--setpoint: yaw must be within ±pi rad"),
    (["--dt", "0"], "--dt: expected a control period from 0.0001 s (10 kHz) to 0.1 s (10 Hz), got 0.0"),
    (["--dt", "1e-300"], "--dt: expected a control period from 0.0001 s (10 kHz) to 0.1 s (10 Hz), got 1e-300"),
    (["--dt", "1e-20"], "--dt: expected a control period from 0.0001 s (10 kHz) to 0.1 s (10 Hz), got 1e-20"),
    (["--dt", "1e9"], "--dt: expected a control period from 0.0001 s (10 kHz) to 0.1 s (10 Hz), got 1000000000.0"),
    (["--dt", "0.2"], "--dt: expected a control period from 0.0001 s (10 kHz) to 0.1 s (10 Hz), got 0.2"),
    # within every range, but together too badly scaled for the Riccati solver: lqr's words, one line
    (["--tolerance", "position=1000", "--tolerance", "velocity=1000", "--tolerance", "yaw=3.14159",
      "--tolerance", "attitude=3.14159", "--tolerance", "rate=1000", "--tolerance", "rotor_thrust=0.02", "--dt",
      "0.0001"], "lqr: the Riccati solver's P leaves a residual of"),
    (["--tolerance", "position=1000", "--tolerance", "velocity=0.001", "--tolerance", "yaw=0.001",
      "--tolerance", "attitude=0.001", "--tolerance", "rate=0.01", "--tolerance", "rotor_thrust=0.02"],
     "lqr: no weight on position: q2 is not detectable"),
])
def test_a_design_that_cannot_be_made_is_one_line_and_writes_nothing(arguments, message, tmp_path, capsys):
    out = tmp_path / "firmware"
    assert main(["export-controller", "hummingbird", "--out", str(out), *arguments]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("quadgen: ") and message in error and "\n" not in error, error
    assert not out.exists()


@pytest.mark.parametrize("arguments, message", [
    (["--tolerance", "position=1e-300"], "--tolerance: position must be a number from 0.001 to 1000 (m), got 1e-300"),
    (["--setpoint", "q3=1e308"], "--setpoint: q3 must be within ±10000 m"),
    (["--setpoint", "yaw=1e20"], "--setpoint: yaw must be within ±pi rad"),
    (["--setpoint", "theta1=1e20"], "--setpoint: expected NAME=VALUE with NAME one of q1, q2, q3, yaw"),
    (["--dt", "1e-20"], "--dt: expected a control period from 0.0001 s (10 kHz) to 0.1 s (10 Hz), got 1e-20"),
    (["--dt", "1e9"], "--dt: expected a control period from 0.0001 s (10 kHz) to 0.1 s (10 Hz), got 1000000000.0"),
])
def test_a_variants_design_is_refused_by_the_same_rules(arguments, message, tmp_path, capsys):
    """crazyflie_full (x_full: a quaternion, commanded rotor speeds) takes the setpoint and the
    ranges the notes' models do."""
    out = tmp_path / "firmware"
    assert main(["export-controller", "crazyflie_full", "--out", str(out), *arguments]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("quadgen: ") and message in error and "\n" not in error, error
    assert not out.exists()


@pytest.mark.parametrize("arguments", [["--dt", "0.0001"], ["--dt", "0.1"], ["--setpoint", "q1=-10000"],
                                       ["--setpoint", "yaw=3.14159"], ["--tolerance", "position=0.001"],
                                       ["--tolerance", "rotor_thrust=10"]])
def test_the_ends_of_each_range_are_exported(arguments, tmp_path, capsys):
    assert main(["export-controller", "hummingbird", "--out", str(tmp_path / "firmware"), *arguments]) == 0
    assert (tmp_path / "firmware" / "plus_gains.h").is_file()


def test_an_out_that_is_a_file_is_one_line(tmp_path, capsys):
    taken = tmp_path / "taken"
    taken.write_text("mine")
    assert main(["export-controller", "hummingbird", "--out", str(taken)]) == 2
    assert "quadgen: " in capsys.readouterr().err and taken.read_text() == "mine"


def exported(tmp_path, capsys, vehicle="crazyflie"):
    status = main(["export-controller", vehicle, "--out", str(tmp_path / "u")])
    return status, capsys.readouterr()


def test_a_file_the_export_did_not_write_is_kept_and_refused_in_one_line(tmp_path, capsys):
    out = tmp_path / "u"
    out.mkdir()
    (out / "x.c").write_text("mine\n")
    status, said = exported(tmp_path, capsys)
    assert status == 2 and said.err.count("\n") == 1 and "Traceback" not in said.err
    assert f"{out / 'x.c'}: a file export-controller did not write" in said.err and "nothing was written" in said.err
    assert sorted(p.name for p in out.iterdir()) == ["x.c"] and (out / "x.c").read_text() == "mine\n"


def test_exporting_again_updates_its_own_files_keeps_the_users_and_refuses_an_edited_one(tmp_path, capsys):
    out = tmp_path / "u"
    assert exported(tmp_path, capsys)[0] == 0
    first = {p.name: p.read_bytes() for p in out.iterdir()}
    assert {*EXPORTED, "quadgen-export.sha256"} == set(first)
    (out / "main.c").write_text("the user's program\n")
    assert exported(tmp_path, capsys, "hummingbird")[0] == 0  # another model beside it, same folder
    assert exported(tmp_path, capsys)[0] == 0  # the first again: its own files replaced, nothing refused
    assert (out / "main.c").read_text() == "the user's program\n" and (out / "plus_gains.h").is_file()
    assert all((out / name).read_bytes() == data for name, data in first.items() if name != "quadgen-export.sha256")
    (out / "x_gains.h").write_text("edited by hand\n")
    status, said = exported(tmp_path, capsys)
    assert status == 2 and f"{out / 'x_gains.h'}: changed since export-controller wrote it" in said.err
    assert (out / "x_gains.h").read_text() == "edited by hand\n"


def test_the_files_take_the_umasks_mode_and_a_killed_exports_temporaries_are_removed(tmp_path, capsys):
    out = tmp_path / "u"
    out.mkdir()
    leftover = out / ".x.c.12345.tmp"  # what an export killed between its write and its rename leaves
    leftover.write_text("half")
    previous = os.umask(0o022)
    try:
        assert exported(tmp_path, capsys)[0] == 0
    finally:
        os.umask(previous)
    assert not leftover.exists()
    assert {p.name: stat.S_IMODE(p.stat().st_mode) for p in out.iterdir()} == dict.fromkeys(
        (*EXPORTED, "quadgen-export.sha256"), 0o644)


def test_the_export_designs_at_2_ms_unless_told_and_its_example_flies_it(tmp_path, capsys):
    """The default design is the discrete one at the Crazyflie's 500 Hz; the example program the
    export writes, built with the strict flags, flies it on the float model's RK4 step from 0.5 m
    off in each coordinate and 0.5 rad in yaw, to within 1 cm in 5 s."""
    out = tmp_path / "firmware"
    assert main(["export-controller", "crazyflie", "--out", str(out)]) == 0
    assert "LQR (dt = 0.002 s, 36 of K's 48 gains structurally zero)" in capsys.readouterr().out
    assert "#define QUADGEN_X_F32_DT 2e-03f" in (out / "x_gains.h").read_text()
    build = subprocess.run(["gcc", *STRICT, "-O2", str(out / "quadgen_example.c"), str(out / "x.c"), "-lm", "-o",
                            str(tmp_path / "example")], capture_output=True, text=True)
    assert build.returncode == 0 and build.stderr == "", build.stderr
    run = subprocess.run([str(tmp_path / "example")], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout
    lines = run.stdout.splitlines()
    assert lines[0] == f"t = 0.0 s: {np.sqrt(3 * 0.5 ** 2):.4f} m from the setpoint"
    # the same flight in double: the NumPy loop over the same design (the export's, zeros and all)
    model, p = quadgen.vehicle("crazyflie")
    design = control.lqr(model, p, dt=0.002)
    x0 = np.zeros(12)
    x0[[0, 1, 2, 6]] = 0.5
    flight = model.closed_loop(x0, design, 0.002, p, 2500)
    final = float(lines[-1].split()[4])
    assert final < 0.01 and abs(final - np.linalg.norm(flight.x[-1, :3])) < 1e-4, (final, flight.x[-1, :3])


def gains(path):
    """K as the exported header holds it (floats read back)."""
    text = path.read_text()
    body = text[text.index("_K[48] = {") + len("_K[48] = {"):text.index("};", text.index("_K[48]"))]
    return np.array([float(v.strip().rstrip("f")) for v in body.split(",") if v.strip()]).reshape(4, 12)


def test_gains_are_exactly_zero_where_the_problem_splits_and_only_there(tmp_path, capsys):
    """At hover facing θ1 = 0 the x model's problem splits into four (along world x with pitch and
    the pitch torque, along y with roll and the roll torque, the height with the thrust, the yaw
    with its torque): K's entries between them are exact zeros. Facing 0.7 rad, x and y are
    coupled through the yaw (the tilt that moves the vehicle along x moves it along y too), and
    the zeros between them are gone: the structure decides, not the size."""
    groups = {0: [1, 4, 8, 9], 1: [0, 3, 7, 10], 2: [6, 11], 3: [2, 5]}  # input: the states that move it
    model, p = quadgen.vehicle("crazyflie")
    solved = control.lqr(model, p, dt=0.002).K
    assert main(["export-controller", "crazyflie", "--out", str(tmp_path / "a")]) == 0
    K = gains(tmp_path / "a" / "x_gains.h")
    for i, states in groups.items():
        others = [j for j in range(12) if j not in states]
        assert (K[i, others] == 0).all() and (K[i, states] != 0).all(), (i, K[i])
        assert np.abs(solved[i, others]).max() < 1e-12 * np.abs(solved).max()  # what the solver left there
        assert np.allclose(K[i, states], solved[i, states], rtol=1e-7)
    assert main(["export-controller", "crazyflie", "--out", str(tmp_path / "b"), "--setpoint", "yaw=0.7"]) == 0
    turned = gains(tmp_path / "b" / "x_gains.h")
    assert (turned[0, [0, 3]] != 0).all() and (turned[1, [1, 4]] != 0).all()
    assert (turned[2, [0, 1, 2, 3, 4, 5, 7, 8, 9, 10]] == 0).all() and (turned[3, [6, 11]] == 0).all()
