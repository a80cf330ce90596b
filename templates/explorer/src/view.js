// The view the page draws the vehicle in: 3D where it can, else 2D, and says so.

import { $ } from "./page.js";
import { View2D } from "./view2d.js";
import { View3D } from "./view3d.js";

/** The 3D view where the browser has WebGL (and ?view=2d does not ask for 2D), else the 2D one. */
export function makeView(simulation) {
    const forced = new URLSearchParams(window.location.search).get("view") === "2d";
    const probe = document.createElement("canvas");
    const webgl = !forced && typeof THREE !== "undefined" && !!(probe.getContext("webgl2") || probe.getContext("webgl"));
    if (webgl) {
        try { return View3D($("view3d"), simulation); } catch (error) { console.warn("WebGL view failed:", error); }
    }
    $("view-message").hidden = false;
    $("view-message").textContent = forced ? "2D view (asked for with ?view=2d)."
        : "This browser offers no WebGL: the vehicle is drawn in a 2D projection instead.";
    return View2D($("view2d"), simulation);
}
