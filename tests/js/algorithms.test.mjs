// algorithms.js, the algorithms every model's script shares: RK4, the step, the LQR, the closed loop.
import assert from "node:assert/strict";
import { test } from "node:test";

import { algorithms, apart, largest, models, needsReference, reference } from "./support.mjs";

test("rk4 is the classical RK4 polynomial on y' = -y", () => {
    for (const h of [0.01, 0.1, 0.5]) {
        const [y] = algorithms.rk4(([v]) => [-v], [1], h);
        assert.ok(Math.abs(y - (1 - h + h ** 2 / 2 - h ** 3 / 6 + h ** 4 / 24)) <= 4e-16);
    }
});

test("each model's step is the NumPy backend's at the reference points", needsReference, () => {
    for (const { airframe, x, u, p, dt, next } of reference.steps) {
        const made = models[airframe].step(x, u, dt, p);
        assert.ok(apart(made, next, largest(next) + 1) <= 1e-13, `${airframe}: ${apart(made, next)}`);
    }
});

test("expm of a rotation's generator is the rotation", () => {
    for (const angle of [0.3, 2.0, 40.0]) {
        const E = algorithms.expm([[0, -angle], [angle, 0]]);
        const expected = [[Math.cos(angle), -Math.sin(angle)], [Math.sin(angle), Math.cos(angle)]];
        assert.ok(apart(E, expected) <= 1e-12, `angle ${angle}: ${apart(E, expected)}`);
    }
});

test("the LQR's gains are quadgen.control.lqr's (SciPy's Riccati solver) for every model", needsReference, () => {
    for (const { airframe, p, dt, tolerances, rotorThrust, K } of reference.lqr) {
        const model = models[airframe];
        const u = model.hover_input(p), x = new Array(model.NAMES.x.length).fill(0);
        const W = model.NAMES.u.map((_, i) => model.NAMES.sigma.map((__, j) => model.inputs_from_rotor_speeds(model.NAMES.sigma.map((___, k) => (k === j ? 1 : 0)), p)[i]));
        const weights = algorithms.bryson(model.NAMES.x, tolerances, rotorThrust, W, model.rotor_speed_squares_from_inputs(u, p));
        const design = algorithms.gains(model.A(x, u, p), model.B(x, u, p), dt, weights);
        assert.ok(apart(design.K, K, largest(K)) <= 1e-8, `${airframe} dt=${dt}: ${apart(design.K, K, largest(K))}`);
        assert.ok(design.residual <= 1e-9 * largest(design.P));
    }
});

test("wrappedAngle takes angles into (−π, π]", () => {
    assert.equal(algorithms.wrappedAngle(Math.PI), Math.PI);
    assert.equal(algorithms.wrappedAngle(-Math.PI), Math.PI);
    assert.ok(Math.abs(algorithms.wrappedAngle(2 * Math.PI + 0.5) - 0.5) <= 1e-15);
    assert.ok(Math.abs(algorithms.wrappedAngle(-2 * Math.PI - 0.5) + 0.5) <= 1e-15);
});

test("the closed loop flies the hexacopter from a metre away to its setpoint", needsReference, () => {
    const { airframe, p, dt, K, range } = reference.lqr.find((entry) => entry.airframe === "hexa");
    const model = models[airframe], n = model.NAMES.x.length;
    const x0 = new Array(n).fill(0), xRef = new Array(n).fill(0);
    x0[model.NAMES.x.indexOf(model.LAYOUT.position[0])] = 1;
    const design = { K, xRef, uRef: model.hover_input(p) };
    const wrapped = model.WRAPPED.map((name) => model.NAMES.x.indexOf(name));
    const { states, inputs } = algorithms.closedLoop(model, p, design, wrapped, range, x0, Math.round(10 / dt), dt);
    assert.equal(inputs.length, states.length - 1);
    const last = states[states.length - 1];
    assert.ok(Math.hypot(...model.LAYOUT.position.map((name) => last[model.NAMES.x.indexOf(name)])) < 1e-3, JSON.stringify(last));
});
