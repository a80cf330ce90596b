// Plotting a history over time, with no page: traces decimated to the plot's columns, round ticks.

// Pixels per column of a decimated trace: each column draws one or two points.
export const COLUMN = 2;

/** A plot's lines decimated to its columns, in one pass over the history: per line and column
 * the lowest and highest value and where in the history each was, so that a redraw costs the
 * plot's width, not the history's length, and no peak is lost. `offsets`: where in a row each
 * line's value is (NaN, such as the last row's u, is none). With each line's range. */
export function decimated(history, offsets, t0, t1, columns) {
    const made = offsets.map(() => ({
        low: new Float64Array(columns).fill(Infinity), high: new Float64Array(columns).fill(-Infinity),
        lowAt: new Int32Array(columns), highAt: new Int32Array(columns), least: Infinity, most: -Infinity,
    }));
    const data = history.data, perSecond = columns / (t1 - t0);
    for (let n = 0, base = 0; n < history.length; ++n, base += history.row.width) {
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
export function tracePath(c, line, X, Y, t0, t1) {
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
export function ticks(low, high, count) {
    const raw = (high - low) / count, power = 10 ** Math.floor(Math.log10(raw));
    const spacing = [1, 2, 5, 10].map((k) => k * power).find((s) => s >= raw);
    const values = [];
    for (let v = Math.ceil(low / spacing) * spacing; v <= high + spacing * 1e-9; v += spacing) values.push(Math.abs(v) < spacing * 1e-9 ? 0 : v);
    return { values, spacing };
}

/** A tick's label with as many decimals as the spacing needs. */
export function tickLabel(value, spacing) {
    const decimals = Math.max(0, -Math.floor(Math.log10(spacing) + 1e-9));
    return decimals > 5 || Math.abs(value) >= 1e6 ? value.toExponential(2) : value.toFixed(decimals);
}
