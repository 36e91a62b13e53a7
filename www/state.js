// All of the playground's UI state, as in TensorFlow Playground's state.ts: controls read and
// write this state, views draw from it, and neither talks to another. Two stores: the settings
// (`createStore`), which a link reproduces through the URL hash, and the run (`createRunStore`):
// what the worker is doing, the logs, agents, track and frame on screen, which no link carries.
// Method-dependent defaults (speed caps, stage switch, ensemble size, net settings) come from the
// Rust presets (`presetConfig`), so no number of the paper is repeated here; the hash only
// carries what differs from them. The methods and the options of every choice the library owns
// (with their labels), and the largest seed, come from its catalogue (`catalogue()`).

/**
 * The methods of Table V and our laps recipe, name → { label, text }, in the library's order:
 * filled from the library's catalogue (`catalogue()`) by `applyCatalogue`, empty before it.
 */
export const METHODS = {};

/**
 * `table[key]` if `key` is the table's own key, else undefined: a key from a link, a saved run
 * or a file never reaches a prototype's member ("constructor", "__proto__", "toString").
 */
export function own(table, key) {
  return table != null && Object.hasOwn(table, key) ? table[key] : undefined;
}

/**
 * Every setting a control can change. The training configuration's numbers (those with a `path`
 * once `applySchema` has run) take their range, unit, path and help text from the library's
 * schema (`configSchema()`), so no range is written here; the page only names them. The other
 * three (the track seed, the episodes to add, the drawing rate) are the page's own; the seed's
 * range, up to the largest seed a number holds exactly, comes with the catalogue
 * (`applyCatalogue`). A value outside its range is refused by the control with `hint`, never
 * stored.
 */
export const FIELDS = {
  seed: { label: "Track seed", int: true, def: 0,
    help: "Which track to watch, race or drive on (the same seed always gives the same track)." },
  episodes: { label: "Episodes" },
  trainSeed: { label: "Training seed" },
  members: { label: "Ensemble size K" },
  speedCap: { label: "Training speed cap", step: 1 },
  stage2SpeedCap: { label: "Stage-2 speed cap", step: 1 },
  stageSwitch: { label: "Stage switch" },
  f1Speed: { label: "speed", sym: "w_v" },
  f1Angle: { label: "angle", sym: "w_ψ" },
  f1Margin: { label: "margin", sym: "w_m" },
  f1Grass: { label: "grass", sym: "w_g" },
  f2A: { label: "a", sym: "a" },
  f2B: { label: "b", sym: "b" },
  f2C: { label: "c", sym: "c" },
  f2Grass: { label: "grass", sym: "g" },
  progressLap: { label: "centre line" },
  progressTiles: { label: "tiles" },
  progressTick: { label: "per tick" },
  progressCrash: { label: "crash" },
  actorLr: { label: "Actor learning rate" },
  criticLr: { label: "Critic learning rate" },
  tau: { label: "τ (target rate)" },
  gamma: { label: "γ (discount)" },
  batch: { label: "Batch size" },
  sigma: { label: "Noise σ" },
  theta: { label: "Noise θ" },
  crashReplay: { label: "Crash replay ticks" },
  moreEpisodes: { label: "Episodes to add when a run has finished", min: 1, max: 100000, int: true, def: 100,
    help: "When every episode has trained, Train gives the run this many more." },
  drawEvery: { label: "Draw every Nth episode", min: 1, max: 1000, int: true, def: 10,
    help: "At maximum speed only every Nth episode is drawn." },
};

/**
 * Fills each configuration field of FIELDS from the library's schema (the facade's
 * `configSchema()`): range, whole-number flag, unit, "0 = off", path and help text. Throws if
 * the schema lacks a field the page shows, or names one the page does not know.
 */
export function applySchema(schema) {
  const byKey = new Map(schema.map((f) => [f.key, f]));
  for (const [key, spec] of Object.entries(FIELDS)) {
    if ("def" in spec) continue; // the page's own
    const f = byKey.get(key);
    if (!f) throw new Error(`the configuration schema has no field ${key}`);
    Object.assign(spec, { min: f.min, max: f.max, int: f.int, path: f.path, help: f.doc,
      unit: f.unit || undefined, optional: f.optional || undefined });
  }
  for (const key of byKey.keys()) {
    if (!own(FIELDS, key)) throw new Error(`the page has no field for the schema's ${key}`);
  }
}

/**
 * Choices (selects and radio groups): `options` (names), `labels` and `titles` (name → what the
 * menu shows, and its help); the first option is the default unless `def` or the preset says.
 * The options of `catalogue` choices are the library's (the catalogue's list of that name, in
 * its order, filled by `applyCatalogue`); `sim` and `camera` are the page's own.
 */
export const CHOICES = {
  method: { label: "Method", catalogue: "methods", options: [], def: "laps",
    help: "Our laps recipe, or one of the paper's methods (Table V)." },
  backbone: { label: "Backbone", catalogue: "backbones", options: [], path: ["policy", "backbone"],
    help: "DDPG as in the paper, or TD3 (twin critics, delayed actor): the paper's open question 1." },
  weights: { label: "Ensemble weights", catalogue: "ensembleWeights", options: [], path: ["policy", "ensemble_weights"],
    help: "Plain mean of the members (paper) or softmax weights learned from the critics (question 2)." },
  features: { label: "Sensors", catalogue: "featureSets", options: [], path: ["features"],
    help: "What the nets see: the paper's sensors, or those with the centre line ahead (not in the paper); each choice's own description says what it holds." },
  sim: { label: "Simulation speed", options: ["realtime", "4x", "max"], def: "max",
    labels: { realtime: "real time", "4x": "4×", max: "maximum" },
    help: (ticksPerS) => `Real time (${ticksPerS} ticks/s), 4× or as fast as the worker can; at maximum only every Nth episode is drawn.` },
  camera: { label: "Camera", options: ["overview", "chase"], def: "overview",
    labels: { overview: "whole track", chase: "chase" },
    help: "The whole track, or a camera that follows the first car." },
};

/**
 * Fills METHODS, the options of every `catalogue` choice (names, labels, help), the track seed's
 * range and the help texts that quote the library's constants (a function of them until then)
 * from the library's catalogue (the facade's `catalogue()`). Throws if the catalogue lacks a list
 * a choice reads.
 */
export function applyCatalogue(catalogue) {
  for (const key of Object.keys(METHODS)) delete METHODS[key];
  for (const m of catalogue.methods) METHODS[m.name] = { label: m.label, text: m.help };
  for (const spec of Object.values(CHOICES)) {
    if (!spec.catalogue) continue;
    const list = catalogue[spec.catalogue];
    if (!Array.isArray(list)) throw new Error(`the catalogue has no list ${spec.catalogue}`);
    Object.assign(spec, {
      options: list.map((c) => c.name),
      labels: Object.fromEntries(list.map((c) => [c.name, c.label])),
      titles: Object.fromEntries(list.map((c) => [c.name, c.help])),
    });
  }
  const { maxExactSeed, ticksPerS } = catalogue.constants;
  Object.assign(FIELDS.seed, { min: 0, max: maxExactSeed });
  if (typeof CHOICES.sim.help === "function") CHOICES.sim.help = CHOICES.sim.help(ticksPerS);
}

/**
 * Flags: embedding (`#embed=1&controls=0`) and the grass rule, which governs the agents' labels,
 * Watch, Race and Evaluate alike. Its default is gym's rule (a car on the grass drives on), under
 * which the headline numbers are measured; `grassEnds=1` is the paper's.
 */
const FLAGS = { embed: false, controls: true, grassEnds: false };

function getPath(obj, path) {
  return path.reduce((o, k) => (o == null ? undefined : o[k]), obj);
}

function setPath(obj, path, value) {
  const last = path[path.length - 1];
  const parent = path.slice(0, -1).reduce((o, k) => o[k], obj);
  parent[last] = value;
}

/** A preset's value for a field as the UI shows it (an off cap or switch is 0). */
function presetValue(preset, spec) {
  const v = getPath(preset, spec.path);
  return v == null ? 0 : v;
}

/**
 * Checks `value` for field `key`; returns { ok, value, hint }. Used by every control before a
 * value reaches the state, so the worker never sees an out-of-range number.
 */
export function checkField(key, raw, state) {
  const spec = own(FIELDS, key);
  if (!spec) throw new Error(`the page has no field ${key}`);
  if (spec.min === undefined) throw new Error(`field ${key} has no range: call applySchema and applyCatalogue first`);
  const value = typeof raw === "number" ? raw : Number(String(raw).trim());
  const range = `${spec.min} to ${spec.max}${spec.unit ? ` ${spec.unit}` : ""}`;
  if (String(raw).trim() === "" || !Number.isFinite(value)) {
    return { ok: false, hint: `${spec.label}: type a number from ${range}` };
  }
  if (spec.int && !Number.isInteger(value)) {
    return { ok: false, hint: `${spec.label}: must be a whole number from ${range}` };
  }
  if (value < spec.min || value > spec.max) {
    return { ok: false, hint: `${spec.label}: ${value} is out of range (${range})` };
  }
  if (key === "stageSwitch" && state && value !== 0 && value >= state.episodes) {
    return { ok: false, hint: `Stage switch must be below the episode count (${state.episodes})` };
  }
  return { ok: true, value };
}

/**
 * The link's `agent` key: the pretrained agent (its index.json key) that Watch drives and
 * Evaluate tests; "" (the default) is the chosen method's own. The manifest, not this module,
 * knows which keys exist, so the playground checks it.
 */
const AGENT_KEY = "agent";

/**
 * The link's `compare` key: the runs of a comparison, "method:trainSeed" joined by commas
 * ("laps:0,sensor:0"; "" when none is planned). `compareRuns` reads it, `compareText` writes it.
 */
export const COMPARE_KEY = "compare";

/**
 * The runs `text` (the `compare` key) lists, [{ method, seed }], and why entries were dropped
 * (a method the library does not have, a seed outside the training seed's range).
 */
export function compareRuns(text) {
  const runs = [];
  const problems = [];
  for (const entry of String(text).split(",").map((e) => e.trim()).filter(Boolean)) {
    const [method, raw, ...rest] = entry.split(":");
    const seed = raw === undefined ? null : checkField("trainSeed", raw, null);
    if (!own(METHODS, method) || !seed || rest.length) problems.push(`compare: not a method:seed ${JSON.stringify(entry.slice(0, 40))}`);
    else if (!seed.ok) problems.push(`compare: ${seed.hint}`);
    else runs.push({ method, seed: seed.value });
  }
  return { runs, problems };
}

/** The `compare` key for runs [{ method, seed }]. */
export function compareText(runs) {
  return runs.map((r) => `${r.method}:${r.seed}`).join(",");
}

/** The state for `method` with every preset-driven field at its preset. */
export function defaultState(presets, method = CHOICES.method.def) {
  const preset = presets[method];
  const state = { method, ...FLAGS, [AGENT_KEY]: "", [COMPARE_KEY]: "" };
  for (const [key, spec] of Object.entries(FIELDS)) {
    state[key] = spec.path ? presetValue(preset, spec) : spec.def;
  }
  for (const [key, spec] of Object.entries(CHOICES)) {
    if (key !== "method") state[key] = spec.path ? getPath(preset, spec.path) : spec.def;
  }
  // The ensemble size only means something for the ensemble method; show 5 for the others.
  return state;
}

/**
 * A store: `get()`, `set(patch)` (notifies subscribers with the new state and the keys whose value
 * changed), `subscribe(fn)` (returns the function that unsubscribes). `merge(state, patch)` makes
 * the next state. Values are replaced, never changed in place, so that `!==` finds what changed.
 */
function observable(initial, merge = (state, patch) => ({ ...state, ...patch })) {
  let state = initial;
  const subscribers = new Set();
  return {
    get: () => state,
    set(patch) {
      const next = merge(state, patch);
      const changed = Object.keys(next).filter((k) => next[k] !== state[k]);
      state = next;
      if (changed.length) for (const fn of subscribers) fn(state, changed);
    },
    subscribe(fn) {
      subscribers.add(fn);
      return () => subscribers.delete(fn);
    },
  };
}

/**
 * The settings store (see `observable`). Choosing another method resets every preset-driven
 * field to that method's preset.
 */
export function createStore(presets, initial) {
  return observable(initial, (state, patch) => {
    const next = { ...state, ...patch };
    if (!patch.method || patch.method === state.method) return next;
    const fresh = defaultState(presets, patch.method);
    const keep = Object.fromEntries(Object.keys(FIELDS).filter((k) => !FIELDS[k].path)
      .map((k) => [k, next[k]]).concat(Object.keys(FLAGS).map((k) => [k, next[k]]),
        [["sim", next.sim], ["camera", next.camera], [COMPARE_KEY, next[COMPARE_KEY]]]));
    return { ...fresh, ...keep };
  });
}

/** The agent Watch and Evaluate use before any other is picked: the one the worker trains. */
export const CURRENT_AGENT = "current";

/**
 * The run store (see `observable`): everything the playground does and shows beyond its settings.
 * The worker's events write it, the actions write it, and each view draws from it.
 */
export function createRunStore() {
  return observable({
    /**
     * What the library told the worker's ready event, or null before it: { presets, shape, fields,
     * paperRows, catalogue } and, read from the catalogue, { raceCars, testTracks, unused (method →
     * page keys it hides), live (the keys a running trainer takes), rewardKeys (its reward weights) }.
     */
    library: null,
    /** What the page has asked the worker to do: idle, train, watch, race or drive. */
    running: "idle",
    /** The configuration the worker's trainer was built with, or null (no run). */
    trainerConfig: null,
    /** The run has trained every episode it was given. */
    finished: false,
    /** The latest stats event (episodes, steps and updates per second), or null. */
    trainStats: null,
    /** { speedCap } the trainer reported (m/s; not finite: off), or null when none is shown. */
    workerCap: null,
    /** The run's EpisodeLogs, in order. */
    logs: [],
    /** [{ x, label }]: reward edits while training, marked on the learning curves. */
    settingMarks: [],
    /** Said after the episodes line until the run moves on (training paused by a watch, …). */
    episodesNote: "",
    /** One line on the run kept in this browser: what a reload restored or discarded, or why it cannot be kept ("" when nothing to say). */
    persistNote: "",
    /** Earlier runs' learning curves: [{ label, summary, hidden }] (charts.js `summarise`). */
    ghosts: [],
    /** The track on screen: the worker's track event (key, geometry), or null. */
    track: null,
    /** The latest frame event to draw, or null. */
    frame: null,
    /** performance.now() when the latest training frame came. */
    liveFrameAt: 0,
    /** The finished episode being replayed: its replay event and `startedAt` (performance.now()). */
    replay: null,
    /** The newest replay event, shown when the current replay ends. */
    nextReplay: null,
    /** Why the speed cap cannot finish a lap of the track on screen ("" when it can). */
    capWarning: "",
    /** { name, speedCap } of the latest watch (EVENT.WATCHING), or null before one. */
    watching: null,
    /** A person drives in the race that runs. */
    raceHasHuman: false,
    /** { grassEnds }: the grass rule of the watch, race or drive last started. */
    raceRule: { grassEnds: false },
    /** The latest race-over event (a watch, race or drive ended), or null since one was started. */
    raceOver: null,
    /** name → { label, name?, json?, file?, source, method?, info? }, in the order they are listed. */
    agents: new Map([[CURRENT_AGENT, { label: "the agent training here (live)", source: "live" }]]),
    /** The name (in `agents`) of the agent Watch drives and Evaluate tests. */
    agent: CURRENT_AGENT,
    /** The names ticked for a race (agents, and "you" for the person). */
    racePicks: [],
    /** What the last uploaded agent file is ("" before any). */
    agentInfo: "",
    /**
     * While an evaluation runs: { label, started } and, once its command is sent, { name, method }
     * (`name`: the agent as a table row names it); else null.
     */
    evaluating: null,
    /** { progress } of the evaluation that runs (a new object per event), or null. */
    evalProgress: null,
    /**
     * Every evaluation this page ran and kept, oldest first (the page's Table V): { id, label,
     * name, method, grassEnds, seedStart, episodes, report }: the worker's EvalReport and, from the
     * EvalConfig it ran, the grass rule and the tracks.
     */
    evaluations: [],
    /** The evaluations (ids) whose Fig. 4 is drawn, and the one overlaid on it (or null). */
    fig4: { shown: null, compare: null },
    /** The message the error box shows, or null (hidden). */
    error: null,
  });
}

/**
 * The comparison's store (see `observable`): the runs compare.js trains side by side, one worker
 * each, and what the compare section says about them.
 */
export function createCompareStore(cores) {
  return observable({
    /**
     * The compared runs, in the order they were started: { id, method, seed, label, tag, style,
     * config, status (starting | training | paused | finished | failed), message (why it
     * failed), logs, fingerprint (at its latest pause) }.
     */
    runs: [],
    /** The runs whose memory the worker is checking before any of them starts, or null. */
    checking: null,
    /** Why the last comparison was not started ("" when it was). */
    refusal: "",
    /** The machine's logical cores (navigator.hardwareConcurrency). */
    cores,
    /** Whether starting the runs stopped the page's watch (they share cores), until it runs again. */
    stoppedWatch: false,
  });
}

/** Reads a state from a hash like "#method=bootstrap&speedCap=45"; bad entries are ignored. */
export function stateFromHash(hash, presets) {
  const params = new URLSearchParams(hash.replace(/^#/, ""));
  const method = own(METHODS, params.get("method")) ? params.get("method") : CHOICES.method.def;
  const state = defaultState(presets, method);
  for (const [key, raw] of params) {
    if (own(FIELDS, key)) {
      // An invalid value keeps the default: it never reaches the store, the worker or storage.
      const checked = checkField(key, raw, null);
      if (checked.ok) state[key] = checked.value;
    } else if (own(CHOICES, key)?.options.includes(raw)) {
      state[key] = raw;
    } else if (Object.hasOwn(FLAGS, key)) {
      state[key] = raw === "1" || raw === "true";
    } else if (key === AGENT_KEY) {
      state[key] = raw.slice(0, 100);
    } else if (key === COMPARE_KEY) {
      state[key] = compareText(compareRuns(raw).runs);
    }
  }
  return state;
}

/**
 * Why entries of `hash` were ignored by stateFromHash: one hint per invalid field value, choice
 * that is not an option, and key the page does not know.
 */
export function hashProblems(hash) {
  const params = new URLSearchParams(hash.replace(/^#/, ""));
  const quote = (text) => JSON.stringify(text.length > 40 ? `${text.slice(0, 40)}…` : text);
  return [...params].map(([key, raw]) => {
    if (own(FIELDS, key)) return checkField(key, raw, null).hint;
    if (own(CHOICES, key)) return CHOICES[key].options.includes(raw) ? undefined : `${key}: no option ${quote(raw)}`;
    if (Object.hasOwn(FLAGS, key) || key === AGENT_KEY) return undefined;
    if (key === COMPARE_KEY) return compareRuns(raw).problems.join("; ") || undefined;
    return `unknown key ${quote(key)}`;
  }).filter(Boolean);
}

/** The hash that stateFromHash reads back into `state`: only what differs from the defaults. */
export function hashFromState(state, presets) {
  const defaults = defaultState(presets, state.method);
  const params = [];
  if (state.seed !== undefined) params.push(["seed", String(state.seed)]);
  if (state.method !== CHOICES.method.def) params.push(["method", state.method]);
  for (const key of [...Object.keys(FIELDS), ...Object.keys(CHOICES), ...Object.keys(FLAGS), AGENT_KEY, COMPARE_KEY]) {
    if (key === "seed" || key === "method") continue;
    if (state[key] !== defaults[key]) {
      const v = state[key];
      params.push([key, typeof v === "boolean" ? (v ? "1" : "0") : String(v)]);
    }
  }
  return "#" + params.map(([k, v]) => `${k}=${encodeURIComponent(v)}`).join("&");
}

/** The TrainConfig JSON for `state`: the method's preset with every setting written over it. */
export function trainConfig(state, presets) {
  const cfg = structuredClone(presets[state.method]);
  for (const [key, spec] of Object.entries(FIELDS)) {
    if (!spec.path) continue;
    const v = state[key];
    setPath(cfg, spec.path, spec.optional && v === 0 ? null : v);
  }
  for (const [key, spec] of Object.entries(CHOICES)) {
    if (spec.path) setPath(cfg, spec.path, state[key]);
  }
  return cfg;
}

/**
 * The TrainConfig of compared run { method, seed }: the settings when `method` is theirs, else
 * that method's preset; every run trains the settings' episode count, with its own training seed.
 */
export function compareConfig(state, presets, { method, seed }) {
  const base = method === state.method ? state : { ...defaultState(presets, method), episodes: state.episodes };
  return trainConfig({ ...base, trainSeed: seed }, presets);
}

/** The StageConfig part of `trainConfig`: what can change while training runs. */
export function stageConfig(state, presets) {
  return trainConfig(state, presets).stages;
}

/** A fresh random seed, short enough to read and type back. */
export function randomSeed() {
  return Math.floor(Math.random() * 2 ** 32);
}
