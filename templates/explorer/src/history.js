// The states kept for the plots, the trails and the export.

// States kept; when full, the oldest HISTORY_DROP go at once (one splice now and then instead of a
// shift every step).
export const HISTORY = 20000, HISTORY_DROP = 1000;
// The most rotors a row has room for (and the page draws).
export const MOST_ROTORS = 8;

/** Where a history row holds each quantity for a model of `states` states and `inputs` inputs:
 * t, x, the ghost, σ (up to MOST_ROTORS), u and whether a rotor was saturated. */
export function rowLayout(states, inputs) {
    const ghost = 1 + states, sigma = ghost + states, u = sigma + MOST_ROTORS, saturated = u + inputs;
    return { t: 0, x: 1, ghost, sigma, u, saturated, width: saturated + 1 };
}

/** The states kept, as rows of one Float64Array (`row`'s layout, see rowLayout), so that the plots
 * read them fast: the u of a row (the input held from its state to the next, as `quadgen simulate`'s
 * CSV has it) and its saturation are NaN until the next step fills them in. When full, the oldest
 * HISTORY_DROP rows go at once. */
export class History {
    constructor(row) {
        this.row = row;
        this.data = new Float64Array(HISTORY * row.width);
        this.length = 0;
    }

    push(t, x, g, sigma) {
        const row = this.row;
        if (this.length === HISTORY) {
            this.data.copyWithin(0, HISTORY_DROP * row.width);
            this.length -= HISTORY_DROP;
        }
        const base = this.length * row.width;
        this.data.fill(NaN, base, base + row.width);
        this.data[base] = t;
        this.data.set(x, base + row.x); this.data.set(g, base + row.ghost); this.data.set(sigma, base + row.sigma);
        this.length += 1;
    }

    /** Replace the last row's state and ghost (a push: the state at this instant is the one after it). */
    replaceLast(x, g) {
        const base = (this.length - 1) * this.row.width;
        this.data.set(x, base + this.row.x); this.data.set(g, base + this.row.ghost);
    }

    /** The input held from the last row's state, and whether a rotor was saturated making it. */
    held(u, saturated) {
        const base = (this.length - 1) * this.row.width;
        this.data.set(u, base + this.row.u);
        this.data[base + this.row.saturated] = saturated ? 1 : 0;
    }

    t(n) {
        return this.data[n * this.row.width];
    }

    /** Row n's `count` numbers from `key` on (the row layout's names). */
    get(n, key, count) {
        const base = n * this.row.width + this.row[key];
        return Array.from(this.data.subarray(base, base + count));
    }
}
