// The explorer's simulation, layout, history and plotting with no page, on the committed models.
import assert from "node:assert/strict";
import { test } from "node:test";

import { rowLayout, History, HISTORY, HISTORY_DROP } from "../../templates/explorer/src/history.js";
import { layoutOf } from "../../templates/explorer/src/layout.js";
import { parseNumber, parseNumbers } from "../../templates/explorer/src/numbers.js";
import { ticks } from "../../templates/explorer/src/plotting.js";
import { thrustLengths } from "../../templates/explorer/src/geometry.js";
import { apart, models, needsReference, pageless, reference } from "./support.mjs";

test("the layout is read from the model's script: the notes' states by kind, yaw wrapped", () => {
    const layout = layoutOf(models.plus);
    assert.deepEqual([layout.position, layout.velocity, layout.attitude, layout.rates], [[0, 1, 2], [3, 4, 5], [6, 7, 8], [9, 10, 11]]);
    assert.deepEqual(layout.labels.slice(6, 9), ["θ1 yaw", "θ2 pitch", "θ3 roll"]);
    assert.deepEqual(layout.groups.map(([title]) => title), ["position q", "velocity v", "Euler angles θ", "body rates w"]);
    assert.equal(layout.yaw, 6);
    assert.deepEqual([layout.torques, layout.thrust, layoutOf(models.hexa).rotors], [[0, 1, 2], 3, 6]);
});

test("numbers are decimal and finite, or refused saying so", () => {
    assert.equal(parseNumber(" -1.5e3 ", "dt"), -1500);
    assert.throws(() => parseNumber("0x10", "dt"), { message: 'dt: expected a finite number, got "0x10"' });
    assert.throws(() => parseNumber("", "dt"), RangeError);
    assert.throws(() => parseNumbers("1,2", 3, "sigma"), { message: "sigma: expected 3 numbers separated by commas, got 2" });
});

test("the history drops its oldest rows at once when full", () => {
    const row = rowLayout(2, 1), history = new History(row);
    for (let n = 0; n <= HISTORY; ++n) history.push(n, [n, -n], [0, 0], [1]);
    assert.equal(history.length, HISTORY - HISTORY_DROP + 1);
    assert.equal(history.t(0), HISTORY_DROP);
    assert.deepEqual(history.get(history.length - 1, "x", 2), [HISTORY, -HISTORY]);
});

test("ticks are round numbers 1, 2 or 5 times a power of ten apart", () => {
    assert.deepEqual(ticks(0, 1, 5), { values: [0, 0.2, 0.4, 0.6000000000000001, 0.8, 1], spacing: 0.2 });
    assert.deepEqual(ticks(0, 30, 4), { values: [0, 10, 20, 30], spacing: 10 });
});

test("the page's steps are the model's rollout, and at hover each thrust arrow is one arm length", () => {
    const simulation = pageless(), { sim } = simulation;
    simulation.setAirframe("x");
    const model = models.x, sigma = simulation.hoverSigma().map((s, i) => s * (1 + 0.01 * i));
    simulation.setRotorSpeeds(sigma);
    const expected = model.rollout(sim.x0, new Array(50).fill(model.inputs_from_rotor_speeds(sigma, sim.p)), sim.dt, sim.p);
    const state = simulation.step(50);
    assert.deepEqual(state.x, expected[50]);
    assert.equal(state.steps, 50);
    const hover = model.rotor_speed_squares_from_inputs(model.hover_input(sim.p), sim.p);
    assert.ok(apart(thrustLengths(sim.p, simulation.layout(), hover), hover.map(() => 1)) <= 1e-12);
});

test("closed loop, the page settles the hexacopter at its setpoint", () => {
    const simulation = pageless();
    simulation.setAirframe("hexa");
    simulation.setLoop("closed");
    simulation.setSetpoint({ q: [0.5, -0.5, -1], yaw: 0.3 });
    const state = simulation.step(1000);
    assert.notEqual(state.settledSince, null);
    assert.ok(apart(state.x.slice(0, 3), [0.5, -0.5, -1]) < 0.01 && Math.abs(state.x[6] - 0.3) < Math.PI / 180);
});

test("refused settings leave everything as it was, with the runtime's words", () => {
    const simulation = pageless();
    simulation.setAirframe("plus");
    const before = simulation.state();
    assert.throws(() => simulation.setParams({ m: -1 }), { message: "setParams: p: m must be > 0 (kg), got -1" });
    assert.throws(() => simulation.setParams("nothing"), RangeError);
    assert.throws(() => simulation.setDt(0), { message: "dt: must be a finite number > 0, got 0" });
    assert.deepEqual(simulation.state(), before);
});

test("the ghost is the linear model: RK4 of A δx + B δu from hover, as integrated in Python", needsReference, () => {
    const { airframe, sigma, steps, ghost } = reference.ghost;
    const simulation = pageless();
    simulation.setAirframe(airframe);
    simulation.setRotorSpeeds(sigma);
    const state = simulation.step(steps);
    assert.ok(apart(state.ghost, ghost, 1) <= 1e-12, `${apart(state.ghost, ghost)}`);
});
