// Real time: simulated time follows the wall clock at a chosen speed.

import { parseNumber } from "./numbers.js";

export const SPEEDS = [0.1, 10];  // the real-time speeds offered (simulated seconds per wall second)
const CATCH_UP = 0.25;            // s: the most wall time one frame makes up for (a stalled tab resumes, it does not race)
const SPEED_WINDOW = 1;           // s of wall time the achieved speed is measured over

/** The clock of `simulation` (createSimulation's): frames from `frames` ({request, cancel, now}:
 * requestAnimationFrame, cancelAnimationFrame, performance.now in a browser); `changed()` after
 * each change. */
export function createClock({ simulation, frames, changed }) {
    const { sim } = simulation;
    // frame: the pending animation frame (null: paused). Since play (or the last change of speed or
    // dt): `wall`, the wall seconds counted (each frame's at most CATCH_UP) and `taken`, the steps
    // taken for them; `last`, the clock at the last frame; `samples`, [wall clock, t] over the last
    // SPEED_WINDOW, for the achieved speed.
    const clock = { frame: null, speed: 1, wall: 0, taken: 0, last: 0, samples: [], achieved: null };

    function setSpeed(speed) {
        const value = typeof speed === "string" ? parseNumber(speed, "speed") : Number(speed);
        if (!(value >= SPEEDS[0] && value <= SPEEDS[1])) {
            throw new RangeError(`speed: from ${SPEEDS[0]} to ${SPEEDS[1]} (simulated seconds per second), got ${speed}`);
        }
        clock.speed = value;
        resetClock();
        return changed();
    }

    /** Count time from now: after a change of speed or dt, or a reset, no step is owed for before. */
    function resetClock() {
        clock.wall = 0; clock.taken = 0; clock.last = frames.now();
        clock.samples = [[clock.last, sim.t]]; clock.achieved = null;
    }

    /** One frame: the steps due since play for the wall time counted, whatever the frame rate. */
    function tick() {
        clock.frame = null;
        const now = frames.now();
        clock.wall += Math.min(Math.max(now - clock.last, 0) / 1000, CATCH_UP);
        clock.last = now;
        // The small allowance keeps a step that is due from being lost to rounding of wall · speed / dt.
        const due = Math.floor(clock.wall * clock.speed / sim.dt + 1e-9) - clock.taken;
        clock.taken += due;
        clock.samples.push([now, sim.t + due * sim.dt]);
        while (clock.samples.length > 2 && now - clock.samples[1][0] >= SPEED_WINDOW * 1000) clock.samples.shift();
        const [then, before] = clock.samples[0];
        clock.achieved = now > then ? (clock.samples[clock.samples.length - 1][1] - before) / ((now - then) / 1000) : null;
        clock.frame = frames.request(tick);  // before stepping: a step that meets gimbal lock pauses
        simulation.step(due);
    }

    function play(speed) {
        if (speed !== undefined) setSpeed(speed);
        if (clock.frame !== null || sim.singular) return changed();
        resetClock();
        clock.frame = frames.request(tick);
        return changed();
    }

    function pause() {
        if (clock.frame !== null) frames.cancel(clock.frame);
        clock.frame = null;
        return changed();
    }

    const playing = () => clock.frame !== null;
    const togglePlay = () => (playing() ? pause() : play());

    return { clock, setSpeed, resetClock, play, pause, playing, togglePlay, speed: () => clock.speed };
}
