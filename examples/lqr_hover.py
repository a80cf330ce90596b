"""Design an LQR about hover for the Crazyflie, fly a 1 m position step and a 45° yaw step in
closed loop (in C, rotors saturated at their limits), and plot both.

    python examples/lqr_hover.py [--out FOLDER]

Writes lqr_hover.png into FOLDER (the current folder by default) and prints the settling times.
"""

import argparse
from pathlib import Path

import numpy as np

import quadgen
from quadgen import control

DT = 0.002      # s
STEPS = 2000    # 4 s


def settling_time(t, error, band):
    """The time after which |error| stays within band."""
    outside = np.flatnonzero(np.abs(error) > band)
    return 0.0 if outside.size == 0 else t[outside[-1] + 1]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("."), help="folder for lqr_hover.png")
    out = parser.parse_args().out

    model, p = quadgen.vehicle("crazyflie")
    design = control.lqr(model, p, dt=DT)  # discrete LQR at the simulation's step, Bryson's default weights
    print(f"K: {design.K.shape}, largest closed-loop eigenvalue |λ| = {np.abs(design.eigenvalues).max():.4f}")

    x0 = np.zeros((2, 12))
    x0[0, 0] = 1.0            # 1 m forward of the setpoint
    x0[1, 6] = np.pi / 4      # yawed 45°
    flight = model.closed_loop(x0, design, DT, p, STEPS)
    position = settling_time(flight.t, flight.x[0, :, 0], 0.02)
    yaw = settling_time(flight.t, flight.x[1, :, 6], 0.02 * np.pi / 4)
    print(f"1 m step: within 2 cm after {position:.2f} s; 45° yaw step: within 2 % after {yaw:.2f} s")
    print(f"steps with a rotor at its limit: {flight.saturated[0].sum()} (position), {flight.saturated[1].sum()} (yaw)")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, 2, figsize=(11, 6), sharex=True, layout="constrained")
    figure.suptitle("LQR about hover, Crazyflie (x airframe): 1 m step and 45° yaw step")
    axes[0, 0].plot(flight.t, flight.x[0, :, 0], label="q1 (m)")
    axes[0, 0].plot(flight.t, flight.x[0, :, 7], label="θ2 pitch (rad)")
    axes[1, 0].plot(flight.t[:-1], flight.u[0, :, :3] * 1e3, label=["u1", "u2", "u3"])
    axes[0, 1].plot(flight.t, np.degrees(flight.x[1, :, 6]), label="θ1 yaw (°)")
    axes[1, 1].plot(flight.t[:-1], flight.u[1, :, :3] * 1e3, label=["u1", "u2", "u3"])
    for column, title in enumerate(("position step", "yaw step")):
        axes[0, column].set_title(title)
        axes[1, column].set(xlabel="t (s)", ylabel="torque applied (mN·m)")
        for row in range(2):
            axes[row, column].legend()
            axes[row, column].grid(alpha=0.3)
    out.mkdir(parents=True, exist_ok=True)
    figure.savefig(out / "lqr_hover.png", dpi=100)
    print(f"wrote {out / 'lqr_hover.png'}")


if __name__ == "__main__":
    main()
