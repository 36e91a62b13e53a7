// The controls: each one is built from its entry in state.js (label, range, help text), reads
// the store and writes the store, and never talks to another control. A number outside its
// range is refused with a hint beside the field and never reaches the store (nor the worker).
// Also the keyboard driver (arrows / WASD).
import { CHOICES, FIELDS, checkField } from "./state.js";

let uid = 0;
const id = (name) => `er-${name}-${++uid}`;

function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") node.className = v;
    else if (k === "text") node.textContent = v;
    else node.setAttribute(k, v);
  }
  for (const c of children) node.append(c);
  return node;
}
export { el };

/** A help text node, referenced by aria-describedby and shown as the field's title. */
function help(text) {
  return el("span", { class: "help", id: id("help"), text });
}

/**
 * A labelled number field bound to `store` key `key`. Typing a value outside the field's range
 * marks it invalid and shows the hint instead of storing it.
 */
export function numberField(store, key, { compact = false } = {}) {
  const spec = FIELDS[key];
  const hintText = help(spec.help);
  const input = el("input", {
    id: id(key), name: key, type: "number", "data-key": key, inputmode: spec.int ? "numeric" : "decimal",
    min: String(spec.min), max: String(spec.max), step: String(spec.step ?? (spec.int ? 1 : "any")),
    "aria-describedby": hintText.id, title: spec.help,
  });
  const hint = el("span", { class: "hint", role: "status", "aria-live": "polite" });
  const unit = spec.unit ? ` (${spec.unit}${spec.optional ? ", 0 = off" : ""})` : spec.optional ? " (0 = off)" : "";
  const label = el("label", { for: input.id, text: spec.label + unit });
  hintText.hidden = compact;
  const wrap = el("div", { class: `field${compact ? " compact" : ""}` }, label, input, hint, hintText);

  const show = (state) => {
    if (document.activeElement !== input) input.value = String(state[key]);
  };
  input.addEventListener("change", () => {
    const checked = checkField(key, input.value, store.get());
    input.setAttribute("aria-invalid", String(!checked.ok));
    hint.textContent = checked.ok ? "" : checked.hint;
    if (checked.ok) store.set({ [key]: checked.value });
  });
  store.subscribe((state, changed) => changed.includes(key) && show(state));
  show(store.get());
  return wrap;
}

/**
 * An optional field (0 = off in the store, `optional` in the schema) as a switch and a slider:
 * the switch turns it on or off, the slider sets the value. The slider spans the schema's range
 * above "off" (its lowest step up to `max`); its readout follows a drag, and the store (so the
 * worker) gets the value once, when it is let go. Off, the slider keeps its last value for the
 * next "on", which is the loosest value (`max`) if it was never on.
 */
export function optionalSlider(store, key) {
  const spec = FIELDS[key];
  if (!spec.optional) throw new Error(`${key} is not optional: use numberField`);
  const step = spec.step ?? (spec.int ? 1 : "any");
  const lowest = spec.min + (typeof step === "number" ? step : 0);
  const hintText = help(spec.help);
  const toggle = el("input", { type: "checkbox", role: "switch", id: id(`${key}-on`), "data-switch": key,
    "aria-describedby": hintText.id, title: spec.help });
  const slider = el("input", {
    id: id(key), name: key, type: "range", "data-key": key, min: String(lowest), max: String(spec.max),
    step: String(step), "aria-label": `${spec.label} (${spec.unit})`, "aria-describedby": hintText.id, title: spec.help,
  });
  const readout = el("output", { class: "readout", for: slider.id });
  const wrap = el("div", { class: "field er-optional" },
    el("div", { class: "field inline" }, toggle, el("label", { for: toggle.id, text: spec.label })),
    el("div", { class: "er-slider" }, slider, readout), hintText);
  let onValue = spec.max;

  const showReadout = () => {
    readout.textContent = toggle.checked ? `${slider.value} ${spec.unit}` : "off";
  };
  const show = (state) => {
    const on = state[key] !== 0;
    if (on) onValue = state[key];
    toggle.checked = on;
    slider.disabled = !on;
    slider.value = String(onValue);
    showReadout();
  };
  toggle.addEventListener("change", () => store.set({ [key]: toggle.checked ? onValue : 0 }));
  slider.addEventListener("input", showReadout);
  slider.addEventListener("change", () => {
    const checked = checkField(key, slider.value, store.get());
    if (checked.ok) store.set({ [key]: checked.value });
  });
  store.subscribe((state, changed) => changed.includes(key) && show(state));
  show(store.get());
  return wrap;
}

/** A labelled select bound to `store` key `key`, its options labelled (and titled) as CHOICES says. */
export function choiceField(store, key) {
  const spec = CHOICES[key];
  const hintText = help(spec.help);
  const select = el("select", { id: id(key), name: key, "data-key": key, "aria-describedby": hintText.id, title: spec.help });
  for (const option of spec.options) {
    const title = spec.titles?.[option];
    select.append(el("option", { value: option, text: spec.labels?.[option] ?? option, ...(title ? { title } : {}) }));
  }
  hintText.hidden = true;
  const wrap = el("div", { class: "field" }, el("label", { for: select.id, text: spec.label }), select, hintText);
  select.addEventListener("change", () => store.set({ [key]: select.value }));
  store.subscribe((state, changed) => changed.includes(key) && (select.value = state[key]));
  select.value = store.get()[key];
  return wrap;
}

/** A button with a help text; while `aria-disabled` it ignores presses (and keeps its focus). */
export function button(name, text, helpText, onClick) {
  const hintText = help(helpText);
  hintText.hidden = true;
  const b = el("button", { type: "button", id: id(name), "data-action": name, title: helpText, "aria-describedby": hintText.id, text });
  b.addEventListener("click", (event) => b.getAttribute("aria-disabled") !== "true" && onClick(event));
  const frag = document.createDocumentFragment();
  frag.append(b, hintText);
  return { node: frag, button: b };
}

/** The reward formulas with the current numbers: f1 and f2 of §III-C, and the laps recipe's. */
export function formulas(state) {
  const n = (v) => (Number.isInteger(v) ? String(v) : String(+v.toPrecision(4)));
  return {
    f1: `f1 = ${n(state.f1Speed)}·v − ${n(state.f1Angle)}·|ψ| − ${n(state.f1Margin)}·|right − left| − ${n(state.f1Grass)}·grass`,
    f2: `f2 = ${n(state.f2A)}·(π/4 − |Δangle|) + ${n(state.f2B)}·(${n(state.f2C)} − |right − left|) − ${n(state.f2Grass)}·grass`,
    progress: `r = ${n(state.progressLap)}·(share of the lap driven this tick) + ${n(state.progressTiles)}·(share of the tiles first visited) − ${n(state.progressTick)} per tick; −${n(state.progressCrash)} for a crash`,
  };
}

// Keyboard driving, as in gym's car_racing.py play loop: arrows or WASD; left/right steer fully,
// up is full gas, down brakes at 0.8 (below the 0.9 at which the wheels lock).
const BRAKE = 0.8;
const KEYS = {
  ArrowLeft: "left", KeyA: "left",
  ArrowRight: "right", KeyD: "right",
  ArrowUp: "gas", KeyW: "gas",
  ArrowDown: "brake", KeyS: "brake",
};

/**
 * The held driving controls (left, right, gas, brake), fed by the keyboard and the touch pad;
 * calls `onChange([steer, gas, brake])` whenever what is held changes.
 */
export function driverInput(onChange) {
  const held = new Set();
  const action = () => [
    (held.has("right") ? 1 : 0) - (held.has("left") ? 1 : 0),
    held.has("gas") ? 1 : 0,
    held.has("brake") ? BRAKE : 0,
  ];
  return {
    set(control, down) {
      const had = held.has(control);
      if (down) held.add(control);
      else held.delete(control);
      if (had !== down) onChange(action());
    },
    clear() {
      held.clear();
      onChange(action());
    },
  };
}

/**
 * Listens on `target` for driving keys while `enabled()`, feeding `input` (driverInput), until
 * `signal` (an AbortSignal) aborts.
 */
export function keyboardDriver(target, enabled, input, { signal } = {}) {
  function onKey(event, down) {
    const control = KEYS[event.code];
    const t = event.target;
    // Keys typed into fields edit the field, not the car.
    if (!control || !enabled() || t instanceof HTMLInputElement || t instanceof HTMLSelectElement) return;
    event.preventDefault();
    input.set(control, down);
  }
  target.addEventListener("keydown", (e) => onKey(e, true), { signal });
  target.addEventListener("keyup", (e) => onKey(e, false), { signal });
  // Keys released while the tab was in the background never send keyup.
  target.addEventListener("blur", () => input.clear(), { signal });
}

/**
 * On-screen driving controls for touch screens (and mice): hold ◀ / ▶ to steer, Gas and Brake.
 * Each button is held while a pointer presses it; several can be held at once (two thumbs). Its
 * listeners end when `signal` (an AbortSignal) aborts.
 */
export function touchPad(input, { signal } = {}) {
  const pad = el("div", { class: "er-touch", role: "group", "aria-label": "Driving controls" });
  const buttons = [["left", "◀", "steer left"], ["right", "▶", "steer right"], ["brake", "Brake", "brake"], ["gas", "Gas", "gas"]];
  for (const [control, text, label] of buttons) {
    const b = el("button", { type: "button", "data-drive": control, "aria-label": label, text });
    const release = () => {
      b.classList.remove("held");
      input.set(control, false);
    };
    b.addEventListener("pointerdown", (e) => {
      e.preventDefault();
      b.setPointerCapture?.(e.pointerId);
      b.classList.add("held");
      input.set(control, true);
    }, { signal });
    for (const type of ["pointerup", "pointercancel", "lostpointercapture"]) b.addEventListener(type, release, { signal });
    b.addEventListener("contextmenu", (e) => e.preventDefault(), { signal });
    pad.append(b);
  }
  return pad;
}
