// Number fields that never lie: a typed value goes through a setter; refused, the field says why
// and what is still in use.

import { parseNumber } from "./numbers.js";
import { element, number } from "./page.js";

// Every number field by its id: how a typed value is applied (a setter that throws, with a
// message, for a value it refuses), the value in use, and, when refused, what was said.
const fields = new Map();
// What the page does after a field's change, applied or refused (set by the page).
let afterChange = () => {};

export function onFieldChange(hook) {
    afterChange = hook;
}

/** A number field: a typed value goes through `apply`; refused, the field turns red with the
 * message beside it (aria-invalid, aria-describedby) and the model keeps, and the message shows,
 * the value in use (`current()`); emptied, nothing changes and the field shows that value again. */
export function numberField(input, name, apply, current) {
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
        afterChange();
    });
    return field;
}

export function markField(field, problem) {
    field.refused = problem !== null;
    field.input.classList.toggle("invalid", field.refused);
    field.input.setAttribute("aria-invalid", String(field.refused));
    field.message.textContent = problem || "";
}

/** Each field shows the value in use, but for the one being typed in and a refused one (whose
 * text stays, red, beside the message saying what is in use). */
export function showFields() {
    for (const [id, field] of fields) {
        if (!field.input.isConnected) { fields.delete(id); continue; }
        if (!field.refused && document.activeElement !== field.input) field.input.value = String(field.current());
    }
}

/** A labelled number field in `container`: "name (unit)". */
export function labelledField(container, id, name, unit, apply, current) {
    const label = element("label", null, { class: "field" });
    label.append(element("span", name), element("small", unit));
    const input = element("input", null, { id, type: "text", autocomplete: "off", spellcheck: "false" });
    label.appendChild(input);
    container.appendChild(label);
    return numberField(input, name, apply, current);
}
