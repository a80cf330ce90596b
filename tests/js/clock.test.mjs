// Real time without a page: frames driven by hand, the wall clock set by the test.
import assert from "node:assert/strict";
import { test } from "node:test";

import { createClock } from "../../templates/explorer/src/clock.js";
import { pageless } from "./support.mjs";

/** A clock over a fresh page's simulation, with frames that run when `frame(ms)` says. */
function clocked() {
    const simulation = pageless();
    let now = 0, pending = null;
    const clock = createClock({ simulation, changed: () => null, frames: {
        request: (callback) => { pending = callback; return 1; }, cancel: () => { pending = null; }, now: () => now } });
    simulation.setAirframe("plus");
    const frame = (ms) => { now += ms; const run = pending; pending = null; run(); };
    return { simulation, clock, frame };
}

test("simulated time follows the wall clock at the chosen speed, whatever the frame rate", () => {
    for (const [speed, ms] of [[1, 1000 / 60], [4, 100], [0.5, 1000 / 60]]) {
        const { simulation, clock, frame } = clocked();
        clock.play(speed);
        for (let k = 0; k < Math.round(2000 / ms); ++k) frame(ms);
        assert.equal(simulation.sim.steps, Math.round(2 * speed / simulation.sim.dt), `speed ${speed}, a frame every ${ms} ms`);
        assert.ok(Math.abs(clock.clock.achieved - speed) <= 1e-9 * speed);
    }
});

test("a stalled frame makes up for 0.25 s at most, and a paused clock takes no step", () => {
    const { simulation, clock, frame } = clocked();
    clock.play(1);
    frame(5000);
    assert.equal(simulation.sim.steps, 25);
    clock.pause();
    assert.equal(clock.playing(), false);
    assert.throws(() => clock.setSpeed("20"), { message: "speed: from 0.1 to 10 (simulated seconds per second), got 20" });
});
