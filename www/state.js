// All of the playground's UI state and its (de)serialisation to the URL hash, as in TensorFlow
// Playground's state.ts: controls read and write this state, never each other, and a link
// reproduces every setting. Method-dependent defaults (speed caps, stage switch, ensemble size,
// net settings) come from the Rust presets (`presetConfig`), so no number of the paper is
// repeated here; the hash only carries what differs from them.

/** The methods of Table V and our laps recipe, with our own two or three sentences on each. */
export const METHODS = {
  laps: {
    label: "Laps (our recipe)",
    text: "Not from the paper: the project's recipe for finishing laps. TD3 on the car's own motion " +
      "and 12 points of the centre line up to 150 m ahead, deciding every second tick. It is paid " +
      "for progress along the centre line and for each new tile (1000 per lap each, gym's tiles " +
      "being the second), charged 0.1 per tick and 100 for leaving the road. No speed cap: it " +
      "learns when to brake.",
  },
  sensor: {
    label: "Sensor DDPG",
    text: "The baseline: DDPG on the paper's seven sensor readings (heading, angle to the road, " +
      "grass, reversing, distances to both edges, speed) instead of pixels. It learns fast but " +
      "tends to floor it and fly off at the first bend.",
  },
  bootstrap: {
    label: "Bootstrapped",
    text: "Adds the paper's two fixes for early crashes: the 50 ticks before each crash are " +
      "stored in the replay buffer again, so rare failures are learned from twice, and a speed " +
      "cap cuts the gas while the car is too fast to steer.",
  },
  multistage: {
    label: "Multi-stage",
    text: "Bootstrapping plus a second training stage: after the switch episode the reward " +
      "f2 only pays for pointing along the road and staying central, and the cap drops, so the " +
      "agent refines its steering instead of chasing speed.",
  },
  ensemble: {
    label: "Ensemble",
    text: "Bootstrapping with K actors trained side by side, MADDPG style: each critic sees " +
      "every member's action, and the car executes their mean. Averaging smooths out one " +
      "member's bad idea; the arrows beside the car show each member's proposal.",
  },
  cnn: {
    label: "CNN (pixels)",
    text: "The pixel baseline: the agent sees the 84 × 96 picture in the corner of the track view " +
      "(the 96 × 96 observation without its dashboard). Learning from pixels is far slower, which is " +
      "why the paper turned to sensors.",
  },
};

/**
 * Every setting a control can change. Numbers carry their accepted range; a value outside it is
 * refused by the control with `hint`, never stored. `path` says where it goes in TrainConfig.
 */
export const FIELDS = {
  seed: { label: "Track seed", min: 0, max: 2 ** 53 - 1, int: true, def: 0,
    help: "Which track to watch, race or drive on (the same seed always gives the same track)." },
  episodes: { label: "Episodes", min: 2, max: 100000, int: true, path: ["episodes"],
    help: "How many training episodes to run." },
  trainSeed: { label: "Training seed", min: 0, max: 2 ** 32 - 1, int: true, path: ["seed"],
    help: "Seeds the nets, the noise and replay sampling: the same seed trains the same agent." },
  members: { label: "Ensemble size K", min: 1, max: 8, int: true, path: ["policy", "ensemble_size"],
    help: "Number of actors in the ensemble method (1–8)." },
  speedCap: { label: "Speed cap", min: 0, max: 100, step: 1, unit: "m/s", optional: true,
    path: ["stages", "speed_cap"], live: true,
    help: "While faster than this the gas is cut (the paper's bootstrapping limit); 0 turns it off. Takes effect on the next tick." },
  stage2SpeedCap: { label: "Stage-2 speed cap", min: 0, max: 100, step: 1, unit: "m/s", optional: true,
    path: ["stages", "stage2_speed_cap"], live: true,
    help: "Speed cap after the stage switch; 0 turns it off." },
  stageSwitch: { label: "Stage switch", min: 0, max: 100000, int: true, optional: true,
    path: ["stages", "stage_switch"], live: true,
    help: "First episode trained on f2; 0 means a single stage (f1 throughout). Must be below the episode count." },
  f1Speed: { label: "speed", min: -1e4, max: 1e4, path: ["stages", "f1", "speed"], live: true, sym: "w_v",
    help: "f1: paid per m/s of speed." },
  f1Angle: { label: "angle", min: -1e4, max: 1e4, path: ["stages", "f1", "angle"], live: true, sym: "w_ψ",
    help: "f1: charged per radian of heading." },
  f1Margin: { label: "margin", min: -1e4, max: 1e4, path: ["stages", "f1", "margin"], live: true, sym: "w_m",
    help: "f1: charged per metre of |right − left| (being off-centre)." },
  f1Grass: { label: "grass", min: -1e4, max: 1e4, path: ["stages", "f1", "grass"], live: true, sym: "w_g",
    help: "f1: charged every tick on grass." },
  f2A: { label: "a", min: -1e4, max: 1e4, path: ["stages", "f2", "a"], live: true, sym: "a",
    help: "f2: weight of pointing along the road, a·(π/4 − |angle difference|)." },
  f2B: { label: "b", min: -1e4, max: 1e4, path: ["stages", "f2", "b"], live: true, sym: "b",
    help: "f2: weight of centring, b·(c − |right − left|)." },
  f2C: { label: "c", min: -1e4, max: 1e4, path: ["stages", "f2", "c"], live: true, sym: "c",
    help: "f2: the off-centre allowance in metres before centring costs." },
  f2Grass: { label: "grass", min: -1e4, max: 1e4, path: ["stages", "f2", "grass"], live: true, sym: "g",
    help: "f2: charged every tick on grass." },
  progressLap: { label: "centre line", min: -1e5, max: 1e5, path: ["stages", "progress", "lap"], live: true,
    help: "Progress reward: paid over one whole lap, in proportion to the distance driven along the centre line (gym's tiles pay 1000)." },
  progressTiles: { label: "tiles", min: -1e5, max: 1e5, path: ["stages", "progress", "tiles"], live: true,
    help: "Progress reward: paid over all of a lap's tiles, each on its first visit (gym's own reward, 1000), so a tile skipped by cutting a corner costs." },
  progressTick: { label: "per tick", min: -1e4, max: 1e4, path: ["stages", "progress", "tick"], live: true,
    help: "Progress reward: charged every tick of 1/50 s (gym's 0.1), so slower is worse." },
  progressCrash: { label: "crash", min: -1e5, max: 1e5, path: ["stages", "progress", "crash"], live: true,
    help: "Progress reward: charged once when the car leaves the road or stops making progress (gym's 100)." },
  actorLr: { label: "Actor learning rate", min: 1e-7, max: 0.1, path: ["policy", "net", "actor_lr"],
    help: "Adam step size of the actor(s)." },
  criticLr: { label: "Critic learning rate", min: 1e-7, max: 0.1, path: ["policy", "net", "critic_lr"],
    help: "Adam step size of the critic(s)." },
  tau: { label: "τ (target rate)", min: 1e-5, max: 1, path: ["policy", "net", "tau"],
    help: "How fast the target nets follow the learned nets (0 < τ ≤ 1)." },
  gamma: { label: "γ (discount)", min: 0, max: 1, path: ["policy", "net", "gamma"],
    help: "How much future reward counts (0 ≤ γ ≤ 1)." },
  batch: { label: "Batch size", min: 1, max: 4096, int: true, path: ["policy", "net", "batch_size"],
    help: "Transitions per gradient update." },
  sigma: { label: "Noise σ", min: 0, max: 2, path: ["noise", "sigma"],
    help: "Volatility of the Ornstein–Uhlenbeck exploration noise." },
  theta: { label: "Noise θ", min: 0, max: 2, path: ["noise", "theta"],
    help: "Mean reversion of the exploration noise." },
  crashReplay: { label: "Crash replay ticks", min: 0, max: 1000, int: true,
    path: ["crash_replay", "crash_replay_ticks"],
    help: "Ticks before a crash stored again (the paper's 50; 0 = off)." },
  moreEpisodes: { label: "Episodes to add when a run has finished", min: 1, max: 100000, int: true, def: 100,
    help: "When every episode has trained, Train gives the run this many more." },
  drawEvery: { label: "Draw every Nth episode", min: 1, max: 1000, int: true, def: 10,
    help: "At maximum speed only every Nth episode is drawn." },
};

/** Choices (selects and radio groups); the first option is the default unless the preset says. */
export const CHOICES = {
  method: { label: "Method", options: Object.keys(METHODS), def: "laps",
    help: "Our laps recipe, or one of the paper's methods (Table V)." },
  backbone: { label: "Backbone", options: ["ddpg", "td3"], path: ["policy", "backbone"],
    help: "DDPG as in the paper, or TD3 (twin critics, delayed actor): the paper's open question 1." },
  weights: { label: "Ensemble weights", options: ["mean", "learned"], path: ["policy", "ensemble_weights"],
    help: "Plain mean of the members (paper) or softmax weights learned from the critics (question 2)." },
  features: { label: "Sensors", options: ["paper", "lookahead", "track"], path: ["features"],
    help: "The paper's 7 sensors; those plus 4 lookahead points on the centre line; or the laps recipe's track features (the car's motion and 12 points up to 150 m ahead). The last two are not in the paper." },
  sim: { label: "Simulation speed", options: ["realtime", "4x", "max"], def: "max",
    help: "Real time (50 ticks/s), 4× or as fast as the worker can; at maximum only every Nth episode is drawn." },
  camera: { label: "Camera", options: ["overview", "chase"], def: "overview",
    help: "The whole track, or a camera that follows the first car." },
};

/** Flags for embedding: `#embed=1&controls=0`. */
const FLAGS = { embed: false, controls: true, grassEnds: true };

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
  const spec = FIELDS[key];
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

/** The state for `method` with every preset-driven field at its preset. */
export function defaultState(presets, method = CHOICES.method.def) {
  const preset = presets[method];
  const state = { method, ...FLAGS };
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
 * The store: `get()`, `set(patch)` (notifies subscribers with the changed keys), `subscribe(fn)`.
 * Choosing another method resets every preset-driven field to that method's preset.
 */
export function createStore(presets, initial) {
  let state = initial;
  const subscribers = new Set();
  return {
    get: () => state,
    set(patch) {
      let next = { ...state, ...patch };
      if (patch.method && patch.method !== state.method) {
        const fresh = defaultState(presets, patch.method);
        const keep = Object.fromEntries(Object.keys(FIELDS).filter((k) => !FIELDS[k].path)
          .map((k) => [k, next[k]]).concat(Object.keys(FLAGS).map((k) => [k, next[k]]),
            [["sim", next.sim], ["camera", next.camera]]));
        next = { ...fresh, ...keep };
      }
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

/** Reads a state from a hash like "#method=bootstrap&speedCap=45"; bad entries are ignored. */
export function stateFromHash(hash, presets) {
  const params = new URLSearchParams(hash.replace(/^#/, ""));
  const method = METHODS[params.get("method")] ? params.get("method") : CHOICES.method.def;
  const state = defaultState(presets, method);
  for (const [key, raw] of params) {
    if (FIELDS[key]) {
      // An invalid value keeps the default: it never reaches the store, the worker or storage.
      const checked = checkField(key, raw, null);
      if (checked.ok) state[key] = checked.value;
    } else if (CHOICES[key] && CHOICES[key].options.includes(raw)) {
      state[key] = raw;
    } else if (key in FLAGS) {
      state[key] = raw === "1" || raw === "true";
    }
  }
  return state;
}

/** Why entries of `hash` were ignored by stateFromHash: one hint per invalid field value. */
export function hashProblems(hash) {
  const params = new URLSearchParams(hash.replace(/^#/, ""));
  return [...params].filter(([key]) => FIELDS[key])
    .map(([key, raw]) => checkField(key, raw, null)).filter((c) => !c.ok).map((c) => c.hint);
}

/** The hash that stateFromHash reads back into `state`: only what differs from the defaults. */
export function hashFromState(state, presets) {
  const defaults = defaultState(presets, state.method);
  const params = [];
  if (state.seed !== undefined) params.push(["seed", String(state.seed)]);
  if (state.method !== CHOICES.method.def) params.push(["method", state.method]);
  for (const key of [...Object.keys(FIELDS), ...Object.keys(CHOICES), ...Object.keys(FLAGS)]) {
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

/** The StageConfig part of `trainConfig`: what can change while training runs. */
export function stageConfig(state, presets) {
  return trainConfig(state, presets).stages;
}

/** A fresh random seed, short enough to read and type back. */
export function randomSeed() {
  return Math.floor(Math.random() * 2 ** 32);
}
