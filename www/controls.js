// The controls: each one is built from its entry in state.js (label, range, help text), reads
// the store and writes the store, and never talks to another control. A number outside its
// range is refused with a hint beside the field and never reaches the store (nor the worker).
// Also the keyboard driver (arrows / WASD).
import { CHOICES, FIELDS, METHODS, checkField } from "./state.js";

const OPTION_LABELS = {
  ddpg: "DDPG", td3: "TD3", mean: "mean", learned: "learned", paper: "paper (7)",
  lookahead: "+ lookahead", track: "track (laps)", realtime: "real time", "4x": "4×", max: "maximum",
  overview: "whole track", chase: "chase",
};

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
 * A labelled number field (or slider when `slider`) bound to `store` key `key`. Typing a value
 * outside the field's range marks it invalid and shows the hint instead of storing it.
 */
export function numberField(store, key, { slider = false, compact = false } = {}) {
  const spec = FIELDS[key];
  const hintText = help(spec.help);
  const input = el("input", {
    id: id(key), name: key, type: slider ? "range" : "number", "data-key": key,
    min: String(spec.min), max: String(spec.max), step: String(spec.step ?? (spec.int ? 1 : "any")),
    "aria-describedby": hintText.id, title: spec.help,
  });
  if (!slider) input.setAttribute("inputmode", spec.int ? "numeric" : "decimal");
  const hint = el("span", { class: "hint", role: "status", "aria-live": "polite" });
  const readout = el("output", { class: "readout", for: input.id });
  const unit = spec.unit && !slider ? ` (${spec.unit}${spec.optional ? ", 0 = off" : ""})` : spec.optional && !slider ? " (0 = off)" : "";
  const label = el("label", { for: input.id, text: spec.label + unit });
  const wrap = el("div", { class: `field${compact ? " compact" : ""}` }, label, input);
  if (slider) wrap.append(readout);
  hintText.hidden = compact;
  wrap.append(hint, hintText);

  const show = (state) => {
    if (document.activeElement !== input || slider) input.value = String(state[key]);
    if (slider) readout.textContent = state[key] === 0 && spec.optional ? "off" : `${state[key]} ${spec.unit ?? ""}`;
  };
  const commit = () => {
    const checked = checkField(key, input.value, store.get());
    input.setAttribute("aria-invalid", String(!checked.ok));
    hint.textContent = checked.ok ? "" : checked.hint;
    if (checked.ok) store.set({ [key]: checked.value });
  };
  input.addEventListener(slider ? "input" : "change", commit);
  store.subscribe((state, changed) => changed.includes(key) && show(state));
  show(store.get());
  return wrap;
}

/** A labelled select bound to `store` key `key`. */
export function choiceField(store, key, labels = OPTION_LABELS) {
  const spec = CHOICES[key];
  const hintText = help(spec.help);
  const select = el("select", { id: id(key), name: key, "data-key": key, "aria-describedby": hintText.id, title: spec.help });
  for (const option of spec.options) {
    select.append(el("option", { value: option, text: labels[option] ?? METHODS[option]?.label ?? option }));
  }
  hintText.hidden = true;
  const wrap = el("div", { class: "field" }, el("label", { for: select.id, text: spec.label }), select, hintText);
  select.addEventListener("change", () => store.set({ [key]: select.value }));
  store.subscribe((state, changed) => changed.includes(key) && (select.value = state[key]));
  select.value = store.get()[key];
  return wrap;
}

/** A button with a help text. */
export function button(name, text, helpText, onClick) {
  const hintText = help(helpText);
  hintText.hidden = true;
  const b = el("button", { type: "button", id: id(name), "data-action": name, title: helpText, "aria-describedby": hintText.id, text });
  b.addEventListener("click", onClick);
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
