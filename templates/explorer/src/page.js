// The page's elements: found by id, made with their text (never HTML: nothing read from a link
// or typed into a field is ever put into the page as HTML), numbers as the page shows them.

export const $ = (id) => document.getElementById(id);
export const number = (value) => (value === 0 ? "0" : Number.isFinite(value) ? value.toPrecision(6) : String(value));

/** An element with its text (never HTML) and attributes. */
export function element(tag, text, attributes = {}) {
    const made = document.createElement(tag);
    if (text !== undefined && text !== null) made.textContent = text;
    for (const [name, value] of Object.entries(attributes)) made.setAttribute(name, value);
    return made;
}

/** A table row of cells, each [text, attributes]. */
export function tableRow(body, cells) {
    const row = body.insertRow();
    for (const [text, attributes] of cells) row.appendChild(element("td", text, attributes));
    return row;
}
