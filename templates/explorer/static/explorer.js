/*
 * The dynamics explorer of notes 1.6: rotor speeds (or inputs) in, one RK4 step of the generated
 * model at a time, the vehicle drawn in 3D beside a ghost of the model linearized about hover.
 * Everything the buttons do goes through `window.explorer`, which scripts and tests use too.
 *
 * An ordinary script, the same for every model: the explorer target copies it as it is from
 * templates/explorer/static/explorer.js into generated/explorer/ (edit it there, then run
 * `make generate`). It reads the models from the scripts the page loads before it: each model's
 * own script (<model>.js: it adds itself to the global quadgenModels with its names, units,
 * functions, airframe and its singularity and parameter rules) and explorer-config.js (generated:
 * which models lie beside the page, the parameter presets and the airframe each belongs to).
 * One airframe's model is flown at a time; the airframe selector switches between them.
 */
(function () {
    "use strict";

    const config = window.explorerConfig;
    const MODELS = window.quadgenModels || {};
    // The shipped parameter presets (src/quadgen/presets/): p in the models' order, the rotor-speed
    // range, the airframe each belongs to ("" for any).
    const PRESETS = config.presets;
    const DEFAULT_AIRFRAME = "plus";  // the notes' layout, when the page has its model
    const HISTORY = 4000;  // states kept for the plots and the trails
    const COLORS = ["#d62728", "#2ca02c", "#1f77b4"];
    const ROTOR_COLORS = ["#d62728", "#2ca02c", "#1f77b4", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"];
    // Rotors by spin seen from above (+1 clockwise, −1 anticlockwise): the disc, and the curved arrow on it.
    const SPIN_COLORS = { 1: "#e69138", [-1]: "#3d85c6" };
    const SPIN_ARROW_COLORS = { 1: "#8a4d0f", [-1]: "#1c4f80" };
    const GROUPS = [["position q", [0, 1, 2], "m"], ["velocity v", [3, 4, 5], "m/s"],
                    ["Euler angles θ", [6, 7, 8], "rad"], ["body rates w", [9, 10, 11], "rad/s"]];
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

    // ---- the simulation: the vehicle, its linear ghost, the command ----

    // The parameters before any airframe is chosen: the first preset's numbers, which an airframe with
    // no preset of its own starts from. Every model has the notes' 12 states.
    const FIRST_PRESET = Object.keys(PRESETS)[0];
    const sim = {
        airframe: null, preset: FIRST_PRESET, p: PRESETS[FIRST_PRESET].p.slice(), sigmaRange: PRESETS[FIRST_PRESET].sigma.slice(),
        dt: 0.01, mode: "sigma", sigma: [], u: [0, 0, 0, 0], squares: [], infeasible: [],
        x0: new Array(12).fill(0), x: new Array(12).fill(0), t: 0, steps: 0, singular: null,
        xStar: null, uStar: null, A: null, B: null, dx: new Array(12).fill(0), history: [],
    };

    function matvec(M, v) {
        return M.map((row) => row.reduce((sum, entry, j) => sum + entry * v[j], 0));
    }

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

    /** δẋ = A δx + B δu, one step of the same RK4 as the vehicle's. */
    function ghostStep() {
        const push = matvec(sim.B, sim.u.map((value, i) => value - sim.uStar[i]));
        sim.dx = model.rk4((dx) => matvec(sim.A, dx).map((value, i) => value + push[i]), sim.dx, sim.dt);
    }

    function record() {
        sim.history.push({ t: sim.t, x: sim.x.slice(), ghost: ghost(), sigma: sim.sigma.slice() });
        if (sim.history.length > HISTORY) sim.history.shift();
    }

    function reset(x0) {
        if (x0 !== undefined) sim.x0 = vector(x0, NAMES.x.length, "reset: x0");
        sim.x = sim.x0.slice();
        linearize();
        sim.dx = sim.x0.map((value, i) => value - sim.xStar[i]);
        sim.t = 0; sim.steps = 0; sim.singular = null; sim.history = [];
        record();
        return changed();
    }

    function step(n = 1) {
        for (let k = 0; k < n && !sim.singular; ++k) {
            const next = model.step(sim.x, sim.u, sim.dt, sim.p);
            if (model.singular(next, sim.x)) {
                const margin = model[model.REGULARITY.name](next)[0];
                sim.singular = `gimbal lock: cos θ2 = ${margin.toPrecision(3)} after step ${sim.steps + 1}; the Euler angles are singular there (notes 1.4). Reset to go on.`;
                pause();
                break;
            }
            sim.x = next;
            ghostStep();
            sim.t += sim.dt; sim.steps += 1;
            record();
        }
        return changed();
    }

    function vector(values, length, where) {
        const numbers = Array.from(values, Number);
        if (numbers.length !== length || !numbers.every(Number.isFinite)) {
            throw new TypeError(`${where}: expected ${length} finite numbers, got ${JSON.stringify(values)}`);
        }
        return numbers;
    }

    function setRotorSpeeds(sigma) {
        const speeds = vector(sigma, rotorCount(), "setRotorSpeeds");
        if (speeds.some((s) => s < 0)) throw new RangeError(`setRotorSpeeds: rotor speeds must be >= 0, got ${speeds}`);
        sim.mode = "sigma";
        sim.sigma = speeds;
        sim.u = model.inputs_from_rotor_speeds(speeds, sim.p);
        sim.squares = speeds.map((s) => s * s);
        sim.infeasible = [];
        return changed();
    }

    /** u as commanded drives the model; where the allocation (W⁻¹u or W⁺u) needs σ² < 0, it is flagged. */
    function setInputs(u) {
        sim.mode = "u";
        sim.u = vector(u, NAMES.u.length, "setInputs");
        sim.squares = model.rotor_speed_squares_from_inputs(sim.u, sim.p);
        sim.infeasible = model.infeasible(sim.squares).map((i) => i + 1);
        sim.sigma = sim.squares.map((square) => Math.sqrt(Math.max(square, 0)));
        return changed();
    }

    function hoverSigma() {
        return model.rotor_speeds_from_inputs(model.hover_input(sim.p), sim.p);
    }

    function hoverCommand() {
        return sim.mode === "sigma" ? setRotorSpeeds(hoverSigma()) : setInputs(model.hover_input(sim.p));
    }

    /** p, its name and its rotor-speed range from a preset's name, 8 numbers in the notes' order, or
     * an object of them by name (the rest kept). */
    function readParams(p) {
        if (typeof p === "string") {
            if (!(p in PRESETS)) throw new RangeError(`setParams: no preset ${JSON.stringify(p)}; presets: ${Object.keys(PRESETS).join(", ")}`);
            return { values: PRESETS[p].p.slice(), name: p, range: PRESETS[p].sigma.slice() };
        }
        const values = Array.isArray(p) || ArrayBuffer.isView(p) ? vector(p, NAMES.p.length, "setParams")
            : NAMES.p.map((key) => (key in p ? Number(p[key]) : sim.p[NAMES.p.indexOf(key)]));
        return { values, name: "custom", range: null };
    }

    function useParams(p) {
        const { values, name, range } = readParams(p);
        const problem = model.invalidParameter(values);
        if (problem) throw new RangeError(`setParams: ${problem}`);
        sim.p = values; sim.preset = name;
        sim.sigmaRange = range || [0, 3 * hoverSigma()[0]];
        if (sim.sigmaRange[1] === null) sim.sigmaRange[1] = 3 * hoverSigma()[0];
        linearize();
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
        if (playing !== null) pause();
        model = MODELS[name]; NAMES = model.NAMES; UNITS = model.UNITS;
        sim.airframe = name;
        const chosen = preset !== undefined ? preset : presetsOf(name)[0];
        useParams(chosen !== undefined ? chosen : sim.p.slice());
        hoverCommand();
        return reset();
    }

    function setDt(dt) {
        const value = Number(dt);
        if (!(Number.isFinite(value) && value > 0)) throw new RangeError(`dt: must be a finite number > 0, got ${dt}`);
        sim.dt = value;
        return changed();
    }

    function state() {
        return {
            t: sim.t, steps: sim.steps, x: sim.x.slice(), ghost: ghost(), xdot: model.f(sim.x, sim.u, sim.p), u: sim.u.slice(),
            sigma: sim.sigma.slice(), sigmaSquared: sim.squares.slice(), infeasible: sim.infeasible.slice(), mode: sim.mode,
            dt: sim.dt, airframe: sim.airframe, params: sim.p.slice(), preset: sim.preset, singular: sim.singular,
            playing: playing !== null, linearization: { x: sim.xStar.slice(), u: sim.uStar.slice() }, view: view ? view.kind : null,
        };
    }

    // ---- play ----

    let playing = null;
    function play() {
        if (playing !== null || sim.singular) return changed();
        const frame = () => {
            step(Math.max(1, Math.min(1000, Math.round(1 / 60 / sim.dt))));
            if (playing !== null) playing = requestAnimationFrame(frame);
        };
        playing = requestAnimationFrame(frame);
        return changed();
    }
    function pause() {
        if (playing !== null) cancelAnimationFrame(playing);
        playing = null;
        return changed();
    }

    // ---- the page ----

    const $ = (id) => document.getElementById(id);
    const number = (value) => (value === 0 ? "0" : Number.isFinite(value) ? value.toPrecision(6) : String(value));

    /** "1", "1 and 3", "1, 3 and 5". */
    function listed(words) {
        return words.length < 2 ? words.join("") : `${words.slice(0, -1).join(", ")} and ${words[words.length - 1]}`;
    }

    /** W (4 × n, rows) of u = W σ², read off the model: column j is u with rotor j alone at 1 rad/s. */
    function mixer() {
        const columns = NAMES.sigma.map((_, j) => model.inputs_from_rotor_speeds(NAMES.sigma.map((__, k) => (k === j ? 1 : 0)), sim.p));
        return NAMES.u.map((_, i) => columns.map((column) => column[i]));
    }

    /** The range of each u_i that rotor speeds within the preset's range make (u = W σ²). */
    function inputRanges() {
        const [low, high] = sim.sigmaRange.map((s) => s * s);
        return mixer().map((row) => row.reduce(([least, most], w) => [least + w * (w > 0 ? low : high), most + w * (w > 0 ? high : low)], [0, 0]));
    }

    function buildControls() {
        for (const name of config.models) {
            const option = document.createElement("option");
            option.value = name;
            option.textContent = `${name}: ${MODELS[name].AIRFRAME.description}`;
            $("airframe").appendChild(option);
        }
        $("airframe").addEventListener("change", (event) => setAirframe(event.target.value));
        for (const radio of document.querySelectorAll("input[name=mode]")) {
            radio.addEventListener("change", () => (radio.value === "sigma" ? setRotorSpeeds(sim.sigma) : setInputs(sim.u)));
        }
        $("preset").addEventListener("change", (event) => {
            if (event.target.value === "custom") return changed();
            setParams(event.target.value);
            setRotorSpeeds(hoverSigma());
            reset();
        });
        $("hover").addEventListener("click", () => hoverCommand());
        $("dt").addEventListener("change", (event) => { try { setDt(event.target.value); } catch (error) { changed(); } });
        $("step").addEventListener("click", () => step(1));
        $("play").addEventListener("click", () => (playing === null ? play() : pause()));
        $("reset").addEventListener("click", () => { pause(); reset(); });

        const states = $("states").tBodies[0];
        NAMES.x.forEach((name, i) => {
            states.insertRow().innerHTML = `<td>${LABELS[name] || name}</td><td id="x-${name}"></td>` +
                `<td class="ghost" id="ghost-${name}"></td><td>${UNITS.x[i]}</td>`;
        });
        const inputs = $("inputs").tBodies[0];
        NAMES.u.forEach((name, i) => {
            inputs.insertRow().innerHTML = `<td>${name}</td><td id="u-${name}"></td><td>${UNITS.u[i]}</td>`;
        });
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
            const row = document.createElement("div");
            row.className = "command";
            row.innerHTML = `<label for="command-${i + 1}" id="label-${i + 1}"></label>` +
                `<input type="range" id="slider-${i + 1}" aria-label="slider ${i + 1}">` +
                `<input type="number" id="command-${i + 1}" step="any">`;
            commands.appendChild(row);
            const label = $(`label-${i + 1}`);
            label.textContent = sigmaMode ? `σ${i + 1} (rad/s)` : `${NAMES.u[i]} (${UNITS.u[i]})`;
            if (sigmaMode) {
                const name = document.createElement("small");
                name.textContent = [model.AIRFRAME.labels[i], spinName(model.AIRFRAME.spins[i])].filter(Boolean).join(", ");
                label.appendChild(name);
            }
            const commit = (value) => {
                const command = (sigmaMode ? sim.sigma : sim.u).slice();
                command[i] = value;
                try { sigmaMode ? setRotorSpeeds(command) : setInputs(command); } catch (error) { changed(); }
            };
            $(`slider-${i + 1}`).addEventListener("input", (event) => commit(Number(event.target.value)));
            $(`command-${i + 1}`).addEventListener("change", (event) => commit(Number(event.target.value)));
        }
        commandsBuiltFor = `${sim.airframe} ${sim.mode}`;
    }

    function buildAirframeParts() {
        const menu = $("preset");
        menu.replaceChildren();
        for (const name of [...presetsOf(sim.airframe), "custom"]) {
            const option = document.createElement("option");
            option.value = option.textContent = name;
            menu.appendChild(option);
        }
        const rotors = $("rotors").tBodies[0];
        rotors.replaceChildren();
        NAMES.sigma.forEach((name, i) => {
            rotors.insertRow().innerHTML = `<td id="rotor-${i + 1}"></td><td id="spin-${i + 1}"></td>` +
                `<td id="sigma-${name}"></td><td id="square-${i + 1}"></td>`;
            $(`rotor-${i + 1}`).textContent = rotorName(i);
            $(`spin-${i + 1}`).textContent = spinName(model.AIRFRAME.spins[i]);
        });
        $("airframe-text").textContent = `${model.AIRFRAME.source}. A preset belongs to one airframe, and the menu ` +
            "offers this one's; choosing another airframe resets the vehicle at hover with its first preset (with the " +
            "parameters as they are, as custom, where it has none), and a preset of another airframe set from a script switches to it.";
        $("legend").textContent = legendText();
        airframeBuiltFor = sim.airframe;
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
        const { pseudo, formula } = allocation();
        if (sim.infeasible.length === 0) return sim.mode === "sigma" ? "" : `feasible: every σ² = (${formula}) ≥ 0`;
        const needs = sim.infeasible.map((r) => `rotor ${rotorName(r - 1)} would need σ² = ${number(sim.squares[r - 1])} (rad/s)² < 0`);
        const meaning = pseudo
            ? `σ² = ${formula} is the pseudo-inverse's allocation (the least-squares σ² that makes u; with ${rotorCount()} rotors others make it too, perhaps with every σ² ≥ 0)`
            : "No real rotor speeds make this u";
        return `infeasible in ${formula}: ${needs.join("; ")}. ${meaning}; the model is driven by u as commanded.`;
    }

    function showControls() {
        if (airframeBuiltFor !== sim.airframe) buildAirframeParts();
        if (commandsBuiltFor !== `${sim.airframe} ${sim.mode}`) buildCommandRows();
        const sigmaMode = sim.mode === "sigma";
        document.querySelector(`input[name=mode][value=${sim.mode}]`).checked = true;
        const ranges = sigmaMode ? null : inputRanges();
        const command = sigmaMode ? sim.sigma : sim.u;
        command.forEach((value, i) => {
            const slider = $(`slider-${i + 1}`), field = $(`command-${i + 1}`);
            const [low, high] = sigmaMode ? sim.sigmaRange : ranges[i];
            slider.min = low; slider.max = high; slider.step = (high - low) / 2000;
            slider.value = value;
            if (document.activeElement !== field) field.value = String(value);
        });
        const feasibility = $("feasibility");
        feasibility.classList.toggle("bad", sim.infeasible.length > 0);
        feasibility.textContent = feasibilityText();
        $("squares-heading").textContent = sigmaMode && allocation().pseudo ? "σ²" : `σ² = (${allocation().formula})`;
        $("airframe").value = sim.airframe;
        $("preset").value = sim.preset;
        $("params-text").textContent = NAMES.p.map((name, i) => `${name} = ${sim.p[i]}`).join(", ") +
            (sim.preset in PRESETS ? ` — ${PRESETS[sim.preset].source}` : "");
        if (document.activeElement !== $("dt")) $("dt").value = String(sim.dt);
        $("play").textContent = playing === null ? "Play" : "Pause";
        $("step").disabled = !!sim.singular;
    }

    function showNumbers() {
        const g = ghost();
        NAMES.x.forEach((name, i) => {
            $(`x-${name}`).textContent = number(sim.x[i]);
            $(`x-${name}`).title = String(sim.x[i]);
            $(`ghost-${name}`).textContent = number(g[i]);
            $(`ghost-${name}`).title = String(g[i]);
        });
        NAMES.u.forEach((name, i) => { $(`u-${name}`).textContent = number(sim.u[i]); });
        NAMES.sigma.forEach((name, i) => {
            const infeasible = sim.infeasible.includes(i + 1);
            $(`sigma-${name}`).textContent = infeasible ? "infeasible" : number(sim.sigma[i]);
            $(`sigma-${name}`).classList.toggle("infeasible", infeasible);
            $(`square-${i + 1}`).textContent = number(sim.squares[i]);
        });
        $("status").textContent = `t = ${sim.t.toFixed(4)} s after ${sim.steps} steps of dt = ${sim.dt} s` + (sim.singular ? ` — ${sim.singular}` : "");
        const apart = Math.hypot(sim.x[0] - g[0], sim.x[1] - g[1], sim.x[2] - g[2]);
        const angles = Math.max(...[6, 7, 8].map((i) => Math.abs(sim.x[i] - g[i]))) * 180 / Math.PI;
        $("apart").textContent = `nonlinear vs linearized: ${number(apart)} m apart, angles up to ${number(angles)}° apart`;
    }

    // ---- plots over time: the states (the vehicle's and, dashed, the ghost's) and the rotor speeds ----

    /** Each plot: its title, unit and traces, each with its name, colour and value at a history entry. */
    function plotSpecs() {
        const states = GROUPS.map(([title, indices, unit]) => ({
            title, unit, traces: indices.map((i, j) => ({
                name: NAMES.x[i], color: COLORS[j], value: (entry) => entry.x[i], ghost: (entry) => entry.ghost[i],
            })),
        }));
        const rotors = {
            title: "rotor speeds σ", unit: "rad/s", traces: NAMES.sigma.map((_, i) => ({
                name: rotorTag(i), color: ROTOR_COLORS[i % ROTOR_COLORS.length], value: (entry) => entry.sigma[i], ghost: null,
            })),
        };
        return [...states, rotors];
    }

    function buildPlots() {
        for (const { title } of plotSpecs()) {
            const canvas = document.createElement("canvas");
            canvas.setAttribute("aria-label", `plot of ${title}`);
            $("plots").appendChild(canvas);
        }
    }

    function drawPlots() {
        const canvases = $("plots").querySelectorAll("canvas");
        plotSpecs().forEach((plot, k) => drawPlot(canvases[k], plot));
    }

    function drawPlot(canvas, { title, unit, traces }) {
        const ratio = window.devicePixelRatio || 1;
        canvas.width = canvas.clientWidth * ratio; canvas.height = canvas.clientHeight * ratio;
        const c = canvas.getContext("2d"), w = canvas.clientWidth, h = canvas.clientHeight;
        c.setTransform(ratio, 0, 0, ratio, 0, 0);
        c.clearRect(0, 0, w, h);
        const history = sim.history, t0 = history[0].t, t1 = Math.max(history[history.length - 1].t, t0 + sim.dt);
        let low = Infinity, high = -Infinity;
        for (const entry of history) {
            for (const trace of traces) {
                for (const value of [trace.value(entry), trace.ghost ? trace.ghost(entry) : NaN]) {
                    if (Number.isFinite(value)) { low = Math.min(low, value); high = Math.max(high, value); }
                }
            }
        }
        if (!(high > low)) { low -= 1e-3; high += 1e-3; }
        const left = 52, right = w - 6, top = 18, bottom = h - 18;
        const X = (t) => left + (t - t0) / (t1 - t0) * (right - left);
        const Y = (v) => bottom - (v - low) / (high - low) * (bottom - top);
        c.font = "11px system-ui, sans-serif"; c.fillStyle = "#1d232b";
        c.fillText(`${title} (${unit})`, left, 12);
        let legend = left + c.measureText(`${title} (${unit})`).width + 12;
        c.fillStyle = "#4a5360";
        c.fillText(number(high), 2, top + 4); c.fillText(number(low), 2, bottom);
        c.fillText(`${t0.toFixed(2)} s`, left, h - 4); c.fillText(`${t1.toFixed(2)} s`, right - 40, h - 4);
        c.strokeStyle = "#d6dae0"; c.strokeRect(left, top, right - left, bottom - top);
        for (const trace of traces) {
            for (const [value, dash] of [[trace.value, []], [trace.ghost, [4, 3]]]) {
                if (!value) continue;
                c.beginPath(); c.setLineDash(dash); c.strokeStyle = trace.color; c.globalAlpha = dash.length === 0 ? 1 : 0.7;
                history.forEach((entry, n) => (n === 0 ? c.moveTo : c.lineTo).call(c, X(entry.t), Y(value(entry))));
                c.stroke();
            }
            c.setLineDash([]); c.globalAlpha = 1; c.fillStyle = trace.color;
            c.fillText(trace.name, legend, 12);
            legend += c.measureText(trace.name).width + 10;
        }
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
        // What the scene was built for (the model, the arm length) and its parts.
        let builtFor = null, l = null, vehicle = null, shadow = null, grid = null, trails = [];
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

        function label(text, x, y, z) {
            const canvas = document.createElement("canvas");
            canvas.width = canvas.height = 64;
            const c = canvas.getContext("2d");
            c.fillStyle = "#ffffff"; c.beginPath(); c.arc(32, 32, 30, 0, 2 * Math.PI); c.fill();
            c.fillStyle = "#1d232b"; c.font = `bold ${text.length > 1 ? 28 : 40}px system-ui, sans-serif`;
            c.textAlign = "center"; c.textBaseline = "middle";
            c.fillText(text, 32, 34);
            const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: new THREE.CanvasTexture(canvas), depthTest: false }));
            sprite.scale.set(0.45 * l, 0.45 * l, 1);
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

        /** The ground (z = 0), lines one arm length apart around the vehicle, in short segments: some
         * renderers drop a line that reaches behind the camera whole. */
        function ground() {
            const points = [], reach = 16;
            for (let k = -reach; k <= reach; ++k) {
                for (let n = -reach; n < reach; ++n) {
                    points.push(k * l, 0, n * l, k * l, 0, (n + 1) * l, n * l, 0, k * l, (n + 1) * l, 0, k * l);
                }
            }
            const geometry = new THREE.BufferGeometry();
            geometry.setAttribute("position", new THREE.Float32BufferAttribute(points, 3));
            return new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color: 0xc3c9d2 }));
        }

        /** (Re)build the vehicle: the airframe's rotors at the scale of the current arm length. */
        function build() {
            for (const object of [vehicle, shadow, ...trails]) if (object) world.remove(object);
            if (grid) scene.remove(grid);
            l = sim.p[2];
            shadow = body(true); vehicle = body(false);
            world.add(shadow); world.add(vehicle);
            trails = [trail("#39424e", false), trail("#9aa3ad", true)];
            grid = ground();
            scene.add(grid);
            camera.near = l / 50; camera.far = 4000 * l; camera.updateProjectionMatrix();
            const x = sim.x;
            controls.target.set(x[0], -x[2], x[1]);
            camera.position.set(x[0] - 8 * l, -x[2] + 5 * l, x[1] + 6 * l);
            controls.update();
            builtFor = model;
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
                sim.history.forEach((entry, n) => positions.setXYZ(n, entry[key][0], entry[key][1], entry[key][2]));
                positions.needsUpdate = true;
                line.geometry.setDrawRange(0, sim.history.length);
                if (key === "ghost") line.computeLineDistances();
            });
            // Follow the vehicle: move the camera with the point it looks at.
            const target = new THREE.Vector3(x[0], -x[2], x[1]);
            if (Number.isFinite(x[0] + x[1])) grid.position.set(Math.round(x[0] / l) * l, 0, Math.round(x[1] / l) * l);
            if (target.toArray().every(Number.isFinite)) {
                camera.position.add(target.clone().sub(controls.target));
                controls.target.copy(target);
            }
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
        return { kind: "webgl", draw, drawn, canvas: renderer.domElement };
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
        let last = { arms: 0, rotors: [] };

        function draw() {
            const ratio = window.devicePixelRatio || 1, w = canvas.clientWidth, h = canvas.clientHeight;
            canvas.width = w * ratio; canvas.height = h * ratio;
            const c = canvas.getContext("2d");
            c.setTransform(ratio, 0, 0, ratio, 0, 0);
            c.fillStyle = "#eef1f5"; c.fillRect(0, 0, w, h);
            const l = sim.p[2], x = sim.x, g = ghost(), scale = Math.min(w, h) / (7 * l);
            const centre = [x[0], x[1], x[2]].map((v) => (Number.isFinite(v) ? v : 0));
            const screen = (point) => {
                const d = [point[0] - centre[0], point[1] - centre[1], point[2] - centre[2]];
                return [w / 2 + scale * dot(d, right), h / 2 - scale * dot(d, up)];
            };
            const line = (points, color, width = 1, dash = []) => {
                c.beginPath(); c.strokeStyle = color; c.lineWidth = width; c.setLineDash(dash);
                points.forEach((point, n) => (n === 0 ? c.moveTo : c.lineTo).apply(c, screen(point)));
                c.stroke(); c.setLineDash([]);
            };
            // The ground grid (z = 0), one arm length apart, around the vehicle.
            const step = l, reach = 12 * l, gx = Math.round(centre[0] / step) * step, gy = Math.round(centre[1] / step) * step;
            for (let k = -12; k <= 12; ++k) {
                line([[gx + k * step, gy - reach, 0], [gx + k * step, gy + reach, 0]], "#d6dae0");
                line([[gx - reach, gy + k * step, 0], [gx + reach, gy + k * step, 0]], "#d6dae0");
            }
            line(sim.history.map((entry) => entry.ghost.slice(0, 3)), "#9aa3ad", 1, [4, 3]);
            line(sim.history.map((entry) => entry.x.slice(0, 3)), "#39424e", 1);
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
        return { kind: "2d", draw, drawn: () => last, canvas };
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
    buildPlots();
    view = makeView();
    changed();
    redraw();
    window.addEventListener("resize", () => changed());

    window.explorer = {
        setAirframe, setRotorSpeeds, setInputs, setParams, reset, step, state, play, pause, drawing,
        airframes: () => config.models.slice(),
        params: () => sim.p.slice(),
        dt: (value) => (value === undefined ? sim.dt : setDt(value).dt),
        redraw: () => { redraw(); return state(); },
    };
})();
