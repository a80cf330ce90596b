/*
 * The dynamics explorer of notes 1.6: rotor speeds (or inputs) in, one RK4 step of the generated
 * model at a time, the vehicle drawn in 3D beside a ghost of the model linearized about hover; or,
 * closed loop, an LQR hover controller flying the vehicle to a setpoint, in real time.
 * Everything the buttons do goes through `window.explorer`, which scripts and tests use too.
 *
 * An ordinary script, the same for every model: the explorer target copies it as it is from
 * templates/explorer/static/explorer.js into generated/explorer/ (edit it there, then run
 * `make generate`). It reads the models from the scripts the page loads before it: each model's
 * own script (<model>.js: it adds itself to the global quadgenModels with its names, units,
 * functions, airframe and its singularity and parameter rules), explorer-config.js (generated:
 * which models lie beside the page, the parameter presets and the airframe each belongs to, the
 * LQR's default tolerances) and lqr.js (the LQR design: zero-order hold, Bryson weights, Riccati).
 * One airframe's model is flown at a time; the airframe selector switches between them.
 *
 * Nothing read from a link or typed into a field is ever put into the page as HTML: the page is
 * built with createElement and textContent alone.
 */
(function () {
    "use strict";

    const config = window.explorerConfig;
    const MODELS = window.quadgenModels || {};
    const LQR = window.explorerLqr;
    // The shipped parameter presets (src/quadgen/presets/): p in the models' order, the rotor-speed
    // range, the airframe each belongs to ("" for any).
    const PRESETS = config.presets;
    const DEFAULT_AIRFRAME = "plus";  // the notes' layout, when the page has its model
    // States kept for the plots, the trails and the export; when full, the oldest HISTORY_DROP go at
    // once (one splice now and then instead of a shift every step).
    const HISTORY = 20000, HISTORY_DROP = 1000;
    const SPEEDS = [0.1, 10];       // the real-time speeds offered (simulated seconds per wall second)
    const CATCH_UP = 0.25;          // s: the most wall time one frame makes up for (a stalled tab resumes, it does not race)
    const SPEED_WINDOW = 1;         // s of wall time the achieved speed is measured over
    const MOST_STEPS = 1e5;         // steps a link may ask for (flown on opening: a few seconds at most)
    // Within these of the setpoint (m, m/s, rad, rad/s) the closed loop counts as settled.
    const SETTLED = { position: 0.01, velocity: 0.01, angle: Math.PI / 180, rate: Math.PI / 180 };
    const COLORS = ["#d62728", "#2ca02c", "#1f77b4"];
    const ROTOR_COLORS = ["#d62728", "#2ca02c", "#1f77b4", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"];
    // Rotors by spin seen from above (+1 clockwise, −1 anticlockwise): the disc, and the curved arrow on it.
    const SPIN_COLORS = { 1: "#e69138", [-1]: "#3d85c6" };
    const SPIN_ARROW_COLORS = { 1: "#8a4d0f", [-1]: "#1c4f80" };
    const GROUPS = [["position q", [0, 1, 2], "m"], ["velocity v", [3, 4, 5], "m/s"],
                    ["Euler angles θ", [6, 7, 8], "rad"], ["body rates w", [9, 10, 11], "rad/s"]];
    // Each state's name as the tables, the fields and the plots' legends all show it.
    const LABELS = {
        q1: "q1", q2: "q2", q3: "q3", v1: "v1", v2: "v2", v3: "v3", theta1: "θ1 yaw", theta2: "θ2 pitch",
        theta3: "θ3 roll", w1: "w1", w2: "w2", w3: "w3",
    };

    const missing = config.models.filter((name) => !(name in MODELS));
    if (missing.length > 0 || config.models.length === 0) {
        throw new Error(`explorer: explorer-config.js names the models ${JSON.stringify(config.models)}, and the page ` +
                        `loaded no script for ${missing.join(", ") || "any"} (each <model>.js adds quadgenModels[model])`);
    }

    // The airframe flown and its model: set by setAirframe, read by everything below.
    let model = null, NAMES = null, UNITS = null;

    // ---- numbers as typed or read from a link ----

    const DECIMAL = /^[+-]?(\d+\.?\d*|\.\d+)(e[+-]?\d+)?$/i;
    const quoted = (text) => JSON.stringify(text.length > 40 ? `${text.slice(0, 40)}…` : text);

    /** A number in decimal notation (no hex, no "" as 0), finite; else a RangeError saying so. */
    function parseNumber(text, what) {
        const trimmed = String(text).trim();
        const value = DECIMAL.test(trimmed) ? Number(trimmed) : NaN;
        if (!Number.isFinite(value)) throw new RangeError(`${what}: expected a finite number, got ${quoted(trimmed)}`);
        return value;
    }

    /** `count` numbers separated by commas. */
    function parseNumbers(text, count, what) {
        const parts = String(text).split(",");
        if (parts.length !== count) throw new RangeError(`${what}: expected ${count} numbers separated by commas, got ${parts.length}`);
        return parts.map((part, i) => parseNumber(part, `${what}[${i + 1}]`));
    }

    function vector(values, length, where) {
        const numbers = Array.from(values, Number);
        if (numbers.length !== length || !numbers.every(Number.isFinite)) {
            throw new TypeError(`${where}: expected ${length} finite numbers, got ${JSON.stringify(values)}`);
        }
        return numbers;
    }

    // ---- the simulation: the vehicle, its linear ghost, the command ----

    // The parameters before any airframe is chosen: the first preset's numbers, which an airframe with
    // no preset of its own starts from. Every model has the notes' 12 states.
    const FIRST_PRESET = Object.keys(PRESETS)[0];
    const sim = {
        airframe: null, preset: FIRST_PRESET, p: PRESETS[FIRST_PRESET].p.slice(), sigmaRange: PRESETS[FIRST_PRESET].sigma.slice(),
        dt: 0.01, mode: "sigma", loop: "open", sigma: [], u: [0, 0, 0, 0], squares: [], infeasible: [], saturated: [],
        x0: new Array(12).fill(0), x: new Array(12).fill(0), t: 0, steps: 0, singular: null, settledSince: null,
        xStar: null, uStar: null, A: null, B: null, dx: new Array(12).fill(0), history: null,
        setpoint: { q: [0, 0, 0], yaw: 0 }, controller: null, pushes: 0,
    };

    const dot = (row, v) => row.reduce((sum, entry, j) => sum + entry * v[j], 0);
    const matvec = (M, v) => M.map((row) => dot(row, v));

    function rotorCount() {
        return NAMES.sigma.length;
    }

    /** How σ² follows from u: W⁻¹u where W is square (4 rotors), else the pseudo-inverse's W⁺u. */
    function allocation() {
        const pseudo = rotorCount() !== NAMES.u.length;
        return { pseudo, formula: pseudo ? "W⁺u" : "W⁻¹u" };
    }

    /** Rotor i (from 0) as the page names it: its number, and the airframe's label where it has one. */
    function rotorName(i) {
        const label = model.AIRFRAME.labels[i];
        return label ? `${i + 1} (${label})` : String(i + 1);
    }

    /** The tag drawn beside rotor i: the airframe's label where it is short enough to sit there
     * ("M1"), else the rotor's number (the long labels are in the tables and the legend). */
    function rotorTag(i) {
        const label = model.AIRFRAME.labels[i];
        return label && label.length <= 3 ? label : String(i + 1);
    }

    function spinName(spin) {
        return spin > 0 ? "clockwise" : "anticlockwise";
    }

    /** The presets the airframe flies with: its own, then those for any airframe, each by name. */
    function presetsOf(airframe) {
        const names = Object.keys(PRESETS);
        return [...names.filter((name) => PRESETS[name].airframe === airframe),
                ...names.filter((name) => PRESETS[name].airframe === "")];
    }

    /** W (4 × n, rows) of u = W σ², read off the model: column j is u with rotor j alone at 1 rad/s. */
    function mixer() {
        const columns = NAMES.sigma.map((_, j) => model.inputs_from_rotor_speeds(NAMES.sigma.map((__, k) => (k === j ? 1 : 0)), sim.p));
        return NAMES.u.map((_, i) => columns.map((column) => column[i]));
    }

    /** Hover at the start's position and yaw: the point the ghost is linearized about (notes 1.5). */
    function linearize() {
        const x = new Array(NAMES.x.length).fill(0);
        x[0] = sim.x0[0]; x[1] = sim.x0[1]; x[2] = sim.x0[2]; x[6] = sim.x0[6];
        sim.xStar = x;
        sim.uStar = model.hover_input(sim.p);
        sim.A = model.A(sim.xStar, sim.uStar, sim.p);
        sim.B = model.B(sim.xStar, sim.uStar, sim.p);
    }

    function ghost() {
        return sim.xStar.map((value, i) => value + sim.dx[i]);
    }

    /** δẋ = A δx + B δu, one step of the same RK4 as the vehicle's; δu the open loop's command, or,
     * closed loop, the controller's at the ghost (unsaturated: the linear model knows no limits). */
    function ghostStep() {
        const u = sim.loop === "closed" ? controlled(ghost()).command : sim.u;
        const push = matvec(sim.B, u.map((value, i) => value - sim.uStar[i]));
        sim.dx = model.rk4((dx) => matvec(sim.A, dx).map((value, i) => value + push[i]), sim.dx, sim.dt);
    }

    // Where a history row holds each quantity: t, x (12), the ghost (12), σ (up to MOST_ROTORS), u (4)
    // and whether a rotor was saturated.
    const MOST_ROTORS = 8;
    const ROW = { t: 0, x: 1, ghost: 13, sigma: 25, u: 25 + MOST_ROTORS, saturated: 29 + MOST_ROTORS, width: 30 + MOST_ROTORS };

    /** The states kept, as rows of one Float64Array (ROW's layout), so that the plots read them fast:
     * the u of a row (the input held from its state to the next, as `quadgen simulate`'s CSV has it)
     * and its saturation are NaN until the next step fills them in. When full, the oldest
     * HISTORY_DROP rows go at once. */
    class History {
        constructor() {
            this.data = new Float64Array(HISTORY * ROW.width);
            this.length = 0;
        }

        push(t, x, g, sigma) {
            if (this.length === HISTORY) {
                this.data.copyWithin(0, HISTORY_DROP * ROW.width);
                this.length -= HISTORY_DROP;
            }
            const base = this.length * ROW.width;
            this.data.fill(NaN, base, base + ROW.width);
            this.data[base] = t;
            this.data.set(x, base + ROW.x); this.data.set(g, base + ROW.ghost); this.data.set(sigma, base + ROW.sigma);
            this.length += 1;
        }

        /** Replace the last row's state and ghost (a push: the state at this instant is the one after it). */
        replaceLast(x, g) {
            const base = (this.length - 1) * ROW.width;
            this.data.set(x, base + ROW.x); this.data.set(g, base + ROW.ghost);
        }

        /** The input held from the last row's state, and whether a rotor was saturated making it. */
        held(u, saturated) {
            const base = (this.length - 1) * ROW.width;
            this.data.set(u, base + ROW.u);
            this.data[base + ROW.saturated] = saturated ? 1 : 0;
        }

        t(n) {
            return this.data[n * ROW.width];
        }

        /** Row n's `count` numbers from `key` on (ROW's names). */
        get(n, key, count) {
            const base = n * ROW.width + ROW[key];
            return Array.from(this.data.subarray(base, base + count));
        }
    }

    function record() {
        sim.history.push(sim.t, sim.x, ghost(), sim.sigma);
    }

    function reset(x0) {
        if (x0 !== undefined) {
            const start = vector(x0, NAMES.x.length, "reset: x0");
            if (model.singular(start)) {
                throw new RangeError(`reset: x0 is at gimbal lock (cos θ2 = ${model[model.REGULARITY.name](start)[0].toPrecision(3)}); the Euler angles are singular there (notes 1.4)`);
            }
            sim.x0 = start;
        }
        sim.x = sim.x0.slice();
        linearize();
        sim.dx = sim.x0.map((value, i) => value - sim.xStar[i]);
        sim.t = 0; sim.steps = 0; sim.singular = null; sim.settledSince = null; sim.history = new History(); sim.pushes = 0;
        if (sim.loop === "closed") useControlled();
        record();
        resetClock();
        if (view) view.resetView();
        return changed();
    }

    function stepCount(n) {
        const count = Number(n);
        if (!(Number.isInteger(count) && count >= 0)) throw new RangeError(`step: n must be a whole number >= 0, got ${n}`);
        return count;
    }

    function step(n = 1) {
        const count = stepCount(n);
        for (let k = 0; k < count && !sim.singular; ++k) {
            if (sim.loop === "closed") useControlled();
            const next = model.step(sim.x, sim.u, sim.dt, sim.p);
            if (model.singular(next, sim.x)) {
                const margin = model[model.REGULARITY.name](next)[0];
                sim.singular = `gimbal lock: cos θ2 = ${margin.toPrecision(3)} after step ${sim.steps + 1}; the Euler angles are singular there (notes 1.4). Reset to go on.`;
                pause();
                break;
            }
            sim.history.held(sim.u, sim.saturated.length > 0);
            ghostStep();
            sim.x = next;
            sim.t += sim.dt; sim.steps += 1;
            noteSettled();
            record();
        }
        if (sim.loop === "closed" && !sim.singular) useControlled();  // what the rotors do now, shown
        return changed();
    }

    // ---- the command: rotor speeds or inputs (open loop) ----

    function setRotorSpeeds(sigma) {
        const speeds = vector(sigma, rotorCount(), "setRotorSpeeds");
        const negative = speeds.findIndex((s) => s < 0);
        if (negative >= 0) throw new RangeError(`setRotorSpeeds: rotor ${rotorName(negative)}'s speed must be >= 0 rad/s, got ${speeds[negative]}`);
        sim.mode = "sigma";
        sim.sigma = speeds;
        sim.u = model.inputs_from_rotor_speeds(speeds, sim.p);
        sim.squares = speeds.map((s) => s * s);
        sim.infeasible = []; sim.saturated = [];
        return changed();
    }

    /** u as commanded drives the model; where the allocation (W⁻¹u or W⁺u) needs σ² < 0, it is flagged. */
    function setInputs(u) {
        const inputs = vector(u, NAMES.u.length, "setInputs");
        sim.mode = "u";
        sim.u = inputs;
        sim.squares = model.rotor_speed_squares_from_inputs(sim.u, sim.p);
        sim.infeasible = model.infeasible(sim.squares).map((i) => i + 1);
        sim.sigma = sim.squares.map((square) => Math.sqrt(Math.max(square, 0)));
        sim.saturated = [];
        return changed();
    }

    function hoverSigma() {
        return model.rotor_speeds_from_inputs(model.hover_input(sim.p), sim.p);
    }

    function hoverCommand() {
        return sim.mode === "sigma" ? setRotorSpeeds(hoverSigma()) : setInputs(model.hover_input(sim.p));
    }

    // ---- the closed loop: LQR about the setpoint's hover, the rotors saturated at their range ----

    /** The index in x of the state whose error the controller wraps: the model's WRAPPED, yaw. */
    function yawIndex() {
        return NAMES.x.indexOf(model.WRAPPED[0]);
    }

    /** `angle` into (−π, π]: angle − 2π ⌈(angle − π) / 2π⌉, quadgen's formula. */
    function wrappedAngle(angle) {
        return angle - 2 * Math.PI * Math.ceil((angle - Math.PI) / (2 * Math.PI));
    }

    /** The hover state the controller holds: the setpoint's position and yaw, at rest and level. */
    function referenceState() {
        const x = new Array(NAMES.x.length).fill(0);
        sim.setpoint.q.forEach((value, i) => { x[i] = value; });
        x[yawIndex()] = sim.setpoint.yaw;
        return x;
    }

    /** The gains for the page's parameters and dt at the setpoint (A and B depend on its yaw): the
     * discrete LQR of quadgen.control.lqr with its default weights, designed again only when one of
     * those changed. */
    function controller() {
        const xRef = referenceState();
        const key = JSON.stringify([sim.airframe, sim.p, sim.dt, sim.setpoint.yaw]);
        if (sim.controller === null || sim.controller.key !== key) {
            const uRef = model.hover_input(sim.p);
            const A = model.A(xRef, uRef, sim.p), B = model.B(xRef, uRef, sim.p);
            const hover = model.rotor_speed_squares_from_inputs(uRef, sim.p);
            const weights = LQR.bryson(NAMES.x, config.bryson.tolerances, config.bryson.rotorThrust, mixer(), hover);
            const design = LQR.gains(A, B, sim.dt, weights);
            sim.controller = { key, uRef, K: design.K, Q: weights.Q, R: weights.R, doublings: design.doublings, residual: design.residual };
        }
        sim.controller.xRef = xRef;
        return sim.controller;
    }

    /** At x, quadgen's closed loop term for term: the command u = u_ref − K (x − x_ref) with the yaw
     * error wrapped; σ² = W⁺u (W⁻¹u for four rotors), each clipped into the rotor-speed range; the
     * input the rotors make, W σ²; and which rotors were clipped (numbered from 1). */
    function controlled(x) {
        const c = controller(), yaw = yawIndex();
        const error = x.map((value, i) => value - c.xRef[i]);
        error[yaw] = wrappedAngle(error[yaw]);
        const command = c.uRef.map((value, i) => value - dot(c.K[i], error));
        const wanted = model.rotor_speed_squares_from_inputs(command, sim.p);
        const [low, high] = sim.sigmaRange.map((s) => s * s);
        const squares = wanted.map((square) => Math.min(Math.max(square, low), high));
        const sigma = squares.map(Math.sqrt);
        return { command, u: model.inputs_from_rotor_speeds(sigma, sim.p), sigma, squares,
                 saturated: squares.flatMap((square, i) => (square !== wanted[i] ? [i + 1] : [])) };
    }

    /** The controller's input at the vehicle's state, as the command the next step holds. */
    function useControlled() {
        const made = controlled(sim.x);
        sim.u = made.u; sim.sigma = made.sigma; sim.squares = made.squares; sim.saturated = made.saturated;
        sim.infeasible = [];
    }

    /** Whether x is within SETTLED of the setpoint: where, how fast, which way up, how fast it turns. */
    function settled(x) {
        const r = referenceState(), yaw = yawIndex();
        const apart = (indices) => Math.hypot(...indices.map((i) => (i === yaw ? wrappedAngle(x[i] - r[i]) : x[i] - r[i])));
        return apart([0, 1, 2]) <= SETTLED.position && apart([3, 4, 5]) <= SETTLED.velocity &&
            Math.max(...[6, 7, 8].map((i) => Math.abs(i === yaw ? wrappedAngle(x[i] - r[i]) : x[i] - r[i]))) <= SETTLED.angle &&
            apart([9, 10, 11]) <= SETTLED.rate;
    }

    /** Since when the vehicle has stayed settled (closed loop), or null. */
    function noteSettled() {
        if (sim.loop !== "closed" || !settled(sim.x)) sim.settledSince = null;
        else if (sim.settledSince === null) sim.settledSince = sim.t;
    }

    /** Fly open loop (the command as typed) or closed loop (the LQR to the setpoint). */
    function setLoop(loop) {
        if (loop !== "open" && loop !== "closed") throw new RangeError(`mode: "open" or "closed", got ${JSON.stringify(loop)}`);
        if (loop === sim.loop) return changed();
        if (loop === "closed") {
            controller();  // throws, leaving the page open loop, where no gains exist (g = 0)
            sim.loop = "closed";
            useControlled();
        } else {
            sim.loop = "open";
            // The open loop goes on from what the rotors did last, in the command's terms.
            if (sim.mode === "sigma") setRotorSpeeds(sim.sigma); else setInputs(sim.u);
        }
        sim.settledSince = null;
        noteSettled();
        return changed();
    }

    /** Where the closed loop flies to: {q: [q1, q2, q3], yaw} (either may be left out). */
    function setSetpoint(setpoint) {
        if (setpoint === null || typeof setpoint !== "object") throw new TypeError("setSetpoint: expected {q: [q1, q2, q3], yaw}");
        const q = setpoint.q === undefined ? sim.setpoint.q : vector(setpoint.q, 3, "setSetpoint: q");
        const yaw = setpoint.yaw === undefined ? sim.setpoint.yaw : Number(setpoint.yaw);
        if (!Number.isFinite(yaw)) throw new RangeError(`setSetpoint: yaw must be a finite number (rad), got ${setpoint.yaw}`);
        const before = sim.setpoint;
        sim.setpoint = { q, yaw };
        if (sim.loop === "closed") {
            try { useControlled(); } catch (error) { sim.setpoint = before; throw error; }
        }
        sim.settledSince = null;
        noteSettled();
        return changed();
    }

    /** A push in the body rates (rad/s), to the vehicle and its ghost alike: by default one of the
     * rate tolerance the LQR weighs, about an axis turned by the golden angle from the last push's. */
    function disturb(push) {
        let dw = push;
        if (dw === undefined) {
            const size = config.bryson.tolerances.find(([, kind]) => kind === "angular rate")[2];
            const angle = sim.pushes * Math.PI * (3 - Math.sqrt(5));
            dw = [size * Math.cos(angle), size * Math.sin(angle), 0];
        }
        dw = vector(dw, 3, "disturb");
        if (sim.singular) return changed();
        [9, 10, 11].forEach((i, k) => { sim.x[i] += dw[k]; sim.dx[i] += dw[k]; });
        sim.pushes += 1;
        // The push happens at this instant: the history's state now is the one after it.
        sim.history.replaceLast(sim.x, ghost());
        if (sim.loop === "closed") useControlled();
        sim.settledSince = null;
        return changed();
    }

    // ---- the parameters ----

    /** p, its name and its rotor-speed range from a preset's name, 8 numbers in the notes' order, or
     * an object of them by name (the rest kept); numbers are "custom" and keep the range. */
    function readParams(p) {
        if (typeof p === "string") {
            if (!(p in PRESETS)) throw new RangeError(`setParams: no preset ${JSON.stringify(p)}; presets: ${Object.keys(PRESETS).join(", ")}`);
            return { values: PRESETS[p].p.slice(), name: p, range: PRESETS[p].sigma.slice() };
        }
        if (p === null || typeof p !== "object") throw new TypeError(`setParams: expected a preset's name, 8 numbers or {m: …}, got ${p}`);
        const values = Array.isArray(p) || ArrayBuffer.isView(p) ? vector(p, NAMES.p.length, "setParams")
            : NAMES.p.map((key) => (key in p ? Number(p[key]) : sim.p[NAMES.p.indexOf(key)]));
        return { values, name: "custom", range: sim.sigmaRange.slice() };
    }

    /** The parameters and range in use, as Params checks them (the model's rules for p; 0 ≤ σ_min <
     * σ_max); closed loop, the gains must exist for them too. Refused, everything stays as it was. */
    function useParams(p) {
        const { values, name, range } = readParams(p);
        const problem = model.invalidParameter(values);
        if (problem) throw new RangeError(`setParams: ${problem}`);
        if (range[1] === null) range[1] = Infinity;
        checkRange(range, "setParams");
        const before = { p: sim.p, preset: sim.preset, sigmaRange: sim.sigmaRange };
        sim.p = values; sim.preset = name; sim.sigmaRange = range;
        try {
            if (sim.loop === "closed") controller();
        } catch (error) {
            Object.assign(sim, before);
            throw new RangeError(`setParams: closed loop, ${error.message}`);
        }
        linearize();
    }

    function checkRange([low, high], where) {
        if (!(low >= 0 && low < high)) throw new RangeError(`${where}: need 0 ≤ sigma_min < sigma_max, got [${low}, ${high}]`);
    }

    /** A preset belongs to its airframe, as quadgen.Params does: another airframe's preset switches
     * the page to that airframe (and resets it); numbers fly on any airframe. */
    function setParams(p) {
        const owner = typeof p === "string" && p in PRESETS ? PRESETS[p].airframe : "";
        if (owner !== "" && owner !== sim.airframe) {
            if (!config.models.includes(owner)) {
                throw new RangeError(`setParams: preset ${JSON.stringify(p)} belongs to the airframe ${JSON.stringify(owner)}, which this page has no model of (models: ${config.models.join(", ")})`);
            }
            return setAirframe(owner, p);
        }
        useParams(p);
        return refreshCommand();
    }

    /** The rotor-speed range [σ_min, σ_max] (rad/s) the closed loop saturates at: the parameters become custom. */
    function setRotorLimits(limits) {
        const range = vector(limits, 2, "setRotorLimits");
        checkRange(range, "setRotorLimits");
        const before = { preset: sim.preset, sigmaRange: sim.sigmaRange };
        sim.sigmaRange = range; sim.preset = "custom";
        if (sim.loop === "closed") {
            try { useControlled(); } catch (error) { Object.assign(sim, before); throw error; }
        }
        return changed();
    }

    /** The command again for the parameters now (u from σ, or σ from u), or the controller's. */
    function refreshCommand() {
        if (sim.loop === "closed") { useControlled(); return changed(); }
        return sim.mode === "sigma" ? setRotorSpeeds(sim.sigma) : setInputs(sim.u);
    }

    /** Fly another airframe's model: with the preset named, else the airframe's first, else (it has
     * none) the parameters as they are, as custom; the command the hover one, the vehicle reset to
     * its start. */
    function setAirframe(name, preset) {
        if (!config.models.includes(name)) {
            throw new RangeError(`setAirframe: no airframe ${JSON.stringify(name)}; airframes: ${config.models.join(", ")}`);
        }
        if (preset !== undefined && !presetsOf(name).includes(preset)) {
            throw new RangeError(`setAirframe: preset ${JSON.stringify(preset)} is not one of the ${name} airframe's (${presetsOf(name).join(", ") || "none"})`);
        }
        if (clock.frame !== null) pause();
        if (MODELS[name].NAMES.sigma.length > MOST_ROTORS) throw new RangeError(`setAirframe: the page draws up to ${MOST_ROTORS} rotors`);
        model = MODELS[name]; NAMES = model.NAMES; UNITS = model.UNITS;
        sim.airframe = name; sim.controller = null;
        const chosen = preset !== undefined ? preset : presetsOf(name)[0];
        const loop = sim.loop;
        sim.loop = "open";  // the hover command first; the loop closed again below, with this airframe's gains
        useParams(chosen !== undefined ? chosen : sim.p.slice());
        hoverCommand();
        if (loop === "closed") sim.loop = "closed";
        return reset();
    }

    function setDt(dt) {
        const value = typeof dt === "string" ? parseNumber(dt, "dt") : Number(dt);
        if (!(Number.isFinite(value) && value > 0)) throw new RangeError(`dt: must be a finite number > 0, got ${dt}`);
        const before = sim.dt;
        sim.dt = value;
        if (sim.loop === "closed") {
            try { useControlled(); } catch (error) { sim.dt = before; throw error; }
        }
        resetClock();
        return changed();
    }

    function state() {
        return {
            t: sim.t, steps: sim.steps, x: sim.x.slice(), ghost: ghost(), xdot: model.f(sim.x, sim.u, sim.p), u: sim.u.slice(),
            sigma: sim.sigma.slice(), sigmaSquared: sim.squares.slice(), infeasible: sim.infeasible.slice(), mode: sim.mode,
            loop: sim.loop, setpoint: { q: sim.setpoint.q.slice(), yaw: sim.setpoint.yaw }, saturated: sim.saturated.slice(),
            settledSince: sim.settledSince, rotorLimits: sim.sigmaRange.slice(), x0: sim.x0.slice(),
            dt: sim.dt, airframe: sim.airframe, params: sim.p.slice(), preset: sim.preset, singular: sim.singular,
            playing: clock.frame !== null, speed: clock.speed, achievedSpeed: clock.achieved,
            linearization: { x: sim.xStar.slice(), u: sim.uStar.slice() }, view: view ? view.kind : null,
            camera: view ? view.camera() : null,
        };
    }

    /** The closed loop's design: K (4 × 12), x_ref, u_ref, Q, R, and how the Riccati recursion went. */
    function gains() {
        const c = controller();
        return { K: c.K.map((row) => row.slice()), xRef: c.xRef.slice(), uRef: c.uRef.slice(), Q: c.Q, R: c.R,
                 dt: sim.dt, doublings: c.doublings, residual: c.residual };
    }

    // ---- real time: simulated time follows the wall clock at a chosen speed ----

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
        clock.wall = 0; clock.taken = 0; clock.last = performance.now();
        clock.samples = [[clock.last, sim.t]]; clock.achieved = null;
    }

    /** One frame: the steps due since play for the wall time counted, whatever the frame rate. */
    function tick() {
        clock.frame = null;
        const now = performance.now();
        clock.wall += Math.min(Math.max(now - clock.last, 0) / 1000, CATCH_UP);
        clock.last = now;
        // The small allowance keeps a step that is due from being lost to rounding of wall · speed / dt.
        const due = Math.floor(clock.wall * clock.speed / sim.dt + 1e-9) - clock.taken;
        clock.taken += due;
        clock.samples.push([now, sim.t + due * sim.dt]);
        while (clock.samples.length > 2 && now - clock.samples[1][0] >= SPEED_WINDOW * 1000) clock.samples.shift();
        const [then, before] = clock.samples[0];
        clock.achieved = now > then ? (clock.samples[clock.samples.length - 1][1] - before) / ((now - then) / 1000) : null;
        clock.frame = requestAnimationFrame(tick);  // before stepping: a step that meets gimbal lock pauses
        step(due);
    }

    function play(speed) {
        if (speed !== undefined) setSpeed(speed);
        if (clock.frame !== null || sim.singular) return changed();
        resetClock();
        clock.frame = requestAnimationFrame(tick);
        return changed();
    }

    function pause() {
        if (clock.frame !== null) cancelAnimationFrame(clock.frame);
        clock.frame = null;
        return changed();
    }

    // ---- save and share: CSV, JSON, a link ----

    const INPUT_NAMES = ["u1", "u2", "u3", "u4"];

    /** A number as the CSV writes it: the shortest text that reads back exactly (Python's repr reads it). */
    const csvNumber = (value) => (Number.isNaN(value) ? "nan" : String(value));

    /** The run kept (the last HISTORY states) as `quadgen simulate` writes it: t, the 12 states, and
     * the input held from that row's time to the next (NaN on the last row). */
    function exportCSV() {
        const rows = [["t", ...NAMES.x, ...INPUT_NAMES].join(",")];
        const run = sim.history;
        for (let n = 0; n < run.length; ++n) rows.push([run.t(n), ...run.get(n, "x", 12), ...run.get(n, "u", 4)].map(csvNumber).join(","));
        return rows.join("\n") + "\n";
    }

    /** The run and the settings that made it, as JSON (NaN as null). */
    function exportJSON() {
        const run = sim.history, rows = (read, name) => ({ [name]: Array.from({ length: run.length }, (_, n) => read(n)) });
        return JSON.stringify({
            settings: linkSettings(), airframe: sim.airframe, params: Object.fromEntries(NAMES.p.map((name, i) => [name, sim.p[i]])),
            rotorLimits: sim.sigmaRange, dt: sim.dt, loop: sim.loop, states: NAMES.x, inputs: INPUT_NAMES,
            gains: sim.loop === "closed" ? controller().K : null,
            ...rows((n) => run.t(n), "t"), ...rows((n) => run.get(n, "x", 12), "x"), ...rows((n) => run.get(n, "ghost", 12), "ghost"),
            ...rows((n) => run.get(n, "u", 4), "u"), ...rows((n) => run.get(n, "sigma", rotorCount()), "sigma"),
            ...rows((n) => { const flag = run.get(n, "saturated", 1)[0]; return Number.isNaN(flag) ? null : flag === 1; }, "saturated"),
        });
    }

    /** The page's settings as a link's query: enough to fly the same run again (pushes aside). */
    function linkSettings() {
        const settings = { airframe: sim.airframe };
        if (sim.preset !== "custom") settings.preset = sim.preset;
        else { settings.p = sim.p.join(","); settings.limits = sim.sigmaRange.join(","); }
        settings.dt = String(sim.dt);
        settings.loop = sim.loop;
        settings.command = sim.mode;
        if (sim.loop === "open") settings[sim.mode] = (sim.mode === "sigma" ? sim.sigma : sim.u).join(",");
        settings.setpoint = [...sim.setpoint.q, sim.setpoint.yaw].join(",");
        if (sim.x0.some((value) => value !== 0)) settings.x0 = sim.x0.join(",");
        settings.speed = String(clock.speed);
        if (view) settings.camera = view.camera();
        if (sim.steps > 0) settings.steps = String(sim.steps);
        return settings;
    }

    function link() {
        const url = new URL(window.location.href);
        const view2d = url.searchParams.get("view");
        url.search = "";
        for (const [key, value] of Object.entries(linkSettings())) url.searchParams.set(key, value);
        if (view2d === "2d") url.searchParams.set("view", "2d");
        return url.href;
    }

    // What each key of a link does with its text, in the order they are applied: every value goes
    // through the setter typed input goes through, so that a link can at most be refused.
    const LINK_READERS = [
        ["airframe", (text) => setAirframe(text)],
        ["preset", (text) => {
            if (!presetsOf(sim.airframe).includes(text)) throw new RangeError(`no preset ${quoted(text)} of the ${sim.airframe} airframe (${presetsOf(sim.airframe).join(", ")})`);
            useParams(text);
            refreshCommand();
        }],
        ["p", (text) => { useParams(parseNumbers(text, NAMES.p.length, "p")); refreshCommand(); }],
        ["limits", (text) => setRotorLimits(parseNumbers(text, 2, "limits"))],
        ["dt", (text) => setDt(text)],
        ["command", (text) => {
            if (text === "sigma") setRotorSpeeds(hoverSigma());
            else if (text === "u") setInputs(model.hover_input(sim.p));
            else throw new RangeError(`"sigma" or "u", got ${quoted(text)}`);
        }],
        ["sigma", (text) => setRotorSpeeds(parseNumbers(text, rotorCount(), "sigma"))],
        ["u", (text) => setInputs(parseNumbers(text, NAMES.u.length, "u"))],
        ["setpoint", (text) => { const [q1, q2, q3, yaw] = parseNumbers(text, 4, "setpoint"); setSetpoint({ q: [q1, q2, q3], yaw }); }],
        ["loop", (text) => setLoop(text)],
        ["x0", (text) => reset(parseNumbers(text, NAMES.x.length, "x0"))],
        ["speed", (text) => setSpeed(text)],
        ["camera", (text) => view.setCamera(text)],
        ["view", (text) => { if (text !== "2d") throw new RangeError(`only "2d", got ${quoted(text)}`); }],
        ["steps", (text) => {
            const steps = parseNumber(text, "steps");
            if (!(Number.isInteger(steps) && steps >= 0 && steps <= MOST_STEPS)) throw new RangeError(`a whole number of steps from 0 to ${MOST_STEPS}, got ${quoted(text)}`);
            reset();
            step(steps);
        }],
    ];

    /** Apply the settings of the page's link; what is refused is listed (as text) and left as it was. */
    function readLink() {
        const query = new URLSearchParams(window.location.search), refused = [];
        const known = new Set(LINK_READERS.map(([key]) => key));
        for (const key of new Set(query.keys())) {
            if (!known.has(key)) refused.push(`${quoted(key)}: not a setting of this page`);
        }
        for (const [key, read] of LINK_READERS) {
            const text = query.get(key);
            if (text === null) continue;
            try {
                if (text.length > 2000) throw new RangeError("longer than any setting");
                read(text);
            } catch (error) {
                refused.push(`${key}: ${error.message}`);
            }
        }
        return refused;
    }

    // ---- the page ----

    const $ = (id) => document.getElementById(id);
    const number = (value) => (value === 0 ? "0" : Number.isFinite(value) ? value.toPrecision(6) : String(value));

    /** An element with its text (never HTML) and attributes. */
    function element(tag, text, attributes = {}) {
        const made = document.createElement(tag);
        if (text !== undefined && text !== null) made.textContent = text;
        for (const [name, value] of Object.entries(attributes)) made.setAttribute(name, value);
        return made;
    }

    /** A table row of cells, each [text, attributes]. */
    function tableRow(body, cells) {
        const row = body.insertRow();
        for (const [text, attributes] of cells) row.appendChild(element("td", text, attributes));
        return row;
    }

    /** "1", "1 and 3", "1, 3 and 5". */
    function listed(words) {
        return words.length < 2 ? words.join("") : `${words.slice(0, -1).join(", ")} and ${words[words.length - 1]}`;
    }

    /** The range of each u_i that rotor speeds within the slider range make (u = W σ²). */
    function inputRanges() {
        const [low, high] = sliderRange().map((s) => s * s);
        return mixer().map((row) => row.reduce(([least, most], w) => [least + w * (w > 0 ? low : high), most + w * (w > 0 ? high : low)], [0, 0]));
    }

    // The sliders span the hover speed ± this fraction (within the rotor-speed range), so that one of
    // their 2000 steps is a nudge (0.3 rad/s on a Crazyflie, not 1.3): any other value is typed.
    const SLIDER_REACH = 0.2;

    /** The σ sliders' range: hover ± SLIDER_REACH within the rotor-speed range (the whole range where
     * the hover speed lies outside it). */
    function sliderRange() {
        const [low, high] = sim.sigmaRange, hover = hoverSigma()[0];
        const near = [Math.max(low, (1 - SLIDER_REACH) * hover), Math.min(high, (1 + SLIDER_REACH) * hover)];
        return near[1] > near[0] ? near : [low, Number.isFinite(high) ? high : 3 * hover];
    }

    // ---- number fields that never lie ----

    // Every number field by its id: how a typed value is applied (a setter that throws, with a
    // message, for a value it refuses), the value in use, and, when refused, what was said.
    const fields = new Map();

    /** A number field: a typed value goes through `apply`; refused, the field turns red with the
     * message beside it (aria-invalid, aria-describedby) and the model keeps, and the message shows,
     * the value in use (`current()`); emptied, nothing changes and the field shows that value again. */
    function numberField(input, name, apply, current) {
        const message = element("span", null, { class: "message", id: `${input.id}-message`, role: "alert" });
        input.after(message);
        input.setAttribute("aria-describedby", message.id);
        input.setAttribute("inputmode", "decimal");
        const field = { input, message, current, refused: false };
        fields.set(input.id, field);
        input.addEventListener("change", () => {
            const text = input.value.trim();
            if (text === "") { markField(field, null); input.value = String(current()); return; }
            try {
                apply(parseNumber(text, name));
                markField(field, null);
            } catch (error) {
                markField(field, `${error.message}; still ${number(current())}`);
                input.value = text;  // what was typed stays, red (a refused apply may have redrawn the fields)
            }
            changed();
        });
        return field;
    }

    function markField(field, problem) {
        field.refused = problem !== null;
        field.input.classList.toggle("invalid", field.refused);
        field.input.setAttribute("aria-invalid", String(field.refused));
        field.message.textContent = problem || "";
    }

    /** Each field shows the value in use, but for the one being typed in and a refused one (whose
     * text stays, red, beside the message saying what is in use). */
    function showFields() {
        for (const [id, field] of fields) {
            if (!field.input.isConnected) { fields.delete(id); continue; }
            if (!field.refused && document.activeElement !== field.input) field.input.value = String(field.current());
        }
    }

    /** A labelled number field in `container`: "name (unit)". */
    function labelledField(container, id, name, unit, apply, current) {
        const label = element("label", null, { class: "field" });
        label.append(element("span", name), element("small", unit));
        const input = element("input", null, { id, type: "text", autocomplete: "off", spellcheck: "false" });
        label.appendChild(input);
        container.appendChild(label);
        return numberField(input, name, apply, current);
    }

    // ---- building the controls ----

    function buildControls() {
        for (const name of config.models) {
            $("airframe").appendChild(element("option", `${name}: ${MODELS[name].AIRFRAME.description}`, { value: name }));
        }
        $("airframe").addEventListener("change", (event) => setAirframe(event.target.value));
        for (const radio of document.querySelectorAll("input[name=mode]")) {
            radio.addEventListener("change", () => (radio.value === "sigma" ? setRotorSpeeds(sim.sigma) : setInputs(sim.u)));
        }
        for (const radio of document.querySelectorAll("input[name=loop]")) {
            radio.addEventListener("change", () => { try { setLoop(radio.value); } catch (error) { $("loop-status").textContent = error.message; changed(); } });
        }
        $("preset").addEventListener("change", (event) => {
            if (event.target.value === "custom") { sim.preset = "custom"; return changed(); }
            setParams(event.target.value);
            setRotorSpeeds(hoverSigma());
            reset();
        });
        $("hover").addEventListener("click", () => hoverCommand());
        numberField($("dt"), "dt", (value) => setDt(value), () => sim.dt);
        numberField($("speed"), "speed", (value) => setSpeed(value), () => clock.speed);
        // The speed slider runs on a log scale: 0 is 0.1×, 1 is 10×.
        const [slowest, fastest] = SPEEDS, ratio = Math.log(fastest / slowest);
        $("speed-slider").addEventListener("input", (event) => setSpeed(Number((slowest * Math.exp(ratio * Number(event.target.value))).toPrecision(2))));
        $("step").addEventListener("click", () => step(1));
        $("play").addEventListener("click", () => togglePlay());
        $("reset").addEventListener("click", () => { pause(); reset(); });
        $("disturb").addEventListener("click", () => disturb());
        $("reset-view").addEventListener("click", () => { view.resetView(); changed(); });
        for (const radio of document.querySelectorAll("input[name=camera]")) {
            radio.addEventListener("change", () => { view.setCamera(radio.value); changed(); });
        }
        $("export-csv").addEventListener("click", () => download(`explorer-${sim.airframe}.csv`, "text/csv", exportCSV()));
        $("export-json").addEventListener("click", () => download(`explorer-${sim.airframe}.json`, "application/json", exportJSON()));
        $("make-link").addEventListener("click", () => shareLink());

        ["q1", "q2", "q3"].forEach((name, i) => labelledField($("setpoint-fields"), `setpoint-${name}`, name, "m",
            (value) => setSetpoint({ q: sim.setpoint.q.map((q, k) => (k === i ? value : q)) }), () => sim.setpoint.q[i]));
        labelledField($("setpoint-fields"), "setpoint-yaw", LABELS.theta1, "rad", (value) => setSetpoint({ yaw: value }), () => sim.setpoint.yaw);

        NAMES.p.forEach((name, i) => labelledField($("param-fields"), `param-${name}`, name, UNITS.p[i],
            (value) => setParams({ [name]: value }), () => sim.p[i]));
        labelledField($("param-fields"), "sigma-min", "σ_min", "rad/s", (value) => setRotorLimits([value, sim.sigmaRange[1]]), () => sim.sigmaRange[0]);
        labelledField($("param-fields"), "sigma-max", "σ_max", "rad/s", (value) => setRotorLimits([sim.sigmaRange[0], value]), () => sim.sigmaRange[1]);
        NAMES.x.forEach((name, i) => labelledField($("start-fields"), `start-${name}`, LABELS[name] || name, UNITS.x[i],
            (value) => { pause(); reset(sim.x0.map((x, k) => (k === i ? value : x))); }, () => sim.x0[i]));

        const states = $("states").tBodies[0];
        NAMES.x.forEach((name, i) => {
            tableRow(states, [[LABELS[name] || name, {}], ["", { id: `x-${name}` }], ["", { class: "ghost", id: `ghost-${name}` }], [UNITS.x[i], {}]]);
        });
        const inputs = $("inputs").tBodies[0];
        NAMES.u.forEach((name, i) => tableRow(inputs, [[name, {}], ["", { id: `u-${name}` }], [UNITS.u[i], {}]]));
        document.addEventListener("keydown", shortcut);
    }

    function togglePlay() {
        return clock.frame === null ? play() : pause();
    }

    /** Space play/pause, S one step, R reset: not while typing in a field, and a focused button
     * takes Space itself. */
    function shortcut(event) {
        if (event.ctrlKey || event.metaKey || event.altKey) return;
        const target = event.target instanceof Element ? event.target : document.body;
        if (target.closest("input, select, textarea")) return;
        if (event.key === " " && target.closest("button")) return;
        const action = { " ": togglePlay, s: () => step(1), r: () => { pause(); reset(); } }[event.key.toLowerCase()];
        if (action) { event.preventDefault(); action(); }
    }

    function download(name, type, text) {
        const url = URL.createObjectURL(new Blob([text], { type }));
        const anchor = element("a", null, { href: url, download: name });
        document.body.appendChild(anchor);
        anchor.click();
        anchor.remove();
        setTimeout(() => URL.revokeObjectURL(url), 1000);
    }

    /** The link to this run, shown to copy (and put in the address bar and the clipboard where the browser lets it). */
    function shareLink() {
        const href = link();
        $("link").value = href;
        try { window.history.replaceState(null, "", href); } catch (error) { /* file:// may refuse; the field has it */ }
        if (navigator.clipboard) navigator.clipboard.writeText(href).catch(() => {});
        return href;
    }

    // What the rebuilt parts of the page were last built for: the command rows (airframe and mode)
    // and the airframe's own parts (the rotor table, the preset menu, the legend).
    let commandsBuiltFor = null, airframeBuiltFor = null;

    /** One row per commanded number: a rotor's speed (σ mode) or an input (u mode). */
    function buildCommandRows() {
        const commands = $("commands");
        commands.replaceChildren();
        const sigmaMode = sim.mode === "sigma";
        const count = sigmaMode ? rotorCount() : NAMES.u.length;
        for (let i = 0; i < count; ++i) {
            const row = element("div", null, { class: "command" });
            const label = element("label", sigmaMode ? `σ${i + 1} (rad/s)` : `${NAMES.u[i]} (${UNITS.u[i]})`, { for: `command-${i + 1}`, id: `label-${i + 1}` });
            if (sigmaMode) label.appendChild(element("small", [model.AIRFRAME.labels[i], spinName(model.AIRFRAME.spins[i])].filter(Boolean).join(", ")));
            const slider = element("input", null, { type: "range", id: `slider-${i + 1}`, "aria-label": `slider ${i + 1}` });
            const field = element("input", null, { type: "text", id: `command-${i + 1}`, autocomplete: "off" });
            row.append(label, slider, field);
            commands.appendChild(row);
            const command = () => (sigmaMode ? sim.sigma : sim.u);
            const commit = (value) => {
                const next = command().slice();
                next[i] = value;
                return sigmaMode ? setRotorSpeeds(next) : setInputs(next);
            };
            slider.addEventListener("input", (event) => commit(Number(event.target.value)));
            numberField(field, sigmaMode ? `σ${i + 1}` : NAMES.u[i], commit, () => command()[i]);
        }
        commandsBuiltFor = `${sim.airframe} ${sim.mode}`;
    }

    function buildAirframeParts() {
        const menu = $("preset");
        menu.replaceChildren();
        for (const name of [...presetsOf(sim.airframe), "custom"]) menu.appendChild(element("option", name, { value: name }));
        const rotors = $("rotors").tBodies[0];
        rotors.replaceChildren();
        NAMES.sigma.forEach((name, i) => {
            tableRow(rotors, [[rotorName(i), { id: `rotor-${i + 1}` }], [spinName(model.AIRFRAME.spins[i]), { id: `spin-${i + 1}` }],
                              ["", { id: `sigma-${name}` }], ["", { id: `square-${i + 1}` }]]);
        });
        $("airframe-text").textContent = `${model.AIRFRAME.source}. A preset belongs to one airframe, and the menu ` +
            "offers this one's; choosing another airframe resets the vehicle at hover with its first preset (with the " +
            "parameters as they are, as custom, where it has none), and a preset of another airframe set from a script switches to it.";
        $("legend").textContent = legendText();
        airframeBuiltFor = sim.airframe;
        plotsBuiltFor = null;
    }

    /** The view's legend, from the model's airframe: so that what it says of rotors and spins is true of each. */
    function legendText() {
        const frame = model.AIRFRAME, tags = NAMES.sigma.map((_, i) => rotorTag(i));
        const spinning = (spin) => listed(tags.filter((_, i) => frame.spins[i] === spin));
        return `Body axes x red, y green, z blue (down). The ${frame.name} airframe, ${frame.description}. ` +
            `Rotors ${spinning(1)} spin clockwise seen from above (orange discs), ${spinning(-1)} anticlockwise (blue); ` +
            "the curved arrow on each disc turns the way it spins. Arrows: each rotor's thrust k_f σ², to scale (one arm " +
            `length l is the hover thrust mg/${rotorCount()}). Ghost: linearized model.`;
    }

    function feasibilityText() {
        if (sim.loop === "closed") {
            if (sim.saturated.length === 0) return "";
            const [low, high] = sim.sigmaRange;
            const at = sim.saturated.map((r) => `${rotorName(r - 1)} at ${sim.sigma[r - 1] <= low ? `σ_min = ${low}` : `σ_max = ${high}`} rad/s`);
            return `saturated: rotor${at.length > 1 ? "s" : ""} ${listed(at)}; the rotors make less than the controller asks.`;
        }
        const { pseudo, formula } = allocation();
        const [low, high] = sim.sigmaRange;
        const outside = outsideRange().map((i) => `${rotorName(i)} at ${number(sim.sigma[i])} rad/s`);
        const range = outside.length === 0 ? "" : ` Outside the rotor-speed range [${low}, ${high}] rad/s: rotor${outside.length > 1 ? "s" : ""} ` +
            `${listed(outside)} (flown as commanded: the open loop does not saturate).`;
        if (sim.infeasible.length === 0) return (sim.mode === "sigma" ? "" : `feasible: every σ² = (${formula}) ≥ 0.`) + range;
        const needs = sim.infeasible.map((r) => `rotor ${rotorName(r - 1)} would need σ² = ${number(sim.squares[r - 1])} (rad/s)² < 0`);
        const meaning = pseudo
            ? `σ² = ${formula} is the pseudo-inverse's allocation (the least-squares σ² that makes u; with ${rotorCount()} rotors others make it too, perhaps with every σ² ≥ 0)`
            : "No real rotor speeds make this u";
        return `infeasible in ${formula}: ${needs.join("; ")}. ${meaning}; the model is driven by u as commanded.` + range;
    }

    /** The rotors (from 0) whose speed is outside the rotor-speed range: the open loop flies them so. */
    function outsideRange() {
        const [low, high] = sim.sigmaRange;
        return sim.sigma.flatMap((s, i) => (s > high || s < low ? [i] : []));
    }

    function loopText() {
        if (sim.loop !== "closed") return "Open loop: the command above is held, step after step.";
        const c = controller();
        const settledText = sim.settledSince === null ? "not settled" :
            `settled since t = ${sim.settledSince.toFixed(3)} s (within 1 cm, 1 cm/s, 1°, 1°/s of the setpoint)`;
        return `Closed loop: LQR about hover at the setpoint, K from the Riccati recursion at dt = ${sim.dt} s ` +
            `(${c.doublings} doublings, residual ${c.residual.toPrecision(2)}), Bryson's weights; ${settledText}.`;
    }

    function showControls() {
        if (airframeBuiltFor !== sim.airframe) buildAirframeParts();
        if (commandsBuiltFor !== `${sim.airframe} ${sim.mode}`) buildCommandRows();
        const sigmaMode = sim.mode === "sigma", closed = sim.loop === "closed";
        document.querySelector(`input[name=mode][value=${sim.mode}]`).checked = true;
        document.querySelector(`input[name=loop][value=${sim.loop}]`).checked = true;
        if (view) document.querySelector(`input[name=camera][value=${view.camera()}]`).checked = true;
        const ranges = sigmaMode ? null : inputRanges();
        const command = sigmaMode ? sim.sigma : sim.u;
        command.forEach((value, i) => {
            const slider = $(`slider-${i + 1}`);
            const [low, high] = sigmaMode ? sliderRange() : ranges[i];
            slider.min = low; slider.max = high; slider.step = (high - low) / 2000;
            slider.value = value;
            slider.disabled = closed; $(`command-${i + 1}`).disabled = closed;
        });
        for (const radio of document.querySelectorAll("input[name=mode]")) radio.disabled = closed;
        $("hover").disabled = closed;
        $("command-heading").textContent = closed ? "Command (the controller's, closed loop)" : "Command (open loop)";
        for (const input of $("setpoint-fields").querySelectorAll("input")) input.disabled = !closed;
        $("disturb").disabled = !!sim.singular;
        showFields();
        const feasibility = $("feasibility");
        feasibility.textContent = feasibilityText();
        feasibility.classList.toggle("bad", sim.infeasible.length > 0 || sim.saturated.length > 0 || outsideRange().length > 0);
        $("loop-status").textContent = loopText();
        $("squares-heading").textContent = sigmaMode && allocation().pseudo ? "σ²" : `σ² = (${allocation().formula})`;
        $("airframe").value = sim.airframe;
        $("preset").value = sim.preset;
        $("params-text").textContent = sim.preset in PRESETS ? PRESETS[sim.preset].source : "custom: the parameters as edited above";
        $("speed-slider").value = String(Math.log(clock.speed / SPEEDS[0]) / Math.log(SPEEDS[1] / SPEEDS[0]));
        $("play").textContent = clock.frame === null ? "Play" : "Pause";
        $("step").disabled = !!sim.singular;
        $("play").disabled = !!sim.singular;
    }

    /** u as shown: an input within the model's ROUNDING of what the rotors' σ² could make of it
     * (Σ_j |W_ij| σ_j²) is rounding and shown as 0 (four equal speeds make u1 = −4e-19 N·m, not a torque). */
    function shownInputs() {
        const W = mixer(), squares = sim.squares.map((square) => Math.abs(square));
        return sim.u.map((value, i) => (Math.abs(value) <= model.ROUNDING * dot(W[i].map(Math.abs), squares) ? 0 : value));
    }

    function showNumbers() {
        const g = ghost();
        NAMES.x.forEach((name, i) => {
            $(`x-${name}`).textContent = number(sim.x[i]);
            $(`x-${name}`).title = String(sim.x[i]);
            $(`ghost-${name}`).textContent = number(g[i]);
            $(`ghost-${name}`).title = String(g[i]);
        });
        const inputs = shownInputs();
        NAMES.u.forEach((name, i) => { $(`u-${name}`).textContent = number(inputs[i]); $(`u-${name}`).title = String(sim.u[i]); });
        NAMES.sigma.forEach((name, i) => {
            const infeasible = sim.infeasible.includes(i + 1), saturated = sim.saturated.includes(i + 1);
            $(`sigma-${name}`).textContent = infeasible ? "infeasible" : number(sim.sigma[i]);
            $(`sigma-${name}`).classList.toggle("infeasible", infeasible || saturated);
            $(`sigma-${name}`).title = saturated ? "saturated: at the end of the rotor-speed range" : "";
            $(`square-${i + 1}`).textContent = number(sim.squares[i]);
        });
        $("status").textContent = `t = ${sim.t.toFixed(4)} s after ${sim.steps} steps of dt = ${sim.dt} s` + (sim.singular ? ` — ${sim.singular}` : "");
        const achieved = clock.frame === null ? "paused" : clock.achieved === null ? "starting" : `${clock.achieved.toFixed(2)}× real time`;
        $("clock").textContent = `asked ${clock.speed}× real time; achieved: ${achieved}`;
        const apart = Math.hypot(sim.x[0] - g[0], sim.x[1] - g[1], sim.x[2] - g[2]);
        const angles = Math.max(...[6, 7, 8].map((i) => Math.abs(sim.x[i] - g[i]))) * 180 / Math.PI;
        $("apart").textContent = `nonlinear vs linearized: ${number(apart)} m apart, angles up to ${number(angles)}° apart`;
    }

    // ---- plots over time: the states chosen (the vehicle's and, dashed, the ghost's), σ and u ----

    // The states plotted, and whether σ and u are: chosen with the checkboxes above the plots.
    const chosen = new Set([...Object.keys(LABELS), "sigma", "u"]);
    let plotsBuiltFor = null;

    /** Each plot: its title, unit, the smallest span it draws (so that rounding, 1e-16 of drift, stays
     * flat: a millimetre, a milliradian …, a thousandth of the hover's σ and m g, of the torques' range)
     * and its traces, each with the name the tables use, a colour, and where a history row holds its
 * value (at ROW[key] + index; with the ghost's, at ROW.ghost + index, where `ghost`). */
    function plotSpecs() {
        const plots = [];
        GROUPS.forEach(([title, indices, unit]) => {
            const traces = indices.filter((i) => chosen.has(NAMES.x[i])).map((i) => ({
                name: LABELS[NAMES.x[i]] || NAMES.x[i], color: COLORS[indices.indexOf(i)], key: "x", index: i, ghost: true,
            }));
            if (traces.length > 0) plots.push({ title, unit, span: 1e-3, traces });
        });
        if (chosen.has("sigma")) {
            plots.push({ title: "rotor speeds σ", unit: "rad/s", span: 1e-3 * hoverSigma()[0], traces: NAMES.sigma.map((_, i) => ({
                name: rotorTag(i), color: ROTOR_COLORS[i % ROTOR_COLORS.length], key: "sigma", index: i, ghost: false,
            })) });
        }
        if (chosen.has("u")) {
            const input = (i) => ({ name: NAMES.u[i], color: COLORS[i % COLORS.length], key: "u", index: i, ghost: false });
            const torque = Math.max(...inputRanges().slice(0, 3).map(([low, high]) => high - low));
            plots.push({ title: "torques u1..u3", unit: UNITS.u[0], span: 1e-3 * torque, traces: [0, 1, 2].map(input) });
            plots.push({ title: "thrust u4", unit: UNITS.u[3], span: 1e-3 * model.hover_input(sim.p)[3], traces: [input(3)] });
        }
        return plots;
    }

    function buildPlotChooser() {
        const chooser = $("plot-choice");
        const box = (key, text) => {
            const label = element("label");
            const input = element("input", null, { type: "checkbox", value: key });
            input.checked = chosen.has(key);
            input.addEventListener("change", () => { if (input.checked) chosen.add(key); else chosen.delete(key); drawPlots(); });
            label.append(input, ` ${text}`);
            chooser.appendChild(label);
        };
        NAMES.x.forEach((name) => box(name, LABELS[name] || name));
        box("sigma", "σ");
        box("u", "u");
    }

    /** The plots' canvases and legends (HTML text, so that no legend is cut off), one figure a plot. */
    function buildPlots(plots) {
        const area = $("plot-area");
        area.replaceChildren();
        for (const { title, unit, traces } of plots) {
            const figure = element("figure", null, { class: "plot" });
            figure.appendChild(element("canvas", null, { "aria-label": `plot of ${title} (${unit}) over time` }));
            const legend = element("figcaption");
            legend.appendChild(element("strong", `${title} (${unit})`));
            for (const trace of traces) {
                const item = element("span", ` ${trace.name}`, { class: "trace" });
                item.style.color = trace.color;
                legend.appendChild(item);
            }
            if (traces.some((trace) => trace.ghost)) legend.appendChild(element("span", " dashed: ghost", { class: "ghost" }));
            figure.appendChild(legend);
            area.appendChild(figure);
        }
        plotsBuiltFor = `${sim.airframe} ${[...chosen].join(" ")}`;
    }

    function drawPlots() {
        const plots = plotSpecs();
        if (plotsBuiltFor !== `${sim.airframe} ${[...chosen].join(" ")}`) buildPlots(plots);
        const canvases = $("plot-area").querySelectorAll("canvas");
        plots.forEach((plot, k) => drawPlot(canvases[k], plot));
    }

    // Pixels per column of a decimated trace: each column draws one or two points.
    const COLUMN = 2;

    /** A plot's lines decimated to its columns, in one pass over the history: per line and column
     * the lowest and highest value and where in the history each was, so that a redraw costs the
     * plot's width, not the history's length, and no peak is lost. `offsets`: where in a row each
     * line's value is (NaN, such as the last row's u, is none). With each line's range. */
    function decimated(history, offsets, t0, t1, columns) {
        const made = offsets.map(() => ({
            low: new Float64Array(columns).fill(Infinity), high: new Float64Array(columns).fill(-Infinity),
            lowAt: new Int32Array(columns), highAt: new Int32Array(columns), least: Infinity, most: -Infinity,
        }));
        const data = history.data, perSecond = columns / (t1 - t0);
        for (let n = 0, base = 0; n < history.length; ++n, base += ROW.width) {
            const at = Math.min(columns - 1, Math.floor((data[base] - t0) * perSecond));
            for (let k = 0; k < offsets.length; ++k) {
                const v = data[base + offsets[k]], line = made[k];
                if (v < line.low[at]) { line.low[at] = v; line.lowAt[at] = n; if (v < line.least) line.least = v; }
                if (v > line.high[at]) { line.high[at] = v; line.highAt[at] = n; if (v > line.most) line.most = v; }
            }
        }
        return made;
    }

    /** The decimated trace as a path: a column's two values in the order they came, or one where
     * they are less than a pixel apart (most columns of a smooth curve). A column without a state
     * (fewer states than columns) is passed over, not a gap. */
    function tracePath(c, line, X, Y, t0, t1) {
        const columns = line.low.length, width = (t1 - t0) / columns;
        let drawing = false;
        c.beginPath();
        for (let k = 0; k < columns; ++k) {
            if (line.low[k] > line.high[k]) continue;
            const x = X(t0 + (k + 0.5) * width), yLow = Y(line.low[k]), yHigh = Y(line.high[k]);
            const ys = Math.abs(yLow - yHigh) < 1 ? [(yLow + yHigh) / 2]
                : line.lowAt[k] <= line.highAt[k] ? [yLow, yHigh] : [yHigh, yLow];
            for (const y of ys) {
                if (drawing) c.lineTo(x, y); else c.moveTo(x, y);
                drawing = true;
            }
        }
        c.stroke();
    }

    /** About `count` round numbers between low and high (1, 2 or 5 times a power of ten apart). */
    function ticks(low, high, count) {
        const raw = (high - low) / count, power = 10 ** Math.floor(Math.log10(raw));
        const spacing = [1, 2, 5, 10].map((k) => k * power).find((s) => s >= raw);
        const values = [];
        for (let v = Math.ceil(low / spacing) * spacing; v <= high + spacing * 1e-9; v += spacing) values.push(Math.abs(v) < spacing * 1e-9 ? 0 : v);
        return { values, spacing };
    }

    /** A tick's label with as many decimals as the spacing needs. */
    function tickLabel(value, spacing) {
        const decimals = Math.max(0, -Math.floor(Math.log10(spacing) + 1e-9));
        return decimals > 5 || Math.abs(value) >= 1e6 ? value.toExponential(2) : value.toFixed(decimals);
    }

    function drawPlot(canvas, { span, traces }) {
        const ratio = window.devicePixelRatio || 1, w = canvas.clientWidth, h = canvas.clientHeight;
        // Resized only when the page changed size: setting a canvas's size clears and reallocates it.
        if (canvas.width !== Math.round(w * ratio) || canvas.height !== Math.round(h * ratio)) {
            canvas.width = Math.round(w * ratio); canvas.height = Math.round(h * ratio);
        }
        const c = canvas.getContext("2d");
        c.setTransform(ratio, 0, 0, ratio, 0, 0);
        c.clearRect(0, 0, w, h);
        const history = sim.history, t0 = history.t(0), t1 = Math.max(history.t(history.length - 1), t0 + sim.dt);
        const left = 64, right = w - 8, top = 8, bottom = h - 26, columns = Math.max(1, Math.round((right - left) / COLUMN));
        const wanted = traces.flatMap((trace) => [{ trace, key: trace.key, dash: [] }, ...(trace.ghost ? [{ trace, key: "ghost", dash: [4, 3] }] : [])]);
        const lines = decimated(history, wanted.map(({ trace, key }) => ROW[key] + trace.index), t0, t1, columns)
            .map((line, k) => ({ ...line, dash: wanted[k].dash, color: wanted[k].trace.color }));
        let low = Math.min(...lines.map((line) => line.least)), high = Math.max(...lines.map((line) => line.most));
        if (!(high >= low)) { low = 0; high = 0; }  // nothing to draw yet
        // The smallest span: the plot's own, or a billionth of the values' size, whichever is larger.
        const least = Math.max(span || 0, 1e-9 * Math.max(Math.abs(low), Math.abs(high)), Number.MIN_VALUE);
        if (high - low < least) { const middle = (low + high) / 2; low = middle - least / 2; high = middle + least / 2; }
        const margin = 0.05 * (high - low);  // so that no extreme lies on the frame
        low -= margin; high += margin;
        const X = (t) => left + (t - t0) / (t1 - t0) * (right - left);
        const Y = (v) => bottom - (v - low) / (high - low) * (bottom - top);
        c.font = "11px system-ui, sans-serif"; c.lineWidth = 1; c.setLineDash([]); c.globalAlpha = 1;
        c.strokeStyle = "#eceef1"; c.fillStyle = "#4a5360";
        const vertical = ticks(low, high, Math.max(2, Math.floor((bottom - top) / 36)));
        c.textAlign = "right"; c.textBaseline = "middle";
        for (const v of vertical.values) {
            c.beginPath(); c.moveTo(left, Y(v)); c.lineTo(right, Y(v)); c.stroke();
            c.fillText(tickLabel(v, vertical.spacing), left - 4, Y(v));
        }
        const horizontal = ticks(t0, t1, Math.max(2, Math.floor((right - left) / 70)));
        c.textAlign = "center"; c.textBaseline = "top";
        for (const t of horizontal.values) {
            c.beginPath(); c.moveTo(X(t), top); c.lineTo(X(t), bottom); c.stroke();
            c.fillText(tickLabel(t, horizontal.spacing), X(t), bottom + 3);
        }
        c.textAlign = "right"; c.fillText("t (s)", right, bottom + 14);
        c.strokeStyle = "#d6dae0"; c.strokeRect(left, top, right - left, bottom - top);
        for (const line of lines) {
            c.setLineDash(line.dash); c.strokeStyle = line.color; c.globalAlpha = line.dash.length === 0 ? 1 : 0.7;
            tracePath(c, line, X, Y, t0, t1);
        }
        c.setLineDash([]); c.globalAlpha = 1;
    }

    /** How long a redraw of the plots and of the view takes now, in ms (what a frame spends drawing). */
    function timeRedraw() {
        const start = performance.now();
        drawPlots();
        const plotted = performance.now();
        view.draw();
        const end = performance.now();
        return { plots: plotted - start, view: end - plotted, total: end - start, states: sim.history.length };
    }

    // ---- the vehicle's geometry, shared by both views (body frame, in units of l; world z down, notes 1.4) ----

    const DISC_RADIUS = 0.42, DISC_HEIGHT = -1 / 12;  // above the arm: body z points down

    /** The airframe as both views draw it: per rotor its centre (the model's AIRFRAME.positions),
     * spin, tag, and where the tag sits. */
    function airframeDrawing() {
        const frame = model.AIRFRAME;
        return frame.positions.map((position, i) => ({
            number: i + 1, tag: rotorTag(i), label: frame.labels[i], spin: frame.spins[i], position: position.slice(),
            tagAt: beside(position),
        }));
    }

    /** Where a rotor's tag goes: just outside its disc and turned 15° round the vehicle off its arm,
     * so that the arm and the body axes along it stay in sight (and, on six arms, nearer its own rotor). */
    function beside([a, b]) {
        const turn = Math.atan2(b, a) + Math.PI / 12, reach = Math.hypot(a, b) + DISC_RADIUS + 0.2;
        return [reach * Math.cos(turn), reach * Math.sin(turn), 2 * DISC_HEIGHT];
    }

    /** A curved arrow over a rotor's disc, relative to its centre: three quarters of a circle the way it
     * turns, then the head. An angle growing from body x towards body y (right) is clockwise seen from
     * above (from −z), so spin +1 runs that way. */
    function spinArrow(spin) {
        const radius = 0.27, z = DISC_HEIGHT - 0.03, start = Math.PI / 4, sweep = 1.5 * Math.PI, points = 24;
        const arc = Array.from({ length: points + 1 }, (_, k) => {
            const angle = start + spin * sweep * k / points;
            return [radius * Math.cos(angle), radius * Math.sin(angle), z];
        });
        const end = start + spin * sweep;
        const along = [-spin * Math.sin(end), spin * Math.cos(end)], out = [Math.cos(end), Math.sin(end)];
        const [ex, ey] = arc[points];
        const barb = (side) => [ex - 0.1 * along[0] + side * 0.07 * out[0], ey - 0.1 * along[1] + side * 0.07 * out[1], z];
        return [arc, [barb(1), [ex, ey, z], barb(-1)]];
    }

    /** Each rotor's thrust as an arrow length in arm lengths: the hover thrust m g / n is one. */
    function thrustLengths() {
        const [m, g, , kf] = sim.p, hover = m * g / rotorCount();
        return sim.squares.map((square) => kf * square / (hover || 1));
    }

    // ---- what the views keep in the picture, and the ground's metre grid ----

    const CAMERAS = ["fit", "follow"];

    /** The part of the world (its frame: x north, y east, z down) the camera keeps in the picture:
     * "fit", the vehicle, its ghost and the ground below them; "follow", the vehicle. A centre and a
     * radius, never less than a few arm lengths (the vehicle's own size). */
    function framing(mode) {
        const l = sim.p[2], x = sim.x, g = ghost();
        const points = (mode === "fit" ? [x.slice(0, 3), g.slice(0, 3), [(x[0] + g[0]) / 2, (x[1] + g[1]) / 2, 0]] : [x.slice(0, 3)])
            .filter((point) => point.every(Number.isFinite));
        if (points.length === 0) return { centre: [0, 0, 0], radius: 4 * l };
        const low = [0, 1, 2].map((i) => Math.min(...points.map((point) => point[i])));
        const high = [0, 1, 2].map((i) => Math.max(...points.map((point) => point[i])));
        const centre = low.map((v, i) => (v + high[i]) / 2);
        return { centre, radius: Math.max(Math.hypot(...high.map((v, i) => v - low[i])) / 2 + 2 * l, 4 * l) };
    }

    /** The ground grid's spacing, m: a power of ten about the vehicle's size (so that a Crazyflie and
     * a Firefly do not look alike), coarser when the picture is wide. */
    function gridSpacing(radius) {
        return 10 ** Math.ceil(Math.log10(Math.max(2 * sim.p[2], radius / 8)));
    }

    function scaleText(spacing) {
        return `Ground (z = 0): squares of ${spacing >= 1 ? spacing : spacing.toPrecision(1)} m. World axes at the origin, 1 m each: ` +
            "x north (red), y east (green), z down (blue).";
    }

    // ---- the 3D view (three.js, WebGL) ----

    function View3D(container) {
        const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
        renderer.setPixelRatio(window.devicePixelRatio || 1);
        renderer.setClearColor(0xeef1f5);
        container.appendChild(renderer.domElement);
        const scene = new THREE.Scene();
        scene.add(new THREE.AmbientLight(0xffffff, 1.6));
        const sun = new THREE.DirectionalLight(0xffffff, 1.6);
        sun.position.set(3, 10, 4);
        scene.add(sun);
        // The world frame of the notes (x, y horizontal, z down) inside three.js's y-up frame.
        const world = new THREE.Group();
        world.matrixAutoUpdate = false;
        world.matrix.set(1, 0, 0, 0, 0, 0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1);
        world.matrixWorldNeedsUpdate = true;
        scene.add(world);
        const camera = new THREE.PerspectiveCamera(45, 1, 0.001, 1000);
        const controls = new THREE.OrbitControls(camera, renderer.domElement);
        // What the scene was built for (the model, the arm length) and its parts; the ground's spacing.
        let builtFor = null, l = null, vehicle = null, shadow = null, grid = null, trails = [], spacing = null;
        // The camera: what it keeps in the picture (CAMERAS), and where it looks from, as three.js's
        // (y up) direction from the point looked at; the user turns it (and, following, zooms).
        let mode = "fit";
        const DIRECTION = new THREE.Vector3(-8, 5, 6).normalize(), FOLLOW_DISTANCE = Math.hypot(8, 5, 6);
        scene.add(worldAxes());
        const color = (css) => new THREE.Color(css);

        /** A rotor's arm from the centre to its hub, along the body vector `to` (units of l). */
        function arm(to, material) {
            const length = Math.hypot(...to);
            const mesh = new THREE.Mesh(new THREE.CylinderGeometry(l / 22, l / 22, length * l, 12), material);
            mesh.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), new THREE.Vector3(...to).divideScalar(length));
            mesh.position.set(...to.map((v) => v * l / 2));
            mesh.userData.arm = true;
            return mesh;
        }

        function body(ghostly) {
            const group = new THREE.Group();
            group.matrixAutoUpdate = false;
            const material = (css) => new THREE.MeshLambertMaterial({ color: color(css), transparent: ghostly, opacity: ghostly ? 0.35 : 1 });
            const frame = material(ghostly ? "#9aa3ad" : "#39424e");
            group.add(new THREE.Mesh(new THREE.SphereGeometry(l / 6, 16, 12), frame));
            const rotors = airframeDrawing();
            for (const rotor of rotors) group.add(arm(rotor.position, frame));
            group.userData.thrusts = [];
            for (const rotor of rotors) {
                // The hub: the rotor's place, what its disc, spin arrow and thrust arrow sit on.
                const hub = new THREE.Group();
                hub.position.set(...rotor.position.map((v) => v * l));
                hub.userData = { rotor: rotor.number, tag: rotor.tag, label: rotor.label, spin: rotor.spin };
                const disc = new THREE.Mesh(new THREE.CylinderGeometry(DISC_RADIUS * l, DISC_RADIUS * l, l / 40, 32),
                    material(ghostly ? "#b8c0cc" : SPIN_COLORS[rotor.spin]));
                disc.rotation.x = Math.PI / 2;  // the cylinder's axis along body z
                disc.position.z = DISC_HEIGHT * l;
                hub.add(disc);
                group.add(hub);
                if (ghostly) continue;
                for (const points of spinArrow(rotor.spin)) {
                    const geometry = new THREE.BufferGeometry().setFromPoints(points.map((point) => new THREE.Vector3(...point).multiplyScalar(l)));
                    hub.add(new THREE.Line(geometry, new THREE.LineBasicMaterial({ color: color(SPIN_ARROW_COLORS[rotor.spin]) })));
                }
                const thrust = new THREE.ArrowHelper(new THREE.Vector3(0, 0, -1), new THREE.Vector3(0, 0, DISC_HEIGHT * l), l, 0x7b3fb0, 0.2 * l, 0.1 * l);
                hub.add(thrust);
                group.userData.thrusts.push(thrust);
                group.add(label(rotor.tag, ...rotor.tagAt.map((v) => v * l)));
            }
            if (!ghostly) {
                [[1, 0, 0, 0xd62728], [0, 1, 0, 0x2ca02c], [0, 0, 1, 0x1f77b4]].forEach(([a, b, c, axis]) => {
                    group.add(new THREE.ArrowHelper(new THREE.Vector3(a, b, c), new THREE.Vector3(0, 0, 0), 2 * l, axis, 0.3 * l, 0.15 * l));
                });
            }
            return group;
        }

        function label(text, x, y, z, size = 0.45 * l) {
            const canvas = document.createElement("canvas");
            canvas.width = canvas.height = 64;
            const c = canvas.getContext("2d");
            c.fillStyle = "#ffffff"; c.beginPath(); c.arc(32, 32, 30, 0, 2 * Math.PI); c.fill();
            c.fillStyle = "#1d232b"; c.font = `bold ${text.length > 1 ? 28 : 40}px system-ui, sans-serif`;
            c.textAlign = "center"; c.textBaseline = "middle";
            c.fillText(text, 32, 34);
            const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: new THREE.CanvasTexture(canvas), depthTest: false }));
            sprite.scale.set(size, size, 1);
            sprite.position.set(x, y, z);
            return sprite;
        }

        function trail(css, dashed) {
            const geometry = new THREE.BufferGeometry();
            geometry.setAttribute("position", new THREE.Float32BufferAttribute(new Float32Array(3 * HISTORY), 3));
            const line = new THREE.Line(geometry, dashed ? new THREE.LineDashedMaterial({ color: color(css), dashSize: l / 2, gapSize: l / 3 })
                : new THREE.LineBasicMaterial({ color: color(css) }));
            line.frustumCulled = false;
            world.add(line);
            return line;
        }

        /** The ground (z = 0): lines `spacing` metres apart in short segments (some renderers drop a
         * line that reaches behind the camera whole), over a pale disc so that it reads as ground. */
        function ground() {
            const points = [], reach = 40;
            for (let k = -reach; k <= reach; ++k) {
                for (let n = -reach; n < reach; ++n) {
                    points.push(k, 0, n, k, 0, n + 1, n, 0, k, n + 1, 0, k);
                }
            }
            const geometry = new THREE.BufferGeometry();
            geometry.setAttribute("position", new THREE.Float32BufferAttribute(points.map((v) => v * spacing), 3));
            const lines = new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color: 0xb8c0cc }));
            // A flat disc (a cylinder of no height, from the parts the vendored bundle has): seen from
            // above and below alike.
            const plane = new THREE.Mesh(new THREE.CylinderGeometry(reach * spacing, reach * spacing, 0, 64),
                new THREE.MeshLambertMaterial({ color: 0xdde3ea, transparent: true, opacity: 0.5, depthWrite: false }));
            const group = new THREE.Group();
            group.add(plane, lines);
            return group;
        }

        /** The world's axes at its origin, one metre each (a scale that does not change with the vehicle). */
        function worldAxes() {
            const axes = new THREE.Group();
            // In three.js's frame (y up), as the world group maps them: x to x, y to z, z (down) to −y.
            [[[1, 0, 0], 0xd62728, "x"], [[0, 0, 1], 0x2ca02c, "y"], [[0, -1, 0], 0x1f77b4, "z"]].forEach(([to, hex, name]) => {
                const direction = new THREE.Vector3(...to);
                axes.add(new THREE.ArrowHelper(direction, new THREE.Vector3(0, 0, 0), 1, hex, 0.08, 0.04));
                axes.add(label(name, ...direction.clone().multiplyScalar(1.08).toArray(), 0.08));
            });
            return axes;
        }

        /** (Re)build the vehicle: the airframe's rotors at the scale of the current arm length. */
        function build() {
            for (const object of [vehicle, shadow, ...trails]) if (object) world.remove(object);
            l = sim.p[2];
            shadow = body(true); vehicle = body(false);
            world.add(shadow); world.add(vehicle);
            trails = [trail("#39424e", false), trail("#9aa3ad", true)];
            camera.near = l / 50; camera.updateProjectionMatrix();
            builtFor = model;
            resetView();
        }

        /** Where three.js puts a point of the world frame (x, y, z down): (x, −z, y). */
        const threePoint = (p) => new THREE.Vector3(p[0], -p[2], p[1]);

        /** Look from the start's direction again, at the following distance, undoing the user's turns and zoom. */
        function resetView() {
            if (l === null) return;
            const { centre } = framing(mode), target = threePoint(centre);
            controls.target.copy(target);
            camera.position.copy(target).addScaledVector(DIRECTION, FOLLOW_DISTANCE * l);
            camera.zoom = 1; camera.updateProjectionMatrix();
            controls.update();
        }

        function setCamera(chosen) {
            if (!CAMERAS.includes(chosen)) throw new RangeError(`camera: one of ${CAMERAS.join(", ")}, got ${JSON.stringify(chosen)}`);
            mode = chosen;
            controls.enableZoom = mode === "follow";  // fitting, the distance is the fit's
        }

        /** Aim the camera: from the direction the user turned it to, at the framing's centre, far enough
         * back (fitting) that its sphere fills the narrower of the two fields of view. */
        function aim() {
            const { centre, radius } = framing(mode), target = threePoint(centre);
            const offset = camera.position.clone().sub(controls.target);
            const direction = offset.length() > 0 ? offset.clone().normalize() : DIRECTION.clone();
            const vertical = camera.fov * Math.PI / 360, horizontal = Math.atan(Math.tan(vertical) * camera.aspect);
            const distance = mode === "fit" ? 1.15 * radius / Math.sin(Math.min(vertical, horizontal)) : offset.length();
            controls.target.copy(target);
            camera.position.copy(target).addScaledVector(direction, distance);
            camera.far = Math.max(4000 * l, 4 * distance); camera.updateProjectionMatrix();
            // The ground's grid: its spacing for the picture's size, under the point looked at.
            const wanted = gridSpacing(mode === "fit" ? radius : Math.max(radius, distance / 3));
            if (wanted !== spacing || grid === null) {
                if (grid) scene.remove(grid);
                spacing = wanted; grid = ground(); scene.add(grid);
                $("scale").textContent = scaleText(spacing);
            }
            grid.position.set(Math.round(centre[0] / spacing) * spacing, 0, Math.round(centre[1] / spacing) * spacing);
        }

        /** The body frame at x: R01 from the model's own `rotation`, the position q. */
        function place(group, x) {
            const R = model.rotation(x);
            group.matrix.set(R[0][0], R[0][1], R[0][2], x[0], R[1][0], R[1][1], R[1][2], x[1], R[2][0], R[2][1], R[2][2], x[2], 0, 0, 0, 1);
            group.matrixWorldNeedsUpdate = true;
        }

        function draw() {
            if (builtFor !== model || l !== sim.p[2]) build();
            const width = container.clientWidth, height = container.clientHeight;
            renderer.setSize(width, height, false);
            renderer.domElement.style.width = "100%"; renderer.domElement.style.height = "100%";
            camera.aspect = width / Math.max(height, 1); camera.updateProjectionMatrix();
            const x = sim.x, g = ghost();
            place(vehicle, x); place(shadow, g);
            thrustLengths().forEach((length, i) => {
                const arrow = vehicle.userData.thrusts[i];
                arrow.visible = length !== 0 && Number.isFinite(length);
                arrow.setDirection(new THREE.Vector3(0, 0, length >= 0 ? -1 : 1));
                arrow.setColor(length >= 0 ? 0x7b3fb0 : 0xb3261e);
                arrow.setLength(Math.max(Math.abs(length) * l, 1e-9), Math.min(0.2 * l, Math.abs(length) * l * 0.5), 0.1 * l);
            });
            [["x", trails[0]], ["ghost", trails[1]]].forEach(([key, line]) => {
                const positions = line.geometry.attributes.position;
                const data = sim.history.data;
                for (let n = 0, at = ROW[key]; n < sim.history.length; ++n, at += ROW.width) positions.setXYZ(n, data[at], data[at + 1], data[at + 2]);
                positions.needsUpdate = true;
                line.geometry.setDrawRange(0, sim.history.length);
                if (key === "ghost") line.computeLineDistances();
            });
            aim();
            controls.update();
            renderer.render(scene, camera);
        }

        /** The rotors as the scene holds them: each hub's place in the body frame ÷ l, and what it shows. */
        function drawn() {
            const parts = vehicle.children;
            return {
                arms: parts.filter((part) => part.userData.arm).length,
                rotors: parts.filter((part) => part.userData.rotor !== undefined).map((hub) => ({
                    ...hub.userData, position: hub.position.toArray().map((v) => v / l),
                })),
            };
        }

        controls.addEventListener("change", () => renderer.render(scene, camera));
        /** The camera as drawn, in the world frame (x north, y east, z down): where it is, the point it
         * looks at, its vertical field of view (degrees) and aspect. */
        function eye() {
            const world = (v) => [v.x, v.z, -v.y];
            return { position: world(camera.position), target: world(controls.target), fov: camera.fov, aspect: camera.aspect };
        }
        return { kind: "webgl", draw, drawn, canvas: renderer.domElement, resetView, setCamera, camera: () => mode, eye };
    }

    // ---- the 2D view, where there is no WebGL: an oblique projection on a canvas ----

    function View2D(canvas) {
        canvas.hidden = false;
        const azimuth = 225 * Math.PI / 180, elevation = 25 * Math.PI / 180;
        const toCamera = [Math.cos(elevation) * Math.cos(azimuth), Math.cos(elevation) * Math.sin(azimuth), -Math.sin(elevation)];
        const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
        const right = cross([0, 0, -1], toCamera).map((v) => v / Math.cos(elevation));
        const up = cross(toCamera, right);
        const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        // The rotors as last drawn (body frame, units of l), and how many arms.
        let last = { arms: 0, rotors: [] }, mode = "fit";

        function draw() {
            const ratio = window.devicePixelRatio || 1, w = canvas.clientWidth, h = canvas.clientHeight;
            canvas.width = w * ratio; canvas.height = h * ratio;
            const c = canvas.getContext("2d");
            c.setTransform(ratio, 0, 0, ratio, 0, 0);
            c.fillStyle = "#eef1f5"; c.fillRect(0, 0, w, h);
            const l = sim.p[2], x = sim.x, g = ghost(), { centre, radius } = framing(mode);
            const scale = Math.min(w, h) / (2.3 * Math.max(radius, 3.5 * l));
            const screen = (point) => {
                const d = [point[0] - centre[0], point[1] - centre[1], point[2] - centre[2]];
                return [w / 2 + scale * dot(d, right), h / 2 - scale * dot(d, up)];
            };
            const line = (points, color, width = 1, dash = []) => {
                c.beginPath(); c.strokeStyle = color; c.lineWidth = width; c.setLineDash(dash);
                points.forEach((point, n) => (n === 0 ? c.moveTo : c.lineTo).apply(c, screen(point)));
                c.stroke(); c.setLineDash([]);
            };
            // The ground grid (z = 0), its metre spacing for the picture, around the point looked at.
            const step = gridSpacing(radius), reach = 24 * step, gx = Math.round(centre[0] / step) * step, gy = Math.round(centre[1] / step) * step;
            $("scale").textContent = scaleText(step);
            for (let k = -24; k <= 24; ++k) {
                line([[gx + k * step, gy - reach, 0], [gx + k * step, gy + reach, 0]], "#d6dae0");
                line([[gx - reach, gy + k * step, 0], [gx + reach, gy + k * step, 0]], "#d6dae0");
            }
            [[1, 0, 0], [0, 1, 0], [0, 0, 1]].forEach((axis, i) => line([[0, 0, 0], axis], COLORS[i], 2));  // the world's, 1 m
            const path = (key) => Array.from({ length: sim.history.length }, (_, n) => sim.history.get(n, key, 3));
            line(path("ghost"), "#9aa3ad", 1, [4, 3]);
            line(path("x"), "#39424e", 1);
            const rotors = airframeDrawing(), thrusts = thrustLengths();
            for (const [state, ghostly] of [[g, true], [x, false]]) {
                // Body points (units of l) to the world: R01 from the model's own `rotation`.
                const R = model.rotation(state);
                const at = (b) => [0, 1, 2].map((i) => state[i] + l * (R[i][0] * b[0] + R[i][1] * b[1] + R[i][2] * b[2]));
                for (const rotor of rotors) line([at([0, 0, 0]), at(rotor.position)], ghostly ? "#b8c0cc" : "#39424e", 3);
                rotors.forEach((rotor, i) => {
                    const around = (d) => at(rotor.position.map((v, k) => v + d[k]));
                    const ring = Array.from({ length: 25 }, (_, n) => around([DISC_RADIUS * Math.cos(n * Math.PI / 12), DISC_RADIUS * Math.sin(n * Math.PI / 12), DISC_HEIGHT]));
                    line(ring, ghostly ? "#b8c0cc" : SPIN_COLORS[rotor.spin], 2);
                    if (ghostly) return;
                    for (const points of spinArrow(rotor.spin)) line(points.map(around), SPIN_ARROW_COLORS[rotor.spin], 1.5);
                    const length = thrusts[i];
                    if (length !== 0 && Number.isFinite(length)) line([around([0, 0, DISC_HEIGHT]), around([0, 0, DISC_HEIGHT - length])], length > 0 ? "#7b3fb0" : "#b3261e", 2);
                    const [sx, sy] = screen(at(rotor.tagAt));
                    c.fillStyle = "#1d232b"; c.font = "bold 14px system-ui, sans-serif"; c.textAlign = "center"; c.textBaseline = "middle";
                    c.fillText(rotor.tag, sx, sy);
                });
                if (!ghostly) {
                    [[1, 0, 0], [0, 1, 0], [0, 0, 1]].forEach((axis, i) => line([at([0, 0, 0]), at(axis.map((v) => 2 * v))], COLORS[i], 2));
                }
            }
            last = {
                arms: rotors.length,
                rotors: rotors.map(({ number, tag, label, spin, position }) => ({ rotor: number, tag, label, spin, position })),
            };
        }
        const setCamera = (chosen) => {
            if (!CAMERAS.includes(chosen)) throw new RangeError(`camera: one of ${CAMERAS.join(", ")}, got ${JSON.stringify(chosen)}`);
            mode = chosen;
        };
        return { kind: "2d", draw, drawn: () => last, canvas, resetView: () => {}, setCamera, camera: () => mode, eye: () => null };
    }

    function makeView() {
        const forced = new URLSearchParams(window.location.search).get("view") === "2d";
        const probe = document.createElement("canvas");
        const webgl = !forced && typeof THREE !== "undefined" && !!(probe.getContext("webgl2") || probe.getContext("webgl"));
        if (webgl) {
            try { return View3D($("view3d")); } catch (error) { console.warn("WebGL view failed:", error); }
        }
        $("view-message").hidden = false;
        $("view-message").textContent = forced ? "2D view (asked for with ?view=2d)."
            : "This browser offers no WebGL: the vehicle is drawn in a 2D projection instead.";
        return View2D($("view2d"));
    }


    // ---- redrawing, at most once a frame ----

    let view = null, pending = false;
    function changed() {
        if (view && !pending) {
            pending = true;
            requestAnimationFrame(() => { pending = false; redraw(); });
        }
        if (view) { showControls(); showNumbers(); }
        return state();
    }
    function redraw() {
        drawPlots();
        view.draw();
    }

    /** What the view drew, drawn now: the airframe, the number of arms, and per rotor its number, tag,
     * label, spin and centre in the body frame ÷ l, read back from the view (the scene's objects in 3D). */
    function drawing() {
        redraw();
        return { view: view.kind, airframe: sim.airframe, ...view.drawn() };
    }

    function startAirframe() {
        return config.models.includes(DEFAULT_AIRFRAME) ? DEFAULT_AIRFRAME : config.models[0];
    }

    setAirframe(startAirframe());
    buildControls();
    buildPlotChooser();
    view = makeView();
    // The link's settings, each through the checks typed input goes through; what it asked and the
    // page refused is said, as text.
    const refused = readLink();
    $("link-message").replaceChildren(...refused.map((problem) => element("li", `The link's ${problem}; left as it was.`)));
    $("link-message").hidden = refused.length === 0;
    changed();
    redraw();
    window.addEventListener("resize", () => changed());

    window.explorer = {
        setAirframe, setRotorSpeeds, setInputs, setParams, setRotorLimits, reset, step, state, pause, drawing, disturb, gains,
        setSetpoint, exportCSV, exportJSON, link, shareLink,
        play: (speed = 1) => play(speed),
        mode: (loop) => (loop === undefined ? sim.loop : setLoop(loop).loop),
        speed: (value) => (value === undefined ? clock.speed : setSpeed(value).speed),
        camera: (chosen) => (chosen === undefined ? view.camera() : (view.setCamera(chosen), changed(), view.camera())),
        resetView: () => { view.resetView(); return changed(); },
        eye: () => { redraw(); return view.eye(); },
        time: () => sim.t,
        airframe: () => ({ name: sim.airframe, rotors: rotorCount() }),
        airframes: () => config.models.slice(),
        params: () => sim.p.slice(),
        dt: (value) => (value === undefined ? sim.dt : setDt(value).dt),
        redraw: () => { redraw(); return state(); },
        timeRedraw,
    };
})();
