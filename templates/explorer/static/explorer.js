/*
 * The dynamics explorer of notes 1.6: rotor speeds (or inputs) in, one RK4 step of the generated
 * model at a time, the vehicle drawn in 3D beside a ghost of the model linearized about hover.
 * Everything the buttons do goes through `window.explorer`, which scripts and tests use too.
 *
 * An ordinary script, the same for every model: the explorer target copies it as it is from
 * templates/explorer/static/explorer.js into generated/explorer/ (edit it there, then run
 * `make generate`). It reads the model from the two scripts the page loads before it:
 * explorer-config.js (generated: which global holds the model, the parameter presets) and the
 * model's own script (its names, units and functions, and its singularity and parameter rules).
 */
(function () {
    "use strict";

    const config = window.explorerConfig;
    const model = window[config.model];
    const NAMES = model.NAMES;
    const UNITS = model.UNITS;
    // The shipped parameter presets (src/quadgen/presets/): p in the model's order, the rotor-speed range.
    const PRESETS = config.presets;
    const START = Object.keys(PRESETS)[0];  // the preset the page opens with: the first by name
    const HISTORY = 4000;  // states kept for the plots and the trails
    const COLORS = ["#d62728", "#2ca02c", "#1f77b4"];
    const GROUPS = [["position q", [0, 1, 2], "m"], ["velocity v", [3, 4, 5], "m/s"],
                    ["Euler angles θ", [6, 7, 8], "rad"], ["body rates w", [9, 10, 11], "rad/s"]];
    const LABELS = {
        q1: "q1", q2: "q2", q3: "q3", v1: "v1", v2: "v2", v3: "v3", theta1: "θ1 yaw", theta2: "θ2 pitch",
        theta3: "θ3 roll", w1: "w1", w2: "w2", w3: "w3",
    };

    // ---- the simulation: the vehicle, its linear ghost, the command ----

    const sim = {
        preset: START, p: PRESETS[START].p.slice(), sigmaRange: PRESETS[START].sigma.slice(),
        dt: 0.01, mode: "sigma", sigma: [0, 0, 0, 0], u: [0, 0, 0, 0], squares: [0, 0, 0, 0], infeasible: [],
        x0: new Array(NAMES.x.length).fill(0), x: null, t: 0, steps: 0, singular: null,
        xStar: null, uStar: null, A: null, B: null, dx: null, history: [],
    };

    function matvec(M, v) {
        return M.map((row) => row.reduce((sum, entry, j) => sum + entry * v[j], 0));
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
        sim.history.push({ t: sim.t, x: sim.x.slice(), ghost: ghost() });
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
        const speeds = vector(sigma, 4, "setRotorSpeeds");
        if (speeds.some((s) => s < 0)) throw new RangeError(`setRotorSpeeds: rotor speeds must be >= 0, got ${speeds}`);
        sim.mode = "sigma";
        sim.sigma = speeds;
        sim.u = model.inputs_from_rotor_speeds(speeds, sim.p);
        sim.squares = speeds.map((s) => s * s);
        sim.infeasible = [];
        return changed();
    }

    /** u as commanded drives the model; where no real rotor speeds produce it, it is flagged. */
    function setInputs(u) {
        sim.mode = "u";
        sim.u = vector(u, 4, "setInputs");
        sim.squares = model.rotor_speed_squares_from_inputs(sim.u, sim.p);
        sim.infeasible = model.infeasible(sim.squares).map((i) => i + 1);
        sim.sigma = sim.squares.map((square) => Math.sqrt(Math.max(square, 0)));
        return changed();
    }

    function hoverSigma() {
        return model.rotor_speeds_from_inputs(model.hover_input(sim.p), sim.p);
    }

    /** A preset's name, p as 8 numbers in the notes' order, or an object of them by name. */
    function setParams(p) {
        let values, name = "custom", range = null;
        if (typeof p === "string") {
            if (!(p in PRESETS)) throw new RangeError(`setParams: no preset ${JSON.stringify(p)}; presets: ${Object.keys(PRESETS).join(", ")}`);
            values = PRESETS[p].p.slice(); name = p; range = PRESETS[p].sigma.slice();
        } else if (Array.isArray(p) || ArrayBuffer.isView(p)) {
            values = vector(p, NAMES.p.length, "setParams");
        } else {
            values = NAMES.p.map((key) => (key in p ? Number(p[key]) : sim.p[NAMES.p.indexOf(key)]));
        }
        const problem = model.invalidParameter(values);
        if (problem) throw new RangeError(`setParams: ${problem}`);
        sim.p = values; sim.preset = name;
        sim.sigmaRange = range || [0, 3 * hoverSigma()[0]];
        if (sim.sigmaRange[1] === null) sim.sigmaRange[1] = 3 * hoverSigma()[0];
        linearize();
        return sim.mode === "sigma" ? setRotorSpeeds(sim.sigma) : setInputs(sim.u);
    }

    function setDt(dt) {
        const value = Number(dt);
        if (!(Number.isFinite(value) && value > 0)) throw new RangeError(`dt: must be a finite number > 0, got ${dt}`);
        sim.dt = value;
        return changed();
    }

    function state() {
        return {
            t: sim.t, steps: sim.steps, x: sim.x.slice(), ghost: ghost(), u: sim.u.slice(), sigma: sim.sigma.slice(),
            sigmaSquared: sim.squares.slice(), infeasible: sim.infeasible.slice(), mode: sim.mode, dt: sim.dt,
            params: sim.p.slice(), preset: sim.preset, singular: sim.singular, playing: playing !== null,
            linearization: { x: sim.xStar.slice(), u: sim.uStar.slice() }, view: view ? view.kind : null,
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

    function inputRange(i) {
        const [kf, km, l] = [sim.p[3], sim.p[4], sim.p[2]], top = sim.sigmaRange[1] * sim.sigmaRange[1];
        return [[-l * kf * top, l * kf * top], [-l * kf * top, l * kf * top], [-2 * km * top, 2 * km * top], [0, 4 * kf * top]][i];
    }

    function buildControls() {
        const commands = $("commands");
        for (let i = 0; i < 4; ++i) {
            const row = document.createElement("div");
            row.className = "command";
            row.innerHTML = `<label for="command-${i + 1}" id="label-${i + 1}"></label>` +
                `<input type="range" id="slider-${i + 1}" aria-label="slider ${i + 1}">` +
                `<input type="number" id="command-${i + 1}" step="any">` +
                `<span class="derived" id="derived-${i + 1}"></span>`;
            commands.appendChild(row);
            const commit = (value) => {
                const command = (sim.mode === "sigma" ? sim.sigma : sim.u).slice();
                command[i] = value;
                try { sim.mode === "sigma" ? setRotorSpeeds(command) : setInputs(command); } catch (error) { changed(); }
            };
            $(`slider-${i + 1}`).addEventListener("input", (event) => commit(Number(event.target.value)));
            $(`command-${i + 1}`).addEventListener("change", (event) => commit(Number(event.target.value)));
        }
        for (const radio of document.querySelectorAll("input[name=mode]")) {
            radio.addEventListener("change", () => (radio.value === "sigma" ? setRotorSpeeds(sim.sigma) : setInputs(sim.u)));
        }
        for (const name of [...Object.keys(PRESETS), "custom"]) {
            const option = document.createElement("option");
            option.value = option.textContent = name;
            $("preset").appendChild(option);
        }
        $("preset").addEventListener("change", (event) => {
            if (event.target.value === "custom") return changed();
            setParams(event.target.value);
            setRotorSpeeds(hoverSigma());
            reset();
        });
        $("hover").addEventListener("click", () => (sim.mode === "sigma" ? setRotorSpeeds(hoverSigma()) : setInputs(model.hover_input(sim.p))));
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
        for (let i = 0; i < 4; ++i) {
            inputs.insertRow().innerHTML = `<td>${i + 1} · ${NAMES.u[i]} (${UNITS.u[i]})</td><td id="u-${NAMES.u[i]}"></td>` +
                `<td id="sigma-${NAMES.sigma[i]}"></td><td id="square-${i + 1}"></td>`;
        }
    }

    function showControls() {
        const sigmaMode = sim.mode === "sigma";
        document.querySelector(`input[name=mode][value=${sim.mode}]`).checked = true;
        for (let i = 0; i < 4; ++i) {
            const slider = $(`slider-${i + 1}`), field = $(`command-${i + 1}`);
            const [low, high] = sigmaMode ? sim.sigmaRange : inputRange(i);
            const value = sigmaMode ? sim.sigma[i] : sim.u[i];
            slider.min = low; slider.max = high; slider.step = (high - low) / 2000;
            slider.value = value;
            if (document.activeElement !== field) field.value = String(value);
            $(`label-${i + 1}`).textContent = sigmaMode ? `σ${i + 1} (rad/s)` : `${NAMES.u[i]} (${UNITS.u[i]})`;
            const derived = $(`derived-${i + 1}`);
            derived.textContent = sigmaMode ? `${NAMES.u[i]} = ${number(sim.u[i])}` :
                sim.infeasible.includes(i + 1) ? `σ${i + 1}: infeasible` : `σ${i + 1} = ${number(sim.sigma[i])}`;
            derived.classList.toggle("infeasible", sim.infeasible.includes(i + 1));
        }
        const feasibility = $("feasibility");
        feasibility.classList.toggle("bad", sim.infeasible.length > 0);
        feasibility.textContent = sim.infeasible.length === 0 ? (sigmaMode ? "" : "feasible: every σ² = (W⁻¹u) ≥ 0") :
            "infeasible: " + sim.infeasible.map((r) => `rotor ${r} would need σ² = ${number(sim.squares[r - 1])} (rad/s)² < 0`).join("; ") +
            ". No real rotor speeds make this u; the model is driven by u as commanded.";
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
        for (let i = 0; i < 4; ++i) {
            $(`u-${NAMES.u[i]}`).textContent = number(sim.u[i]);
            $(`sigma-${NAMES.sigma[i]}`).textContent = sim.infeasible.includes(i + 1) ? "infeasible" : number(sim.sigma[i]);
            $(`sigma-${NAMES.sigma[i]}`).classList.toggle("infeasible", sim.infeasible.includes(i + 1));
            $(`square-${i + 1}`).textContent = number(sim.squares[i]);
        }
        $("status").textContent = `t = ${sim.t.toFixed(4)} s after ${sim.steps} steps of dt = ${sim.dt} s` + (sim.singular ? ` — ${sim.singular}` : "");
        const apart = Math.hypot(sim.x[0] - g[0], sim.x[1] - g[1], sim.x[2] - g[2]);
        const angles = Math.max(...[6, 7, 8].map((i) => Math.abs(sim.x[i] - g[i]))) * 180 / Math.PI;
        $("apart").textContent = `nonlinear vs linearized: ${number(apart)} m apart, angles up to ${number(angles)}° apart`;
    }

    // ---- plots of the states over time ----

    function buildPlots() {
        for (const [title] of GROUPS) {
            const canvas = document.createElement("canvas");
            canvas.setAttribute("aria-label", `plot of ${title}`);
            $("plots").appendChild(canvas);
        }
    }

    function drawPlots() {
        const canvases = $("plots").querySelectorAll("canvas");
        GROUPS.forEach(([title, indices, unit], k) => {
            const canvas = canvases[k], ratio = window.devicePixelRatio || 1;
            canvas.width = canvas.clientWidth * ratio; canvas.height = canvas.clientHeight * ratio;
            const c = canvas.getContext("2d"), w = canvas.clientWidth, h = canvas.clientHeight;
            c.setTransform(ratio, 0, 0, ratio, 0, 0);
            c.clearRect(0, 0, w, h);
            const history = sim.history, t0 = history[0].t, t1 = Math.max(history[history.length - 1].t, t0 + sim.dt);
            let low = Infinity, high = -Infinity;
            for (const entry of history) {
                for (const i of indices) {
                    for (const value of [entry.x[i], entry.ghost[i]]) {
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
            const legend = c.measureText(`${title} (${unit})`).width;
            c.fillStyle = "#4a5360";
            c.fillText(number(high), 2, top + 4); c.fillText(number(low), 2, bottom);
            c.fillText(`${t0.toFixed(2)} s`, left, h - 4); c.fillText(`${t1.toFixed(2)} s`, right - 40, h - 4);
            c.strokeStyle = "#d6dae0"; c.strokeRect(left, top, right - left, bottom - top);
            indices.forEach((i, j) => {
                for (const [key, dash] of [["x", []], ["ghost", [4, 3]]]) {
                    c.beginPath(); c.setLineDash(dash); c.strokeStyle = COLORS[j]; c.globalAlpha = key === "x" ? 1 : 0.7;
                    history.forEach((entry, n) => (n === 0 ? c.moveTo : c.lineTo).call(c, X(entry.t), Y(entry[key][i])));
                    c.stroke();
                }
                c.setLineDash([]); c.globalAlpha = 1; c.fillStyle = COLORS[j];
                c.fillText(NAMES.x[i], left + legend + 12 + 52 * j, 12);
            });
        });
    }

    // ---- the vehicle's geometry, shared by both views (world frame: z down, notes 1.4) ----

    /** R01 = Rz(θ1) Ry(θ2) Rx(θ3): body vectors to the world. */
    function rotation(theta1, theta2, theta3) {
        const [c1, s1, c2, s2, c3, s3] = [Math.cos(theta1), Math.sin(theta1), Math.cos(theta2), Math.sin(theta2), Math.cos(theta3), Math.sin(theta3)];
        return [[c1 * c2, c1 * s2 * s3 - s1 * c3, c1 * s2 * c3 + s1 * s3],
                [s1 * c2, s1 * s2 * s3 + c1 * c3, s1 * s2 * c3 - c1 * s3],
                [-s2, c2 * s3, c2 * c3]];
    }
    // The plus layout: rotor 1 at +x, 2 at +y, 3 at −x, 4 at −y (body frame).
    const ROTORS = [[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]];

    /** Each rotor's thrust as an arrow length in arm lengths: the hover thrust m g / 4 is one. */
    function thrustLengths() {
        const [m, g, , kf] = sim.p;
        return sim.squares.map((square) => kf * square / (m * g / 4 || 1));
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
        let l = null, vehicle = null, shadow = null, grid = null, arrows = [], trails = [];

        function body(ghostly) {
            const group = new THREE.Group();
            group.matrixAutoUpdate = false;
            const material = (color) => new THREE.MeshLambertMaterial({ color, transparent: ghostly, opacity: ghostly ? 0.35 : 1 });
            const arm = new THREE.CylinderGeometry(l / 22, l / 22, 2 * l, 12);
            for (const turn of [[0, 0, Math.PI / 2], [0, 0, 0]]) {
                const mesh = new THREE.Mesh(arm, material(ghostly ? 0x9aa3ad : 0x39424e));
                mesh.rotation.set(...turn);
                group.add(mesh);
            }
            group.add(new THREE.Mesh(new THREE.SphereGeometry(l / 6, 16, 12), material(ghostly ? 0x9aa3ad : 0x39424e)));
            ROTORS.forEach(([a, b], i) => {
                const disc = new THREE.Mesh(new THREE.CylinderGeometry(0.42 * l, 0.42 * l, l / 40, 32),
                    material(ghostly ? 0xb8c0cc : i % 2 === 0 ? 0xe69138 : 0x3d85c6));
                disc.rotation.x = Math.PI / 2;  // the cylinder's axis along body z
                disc.position.set(a * l, b * l, -l / 12);
                group.add(disc);
                // The number beside its rotor, off the arm, so that the body axes stay in sight.
                if (!ghostly) group.add(label(String(i + 1), (a - 0.5 * b) * 1.45 * l, (b + 0.5 * a) * 1.45 * l, -l / 6));
            });
            if (!ghostly) {
                [[1, 0, 0, 0xd62728], [0, 1, 0, 0x2ca02c], [0, 0, 1, 0x1f77b4]].forEach(([a, b, c, color]) => {
                    group.add(new THREE.ArrowHelper(new THREE.Vector3(a, b, c), new THREE.Vector3(0, 0, 0), 2 * l, color, 0.3 * l, 0.15 * l));
                });
                arrows = ROTORS.map(([a, b]) => {
                    const arrow = new THREE.ArrowHelper(new THREE.Vector3(0, 0, -1), new THREE.Vector3(a * l, b * l, -l / 12), l, 0x7b3fb0, 0.2 * l, 0.1 * l);
                    group.add(arrow);
                    return arrow;
                });
            }
            return group;
        }

        function label(text, x, y, z) {
            const canvas = document.createElement("canvas");
            canvas.width = canvas.height = 64;
            const c = canvas.getContext("2d");
            c.fillStyle = "#ffffff"; c.beginPath(); c.arc(32, 32, 28, 0, 2 * Math.PI); c.fill();
            c.fillStyle = "#1d232b"; c.font = "bold 40px system-ui, sans-serif"; c.textAlign = "center"; c.textBaseline = "middle";
            c.fillText(text, 32, 34);
            const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: new THREE.CanvasTexture(canvas), depthTest: false }));
            sprite.scale.set(0.45 * l, 0.45 * l, 1);
            sprite.position.set(x, y, z);
            return sprite;
        }

        function trail(color, dashed) {
            const geometry = new THREE.BufferGeometry();
            geometry.setAttribute("position", new THREE.Float32BufferAttribute(new Float32Array(3 * HISTORY), 3));
            const line = new THREE.Line(geometry, dashed ? new THREE.LineDashedMaterial({ color, dashSize: l / 2, gapSize: l / 3 })
                : new THREE.LineBasicMaterial({ color }));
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

        /** (Re)build the vehicle at the scale of the current arm length. */
        function build() {
            for (const object of [vehicle, shadow, ...trails]) if (object) world.remove(object);
            if (grid) scene.remove(grid);
            l = sim.p[2];
            vehicle = body(false); shadow = body(true);
            world.add(shadow); world.add(vehicle);
            trails = [trail(0x39424e, false), trail(0x9aa3ad, true)];
            grid = ground();
            scene.add(grid);
            camera.near = l / 50; camera.far = 4000 * l; camera.updateProjectionMatrix();
            const x = sim.x;
            controls.target.set(x[0], -x[2], x[1]);
            camera.position.set(x[0] - 8 * l, -x[2] + 5 * l, x[1] + 6 * l);
            controls.update();
        }

        function place(group, x) {
            const R = rotation(x[6], x[7], x[8]);
            group.matrix.set(R[0][0], R[0][1], R[0][2], x[0], R[1][0], R[1][1], R[1][2], x[1], R[2][0], R[2][1], R[2][2], x[2], 0, 0, 0, 1);
            group.matrixWorldNeedsUpdate = true;
        }

        function draw() {
            if (l !== sim.p[2]) build();
            const width = container.clientWidth, height = container.clientHeight;
            renderer.setSize(width, height, false);
            renderer.domElement.style.width = "100%"; renderer.domElement.style.height = "100%";
            camera.aspect = width / Math.max(height, 1); camera.updateProjectionMatrix();
            const x = sim.x, g = ghost();
            place(vehicle, x); place(shadow, g);
            thrustLengths().forEach((length, i) => {
                arrows[i].visible = length !== 0 && Number.isFinite(length);
                arrows[i].setDirection(new THREE.Vector3(0, 0, length >= 0 ? -1 : 1));
                arrows[i].setColor(length >= 0 ? 0x7b3fb0 : 0xb3261e);
                arrows[i].setLength(Math.max(Math.abs(length) * l, 1e-9), Math.min(0.2 * l, Math.abs(length) * l * 0.5), 0.1 * l);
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

        controls.addEventListener("change", () => renderer.render(scene, camera));
        return { kind: "webgl", draw, canvas: renderer.domElement };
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
            for (const [state, ghostly] of [[g, true], [x, false]]) {
                const R = rotation(state[6], state[7], state[8]);
                const at = (b) => [0, 1, 2].map((i) => state[i] + l * (R[i][0] * b[0] + R[i][1] * b[1] + R[i][2] * b[2]));
                line([at([1, 0, 0]), at([-1, 0, 0])], ghostly ? "#b8c0cc" : "#39424e", 3);
                line([at([0, 1, 0]), at([0, -1, 0])], ghostly ? "#b8c0cc" : "#39424e", 3);
                ROTORS.forEach(([a, b], i) => {
                    const ring = Array.from({ length: 25 }, (_, n) => at([a + 0.42 * Math.cos(n * Math.PI / 12), b + 0.42 * Math.sin(n * Math.PI / 12), -1 / 12]));
                    line(ring, ghostly ? "#b8c0cc" : i % 2 === 0 ? "#e69138" : "#3d85c6", 2);
                    if (ghostly) return;
                    const length = thrustLengths()[i];
                    if (length !== 0 && Number.isFinite(length)) line([at([a, b, -1 / 12]), at([a, b, -1 / 12 - length])], length > 0 ? "#7b3fb0" : "#b3261e", 2);
                    const [sx, sy] = screen(at([(a - 0.5 * b) * 1.45, (b + 0.5 * a) * 1.45, -1 / 6]));
                    c.fillStyle = "#1d232b"; c.font = "bold 14px system-ui, sans-serif"; c.textAlign = "center"; c.textBaseline = "middle";
                    c.fillText(String(i + 1), sx, sy);
                });
                if (!ghostly) {
                    [[1, 0, 0], [0, 1, 0], [0, 0, 1]].forEach((axis, i) => line([at([0, 0, 0]), at(axis.map((v) => 2 * v))], COLORS[i], 2));
                }
            }
        }
        return { kind: "2d", draw, canvas };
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

    buildControls();
    buildPlots();
    reset();
    setRotorSpeeds(hoverSigma());
    view = makeView();
    changed();
    redraw();
    window.addEventListener("resize", () => changed());

    window.explorer = {
        setRotorSpeeds, setInputs, setParams, reset, step, state, play, pause,
        params: () => sim.p.slice(),
        dt: (value) => (value === undefined ? sim.dt : setDt(value).dt),
        redraw: () => { redraw(); return state(); },
    };
})();
