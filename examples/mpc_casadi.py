"""Model-predictive control of the Crazyflie with CasADi, closing the loop on the compiled model.

Each control step solves a multiple-shooting problem over the generated RK4 step: the states and
inputs of the horizon are the unknowns, and each shooting constraint is the step linearized about
the previous solution (shifted by one step), x_k+1 = step(x̄_k, ū_k) + ∂x⁺/∂x (x_k − x̄_k) +
∂x⁺/∂u (u_k − ū_k), with the generated step and step_jacobians as casadi.Functions: the exact
derivative of the integrator the plant flies (a real-time iteration, one Gauss-Newton step per
control step). The rotor limits are linear constraints on u (σ² = W⁻¹u in [σ_min², σ_max²]), the
terminal cost is the discrete LQR's P, and IPOPT solves each QP warm from the last plan. The plant
is the extension's step.

    python examples/mpc_casadi.py [--steps 100]
"""

import argparse
import time

import casadi
import numpy as np

import quadgen
from quadgen import control

DT = 0.02       # s, the control period and the model's step
HORIZON = 20    # steps: 0.4 s ahead


def problem(functions, p, Q, R, P):
    """The Opti problem of one control step, with its parameters."""
    opti = casadi.Opti()
    X, U = opti.variable(12, HORIZON + 1), opti.variable(4, HORIZON)
    x0, target, hover = opti.parameter(12), opti.parameter(12), opti.parameter(4)
    X_bar, U_bar = opti.parameter(12, HORIZON), opti.parameter(4, HORIZON)
    limits = opti.parameter(2)
    opti.subject_to(X[:, 0] == x0)
    cost = 0
    for k in range(HORIZON):
        nominal = functions["step"](X_bar[:, k], U_bar[:, k], DT, p)
        jx, ju = functions["step_jacobians"](X_bar[:, k], U_bar[:, k], DT, p)
        opti.subject_to(X[:, k + 1] == nominal + casadi.mtimes(jx, X[:, k] - X_bar[:, k])
                        + casadi.mtimes(ju, U[:, k] - U_bar[:, k]))
        squares = functions["rotor_speed_squares_from_inputs"](U[:, k], p)  # linear in u
        opti.subject_to(opti.bounded(limits[0] ** 2, squares, limits[1] ** 2))
        error, effort = X[:, k] - target, U[:, k] - hover
        cost += casadi.bilin(Q, error, error) + casadi.bilin(R, effort, effort)
    terminal = X[:, HORIZON] - target
    opti.minimize(cost + casadi.bilin(P, terminal, terminal))
    # a convex QP; CasADi's own qrqp stalls on its scaling (R ~ 1e5 against Q ~ 10)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "tol": 1e-10})
    return opti, (X, U), (x0, target, hover, X_bar, U_bar, limits)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100, help="control steps to fly (default 100: 2 s)")
    steps = parser.parse_args().steps

    plant, params = quadgen.vehicle("crazyflie")                 # the extension: the vehicle flown
    functions = quadgen.load("casadi", airframe=plant.model_name).functions
    Q, R = control.bryson(plant, params)
    terminal = control.lqr(plant, params, Q, R, dt=DT).P          # the discrete LQR's cost-to-go
    opti, (X, U), (x0, target, hover, X_bar, U_bar, limits) = problem(functions, params.array, Q, R, terminal)

    setpoint = np.zeros(12)
    setpoint[[0, 2]] = 1.0, -0.5                                  # 1 m forward, 0.5 m up (z points down)
    u_hover = plant.hover_input(params)
    opti.set_value(target, setpoint)
    opti.set_value(hover, u_hover)
    opti.set_value(limits, [params.sigma_min, params.sigma_max])
    x = np.zeros(12)
    guess_x, guess_u = np.tile(x, (HORIZON, 1)).T, np.tile(u_hover, (HORIZON, 1)).T
    states, inputs, seconds = [x], [], []
    for _ in range(steps):
        opti.set_value(x0, x)
        opti.set_value(X_bar, guess_x)
        opti.set_value(U_bar, guess_u)
        opti.set_initial(X, np.column_stack([x, guess_x]))  # warm: the last plan, shifted
        opti.set_initial(U, guess_u)
        start = time.perf_counter()
        solution = opti.solve()
        seconds.append(time.perf_counter() - start)
        planned_x, planned_u = solution.value(X), solution.value(U)
        u = planned_u[:, 0]
        x = plant.step(x, u, DT, params)                          # the plant: the compiled RK4 step
        states.append(x)
        inputs.append(u)
        # the next linearization: this plan shifted by one step, its last input held
        guess_x = np.column_stack([planned_x[:, 1:HORIZON], planned_x[:, HORIZON]])
        guess_u = np.column_stack([planned_u[:, 1:], planned_u[:, -1]])
    states, inputs = np.array(states), np.array(inputs)
    speeds = np.sqrt(np.maximum(plant.rotor_speed_squares_from_inputs(inputs, params), 0.0))
    print(f"MPC over {HORIZON} steps of {DT} s, {steps} control steps: one QP per step, median "
          f"{1e3 * np.median(seconds):.1f} ms")
    print(f"final position error {np.abs(states[-1, :3] - setpoint[:3]).max():.4f} m; rotor speeds within "
          f"[{speeds.min():.1f}, {speeds.max():.1f}] rad/s (limits [{params.sigma_min}, {params.sigma_max}])")


if __name__ == "__main__":
    main()
