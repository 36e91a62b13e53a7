// The simulation thread: training, watching, racing, driving and evaluation all run here, so the
// page's thread only draws. Training is paced by the worker's own clock, not by
// requestAnimationFrame, so it keeps going in a background tab. The page sends the commands of
// protocol.js (one handler each, below); the worker sends back its events: frame snapshots (car
// views read through typed-array views of wasm memory, then copied), track geometry when the
// track changes, episode logs, stats, evaluation progress and reports, and errors.
import { COMMAND, EVENT, STARTUP } from "./protocol.js";
import init, {
  WasmEvaluator, WasmRace, WasmTrainer, agentInfo, capWarning, carShape, carViewFields, catalogue, compareBudget, configSchema, lastPanic, paperTable,
  presetConfig, trackGeometry,
} from "./pkg/ensemble_racer.js";

const FRAME_MS = 16; // snapshot rate while drawing, ≈ 60 per second
const SLICE_S = 0.03; // one training slice at maximum speed
const EVAL_SLICE_MS = 30;
const LOG_FLUSH_MS = 150;
const WATCH_MAX_STEPS = 1000; // gym's TimeLimit
const DRIVE_MAX_S = 3600;
const RESTART_PAUSE_MS = 1500;
const SPEED = { realtime: 1, "4x": 4 };
const REPLAY_EVERY_MS = 1000; // at most one finished episode's path per second to the page

let wasm;
let constants = null; // the catalogue's constants (ticks per second, layouts), once the facade has loaded
let trainer = null;
let race = null;
let evaluator = null;
let mode = "idle"; // idle | train | watch | race | drive
let training = false; // the trainer runs when mode is train and this is set
let stopAfterEpisode = false;
let sim = "max";
let drawEvery = 10;
let wantScene = false; // draw the agent's-eye picture while training (the CNN method)
let frames = true; // send frames and replays (a compared run's worker sends none)
let raceScene = false; // … and of car 0 in a race (a CNN agent drives it)
let keys = [0, 0, 0];
let armed = true; // driving yourself: the clock starts with the first key, as in gym's play loop
let raceSpec = null; // how to rebuild the race for the next episode of watch mode
let pendingLogs = [];
let lastFlush = 0;
let lastFrame = 0;
let lastTick = 0;
let tickDebt = 0;
let sentTrack = null;
let restartAt = 0;
let stats = { t: 0, episodes: 0, steps: 0, updates: 0 };
let trainedMs = 0; // wall time this worker has trained the run (pauses, watches and evaluations excluded)
let stepsAtAdopt = 0; // the run's env steps when this worker took it on (a restored run has some)
let lastLoop = 0;
let lastReplay = { episode: -1, t: 0 };

const post = (msg, transfer) => self.postMessage(msg, transfer ?? []);

function reportError(err, context) {
  // A trap (a Rust panic, whose message is in lastPanic, or an abort without one) leaves the
  // instance unusable: the error is fatal and the page restarts the worker.
  const trapped = err instanceof WebAssembly.RuntimeError;
  const panic = trapped ? lastPanic() : "";
  post({ type: EVENT.ERROR, context, message: panic || err?.message || String(err), fatal: trapped });
}

function geometryMessage(geometry, key) {
  const msg = {
    type: EVENT.TRACK, key,
    tiles: geometry.tiles, kerbs: geometry.kerbs, kerbRed: geometry.kerbRed, floatsPerQuad: constants.floatsPerQuad,
    playfieldM: geometry.playfieldM, tileCount: geometry.tileCount,
    lengthM: geometry.lengthM, attempts: geometry.attempts,
  };
  geometry.free();
  return msg;
}

/** Posts the car views (and track when it changed) of whatever sim is active. */
function postFrame(now) {
  const source = mode === "train" ? trainer : race;
  if (!source) return;
  const key = mode === "train" ? `train-${trainer.episodesDone}` : `race-${raceSpec?.seed}-${raceSpec?.serial}`;
  if (mode === "train" && trainer.episodeSteps === 0) return; // between episodes: old track
  if (sentTrack !== key) {
    const msg = geometryMessage(mode === "train" ? trainer.geometry() : race.geometry(), key);
    if (mode !== "train") msg.movedOn = Boolean(raceSpec?.movedOn);
    post(msg);
    sentTrack = key;
  }
  // Each pointer is taken before `memory.buffer` is read: producing it may grow the memory,
  // which detaches earlier views.
  const viewPtr = source.viewPtr();
  const views = new Float64Array(wasm.memory.buffer, viewPtr, source.viewLen()).slice();
  const touchedPtr = source.touchedPtr();
  const touched = new Uint8Array(wasm.memory.buffer, touchedPtr, source.touchedLen()).slice();
  let scene = null;
  if (mode === "train" ? wantScene : raceScene) {
    const scenePtr = mode === "train" ? trainer.scenePtr() : race.scenePtr(0);
    scene = new Uint8Array(wasm.memory.buffer, scenePtr, constants.sceneLen).slice();
  }
  const frame = {
    type: EVENT.FRAME, mode, key, views, touched, scene,
    steps: mode === "train" ? trainer.episodeSteps : race.steps,
    // 1-based number of the episode on screen (a finished one until the next begins).
    episode: trainer ? trainer.episodesDone + (mode === "train" && trainer.termination !== "Running" ? 0 : 1) : 0,
    stage: trainer ? trainer.stage() : 1,
    termination: mode === "train" ? "Running" : race.termination,
    seats: raceSpec && mode !== "train" ? raceSpec.cars.map((c) => c.name) : ["training"],
  };
  post(frame, [views.buffer, touched.buffer].concat(scene ? [scene.buffer] : []));
  lastFrame = now;
}

function flushLogs(now, force) {
  if (!pendingLogs.length || (!force && now - lastFlush < LOG_FLUSH_MS)) return;
  post({ type: EVENT.LOGS, logs: pendingLogs });
  pendingLogs = [];
  lastFlush = now;
}

function postStats(now) {
  if (now - stats.t < 1000 || !trainer) return;
  const dt = (now - stats.t) / 1000;
  post({
    type: EVENT.STATS,
    episodesPerS: (trainer.episodesDone - stats.episodes) / dt,
    stepsPerS: (trainer.totalSteps - stats.steps) / dt,
    updatesPerS: (trainer.updates - stats.updates) / dt,
    episodes: trainer.episodesDone, steps: trainer.totalSteps, updates: trainer.updates, finished: trainer.finished,
    training: training && mode === "train", trainSeconds: trainedMs / 1000, trainSteps: trainer.totalSteps - stepsAtAdopt,
  });
  stats = { t: now, episodes: trainer.episodesDone, steps: trainer.totalSteps, updates: trainer.updates };
}

/** Ticks owed since the last call at `speed`× real time (at most a quarter second's worth). */
function ticksDue(now, speed) {
  const perS = constants.ticksPerS * speed;
  tickDebt = Math.min(tickDebt + ((now - lastTick) / 1000) * perS, perS / 4);
  lastTick = now;
  const n = Math.floor(tickDebt);
  tickDebt -= n;
  return n;
}

function trainSlice(now) {
  const before = trainer.episodesDone;
  let logs;
  if (stopAfterEpisode) {
    // One tick at a time, so that training stops exactly at the end of the episode.
    logs = [];
    const end = now + SLICE_S * 1000;
    while (trainer.episodesDone === before && !trainer.finished && performance.now() < end) {
      logs.push(...JSON.parse(trainer.run(1)));
    }
  } else {
    logs = JSON.parse(sim === "max" ? trainer.runFor(SLICE_S) : trainer.run(ticksDue(now, SPEED[sim])));
  }
  if (logs.length) pendingLogs.push(...logs);
  if (sim === "max" && frames) postReplay(now);
  if (trainer.finished || (stopAfterEpisode && trainer.episodesDone > before)) {
    training = false;
    stopAfterEpisode = false;
    flushLogs(now, true); // the page counts every episode before it hears of the pause
    post({ type: EVENT.PAUSED, finished: trainer.finished, fingerprint: trainer.fingerprint() });
  }
}

/**
 * At maximum speed most episodes are not drawn live: the page replays the latest finished one
 * from its path (car 0's pose after each tick) on its own track instead.
 */
function postReplay(now) {
  const episode = trainer.lastPathEpisode;
  if (episode <= lastReplay.episode || now - lastReplay.t < REPLAY_EVERY_MS) return;
  const path = trainer.lastPath();
  const geometry = geometryMessage(trainer.lastPathGeometry(), `replay-${episode}`);
  post({ type: EVENT.REPLAY, episode: episode + 1, path, geometry }, [path.buffer]);
  lastReplay = { episode, t: now };
}

function drawingThisEpisode() {
  if (mode !== "train" || sim !== "max" || !training) return true;
  return trainer.episodesDone % drawEvery === 0;
}

function raceSlice(now) {
  if (restartAt) {
    if (now >= restartAt) startRace({ ...raceSpec, seed: raceSpec.seed + 1, movedOn: true });
    return;
  }
  if (!armed) {
    lastTick = now;
    return;
  }
  // Watching honours the 4× setting; racing and driving stay in real time for the human.
  const n = ticksDue(now, mode === "watch" ? SPEED[sim] ?? 1 : 1);
  for (let i = 0; i < n; i++) {
    if (race.step(Float32Array.from(keys))) {
      postFrame(now);
      post({ type: EVENT.RACE_OVER, kind: mode, seed: raceSpec.seed, termination: race.termination, steps: race.steps,
        results: JSON.parse(race.resultsJson()) });
      if (mode === "watch") restartAt = now + RESTART_PAUSE_MS;
      else mode = "idle";
      return;
    }
  }
}

function evalSlice(now) {
  const end = now + EVAL_SLICE_MS;
  while (!evaluator.finished && performance.now() < end) evaluator.run(200);
  post({ type: EVENT.EVAL_PROGRESS, progress: evaluator.progress });
  if (evaluator.finished) {
    post({ type: EVENT.EVAL_DONE, report: JSON.parse(evaluator.reportJson()), config: JSON.parse(evaluator.configJson()) });
    evaluator.free();
    evaluator = null;
  }
}

let scheduled = false;
const channel = new MessageChannel();
channel.port1.onmessage = loop;

/** Runs again at once when there is work at full speed, else on the next ~frame. */
function schedule() {
  if (scheduled) return;
  scheduled = true;
  const busy = evaluator || (mode === "train" && training && sim === "max");
  if (busy) channel.port2.postMessage(0);
  else setTimeout(loop, 8);
}

function loop() {
  scheduled = false;
  const now = performance.now();
  try {
    // A gap longer than a slice (a throttled tab) is not counted as training time.
    if (!evaluator && mode === "train" && training) trainedMs += Math.min(now - lastLoop, 250);
    lastLoop = now;
    if (evaluator) evalSlice(now);
    else if (mode === "train" && training) trainSlice(now);
    else if (race && (mode === "watch" || mode === "race" || mode === "drive")) raceSlice(now);
    if (frames && now - lastFrame >= FRAME_MS && mode !== "idle" && drawingThisEpisode()) postFrame(now);
    flushLogs(now, !training);
    postStats(now);
  } catch (err) {
    reportError(err, mode);
    training = false;
    if (mode !== "train") mode = "idle";
    if (err instanceof WebAssembly.RuntimeError) return; // the page restarts the worker
  }
  if (evaluator || mode !== "idle") schedule();
}

function startRace(spec) {
  const next = new WasmRace(spec.grassEnds, spec.maxSteps);
  try {
    for (const car of spec.cars) {
      if (car.kind === "human") next.addHuman();
      else if (car.kind === "trainer") next.addTrainerAgent(trainer);
      else next.addAgent(car.json);
    }
    next.start(spec.seed);
  } catch (err) {
    next.free();
    throw err;
  }
  race?.free();
  race = next;
  raceSpec = { ...spec, serial: (raceSpec?.serial ?? 0) + 1 };
  restartAt = 0;
  lastTick = performance.now();
  tickDebt = 0;
}

/** Makes `next` the run the worker trains and tells the page its config and cap. */
function adopt(next) {
  trainer?.free();
  trainer = next;
  stats = { t: performance.now(), episodes: trainer.episodesDone, steps: trainer.totalSteps, updates: trainer.updates };
  trainedMs = 0;
  stepsAtAdopt = trainer.totalSteps;
  lastReplay = { episode: -1, t: 0 };
  post({ type: EVENT.TRAINER, config: JSON.parse(trainer.configJson()) });
  // The one channel the page's cap status listens to (also after every STAGES).
  post({ type: EVENT.CAP, speedCap: trainer.speedCap() });
}

// One handler per COMMAND of protocol.js, which documents each one's fields.
const handlers = {
  [COMMAND.TRAIN]({ config, resume }) {
    if (!trainer || !resume) adopt(new WasmTrainer(JSON.stringify(config)));
    mode = "train";
    training = true;
    lastTick = lastLoop = performance.now();
    tickDebt = 0;
  },
  [COMMAND.RESTORE]({ agent, logs }) {
    adopt(WasmTrainer.fromAgent(agent, JSON.stringify(logs)));
    post({ type: EVENT.RESTORED, episodes: trainer.episodesDone, finished: trainer.finished });
  },
  [COMMAND.PAUSE]() {
    if (!training) return;
    training = false;
    flushLogs(performance.now(), true); // the page counts every episode before it hears of the pause
    post({ type: EVENT.PAUSED, finished: trainer.finished, fingerprint: trainer.fingerprint() });
  },
  [COMMAND.MORE]({ episodes }) {
    if (!trainer) throw new Error("train first: there is no run to extend");
    trainer.addEpisodes(episodes);
    post({ type: EVENT.TRAINER, config: JSON.parse(trainer.configJson()) });
  },
  [COMMAND.STEP_EPISODE]({ config }) {
    handlers[COMMAND.TRAIN]({ config, resume: true });
    stopAfterEpisode = true;
  },
  [COMMAND.RESET]() {
    trainer?.free();
    trainer = null;
    training = false;
    pendingLogs = [];
    if (mode === "train") mode = "idle";
    post({ type: EVENT.TRAINER, config: null });
  },
  [COMMAND.STAGES]({ stages }) {
    if (!trainer) return;
    trainer.setStages(JSON.stringify(stages));
    post({ type: EVENT.CAP, speedCap: trainer.speedCap() });
  },
  [COMMAND.SETTINGS](msg) {
    if (msg.sim) sim = msg.sim;
    if (msg.drawEvery) drawEvery = msg.drawEvery;
    if (msg.wantScene !== undefined) wantScene = msg.wantScene;
    if (msg.frames !== undefined) frames = Boolean(msg.frames);
  },
  [COMMAND.RACE]({ cars, seed, grassEnds, kind, scene }) {
    if (cars.some((c) => c.kind === "trainer") && !trainer) {
      throw new Error("train an agent first (or pick a pretrained one)");
    }
    training = false;
    const maxSteps = kind === "drive" ? DRIVE_MAX_S * constants.ticksPerS : WATCH_MAX_STEPS;
    startRace({ cars, seed, grassEnds, maxSteps });
    if (kind === "watch") {
      const [car] = cars;
      const cap = car.kind === "trainer" ? trainer.speedCap() : JSON.parse(agentInfo(car.json)).speed_cap;
      post({ type: EVENT.WATCHING, name: car.name, speedCap: Number.isFinite(cap) ? cap : null });
    }
    mode = kind;
    armed = kind !== "drive";
    raceScene = Boolean(scene);
  },
  [COMMAND.STOP]() {
    if (mode !== "train") mode = "idle";
    training = false;
  },
  [COMMAND.KEYS]({ action }) {
    keys = action;
    if (action.some((a) => a !== 0)) armed = true;
  },
  [COMMAND.EVALUATE]({ source, json, episodes, seedStart, grassEnds }) {
    if (source === "trainer" && !trainer) {
      throw new Error("train first: there is no agent training here yet (or pick a pretrained one)");
    }
    evaluator?.free();
    evaluator = source === "trainer"
      ? WasmEvaluator.forTrainer(trainer, episodes, seedStart, grassEnds)
      : WasmEvaluator.forAgent(json, episodes, seedStart, grassEnds);
  },
  [COMMAND.SAVE]({ purpose }) {
    if (!trainer) throw new Error("nothing trained yet");
    flushLogs(performance.now(), true); // the page keeps the logs the agent file counts
    post({ type: EVENT.AGENT, purpose, json: trainer.agentJson() });
  },
  [COMMAND.INSPECT]({ json, name, purpose }) {
    post({ type: EVENT.INSPECTED, name, purpose, json, info: JSON.parse(agentInfo(json)) });
  },
  [COMMAND.CAP_WARNING]({ speedCap, lengthM }) {
    post({ type: EVENT.CAP_WARNING, text: speedCap > 0 ? capWarning(speedCap, WATCH_MAX_STEPS, lengthM) : "" });
  },
  [COMMAND.GEOMETRY]({ seed }) {
    post(geometryMessage(trackGeometry(seed), `seed-${seed}`));
  },
  [COMMAND.COMPARE_BUDGET]({ configs }) {
    post({ type: EVENT.COMPARE_BUDGET, configs, fit: JSON.parse(compareBudget(JSON.stringify(configs))) });
  },
};

self.onmessage = (event) => {
  const msg = event.data;
  try {
    // Only the handlers' own names: "constructor" or "toString" is no command.
    if (!Object.hasOwn(handlers, msg?.type)) throw new Error(`the worker has no command ${JSON.stringify(msg?.type)}`);
    handlers[msg.type](msg);
  } catch (err) {
    reportError(err, msg?.type);
  }
  schedule();
};

// A promise, not a top-level await: bundlers emit workers in formats (iife) that have none.
init().then((instance) => {
  wasm = instance;
  const library = JSON.parse(catalogue());
  constants = library.constants;
  const presets = Object.fromEntries(library.methods.map((m) => [m.name, JSON.parse(presetConfig(m.name))]));
  const fields = Object.fromEntries(carViewFields().map((name, i) => [name, i]));
  post({ type: EVENT.READY, presets, schema: JSON.parse(configSchema()), catalogue: library, shape: carShape(), fields,
    paperRows: JSON.parse(paperTable()) });
}).catch((err) => {
  post({ type: EVENT.ERROR, context: STARTUP, message: `could not start the simulation: ${err.message}`, fatal: true });
});
