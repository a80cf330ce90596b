// The page's link: its settings written and read back fly the same run.
import assert from "node:assert/strict";
import { test } from "node:test";

import { createLink } from "../../templates/explorer/src/link.js";
import { pageless } from "./support.mjs";

/** A page's simulation and link, with a clock that only keeps its speed. */
function page() {
    const simulation = pageless();
    let speed = 1;
    const clock = { speed: () => speed, setSpeed: (text) => { speed = Number(text); } };
    const link = createLink({ simulation, clock, view: () => null });
    simulation.setAirframe("plus");
    return { simulation, link, clock };
}

test("a link's settings read back into another page fly the same run", () => {
    const first = page();
    first.simulation.setAirframe("hexa");
    first.simulation.setParams({ m: 1.7 });
    first.simulation.setDt(0.005);
    first.simulation.setLoop("closed");
    first.simulation.setSetpoint({ q: [1, 2, -3], yaw: 0.5 });
    first.simulation.reset([0, 0, 0, 0, 0, 0, 0.1, 0, 0, 0, 0, 0]);
    first.clock.setSpeed("2.5");
    first.simulation.step(40);
    const href = first.link.link("file:///explorer/index.html?view=2d");
    const url = new URL(href);
    assert.equal(url.searchParams.get("view"), "2d");
    assert.equal(url.searchParams.get("steps"), "40");

    const second = page();
    assert.deepEqual(second.link.readLink(url.search), []);
    assert.deepEqual(second.simulation.state(), first.simulation.state());
    assert.equal(second.clock.speed(), 2.5);
    assert.deepEqual(second.link.linkSettings(), first.link.linkSettings());
});

test("what a link asks and the page refuses is listed, and left as it was", () => {
    const { simulation, link } = page();
    const before = simulation.state();
    const refused = link.readLink("?dt=-1&sigma=1,2&colour=red");
    assert.deepEqual(refused, ['"colour": not a setting of this page', "dt: dt: must be a finite number > 0, got -1",
                               "sigma: sigma: expected 4 numbers separated by commas, got 2"]);
    assert.deepEqual(simulation.state(), before);
});

test("the CSV has a row per state kept: t, the states, the input held", () => {
    const { simulation, link } = page();
    simulation.step(3);
    const rows = link.exportCSV().trim().split("\n");
    assert.equal(rows[0], ["t", ...simulation.model().NAMES.x, ...simulation.model().NAMES.u].join(","));
    assert.equal(rows.length, 5);
    assert.ok(rows[4].endsWith(",nan,nan,nan,nan"));
});
