// What the command's sliders span.

// The sliders span the hover speed ± this fraction (within the rotor-speed range), so that one of
// their 2000 steps is a nudge (0.3 rad/s on a Crazyflie, not 1.3): any other value is typed.
const SLIDER_REACH = 0.2;

/** The σ sliders' range: hover ± SLIDER_REACH within the rotor-speed range (the whole range where
 * the hover speed lies outside it). */
export function sliderRange(simulation) {
    const [low, high] = simulation.sim.sigmaRange, hover = simulation.hoverSigma()[0];
    const near = [Math.max(low, (1 - SLIDER_REACH) * hover), Math.min(high, (1 + SLIDER_REACH) * hover)];
    return near[1] > near[0] ? near : [low, Number.isFinite(high) ? high : 3 * hover];
}

/** The range of each u_i that rotor speeds within the slider range make (u = W σ²). */
export function inputRanges(simulation) {
    const [low, high] = sliderRange(simulation).map((s) => s * s);
    return simulation.mixer().map((row) => row.reduce(([least, most], w) => [least + w * (w > 0 ? low : high), most + w * (w > 0 ? high : low)], [0, 0]));
}
