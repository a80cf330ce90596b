// What the explorer's modules are tested with under Node: the committed models' scripts and the
// page's configuration (generated/), the shared algorithms, and the reference numbers the pytest
// suite computes with quadgen's Python (tests/test_explorer_modules.py passes their file in
// QUADGEN_REFERENCE; run alone, the tests that need them are skipped).
import { createRequire } from "node:module";
import { readFileSync } from "node:fs";
import { fileURLToPath } from "node:url";

import { createSimulation } from "../../templates/explorer/src/simulation.js";

const require = createRequire(import.meta.url);
const ROOT = fileURLToPath(new URL("../../", import.meta.url));

export const algorithms = require(`${ROOT}generated/javascript/algorithms.js`);
require(`${ROOT}generated/explorer/explorer-config.js`);
export const config = globalThis.explorerConfig;
export const models = Object.fromEntries(config.models.map((name) => [name, require(`${ROOT}generated/javascript/${name}.js`)]));

const file = process.env.QUADGEN_REFERENCE;
export const reference = file ? JSON.parse(readFileSync(file, "utf8")) : null;
export const needsReference = reference ? {} : { skip: "needs QUADGEN_REFERENCE (run through tests/test_explorer_modules.py)" };

/** The largest |a − b| over (nested) arrays of numbers, relative to `scale`. */
export function apart(a, b, scale = 1) {
    if (Array.isArray(a)) return Math.max(...a.map((value, i) => apart(value, b[i], scale)));
    return Math.abs(a - b) / scale;
}

export const largest = (values) => Math.max(...values.flat(Infinity).map(Math.abs));

/** The page's simulation with no page: no clock, no view; `changed()` returns the vehicle's state. */
export function pageless() {
    let simulation = null;
    simulation = createSimulation({
        models, config, algorithms,
        hooks: { changed: () => simulation.state(), playing: () => false, pause: () => {}, resetClock: () => {}, resetView: () => {} },
    });
    return simulation;
}
