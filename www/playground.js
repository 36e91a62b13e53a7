// The embeddable playground: `mountPlayground(element, options)` builds the whole UI inside
// `element`, starts the simulation worker and draws what it reports. The page (main.js) and
// embed.html both use it.
//
// options:
//   hash      keep the state in location.hash (default true on the page, false when embedded)
//   state     initial settings as a hash string, e.g. "#method=bootstrap&controls=0"
//   base      URL of the folder holding worker.js and pkg/, relative to the page (default: this
//             module's folder)
//   agents    URL of the folder holding index.json and the agent files, relative to the page
//             (default: base + "agents/"; null: no pretrained agents)
//   storage   keep the last agent and settings in localStorage (default true)
//   autoplay  watch the best pretrained agent at once (default true)
// Returns { store, destroy() }.
import { drawCurves, drawInsight, ghostColour, logMarks, summarise } from "./charts.js";
import { button, choiceField, driverInput, el, formulas, keyboardDriver, numberField, touchPad } from "./controls.js";
import { MEMBER_COLOURS, carColour, carsFromViews, drawFrame, drawScene, overviewView, trackLayer } from "./render.js";
import {
  METHODS, applySchema, createStore, defaultState, hashFromState, hashProblems, randomSeed, stageConfig, stateFromHash, trainConfig,
} from "./state.js";

const STORAGE_AGENT = "ensemble-racer:agent";
const STORAGE_SETTINGS = "ensemble-racer:settings";
const STORAGE_GHOSTS = "ensemble-racer:runs";
const MAX_GHOSTS = 6;
const GHOST_MIN_EPISODES = 5;
// At maximum speed most episodes are not drawn live; the latest finished one is replayed at this
// many times real time, with its path, whenever no live frame has come for LIVE_FRESH_MS.
const REPLAY_SPEED = 4;
const REPLAY_HOLD_TICKS = 40;
const LIVE_FRESH_MS = 400;
const NARROW_TRACK_PX = 600;
const EVAL_EPISODES = 100;
// Evaluation tracks: seeds 0–99, as `racer eval` and the pretrained agents' metrics use. Training
// tracks live above 2^63 and `--keep-best` selects agents on seeds from 1,000,000, so no agent was
// trained or chosen on these.
const EVAL_SEED_START = 0;
// How episodes and runs end, in plain words.
const ENDINGS = {
  Lap: "lap finished", AllTilesVisited: "lap finished", Grass: "left the road", TimeLimit: "time limit (1000 ticks)",
  OutOfBounds: "off the playfield", Stalled: "stalled", AllDone: "every car's run has ended", Running: "still going",
};
const AUTOPLAY_ORDER = ["laps", "gym-best", "ensemble", "multistage", "bootstrap", "sensor", "cnn"];

// Plain words for the page's jargon: shown as the title of each term and in the glossary.
export const GLOSSARY = {
  tick: "One simulation step: 1/50 of a second. An episode lasts at most 1000 ticks (20 s).",
  "gym score": "CarRacing's own score: +1000 spread over the track's tiles (a full lap pays 1000), −0.1 per tick. A lap in 800 ticks scores 920.",
  "stage reward": "What the agent is paid while it learns (the paper's f1 or f2, or the laps recipe's progress reward); not the gym score.",
  ψ: "ψ (psi): the car's heading angle, in radians.",
  "length": "Episode length: ticks until the car left the road or the 1000-tick limit.",
  DDPG: "Deep Deterministic Policy Gradient: an actor net picks the action, a critic net scores it, both learn from replayed experience.",
  TD3: "Twin Delayed DDPG: DDPG with two critics (the lower estimate counts) and a slower actor; steadier learning.",
  MADDPG: "Multi-agent DDPG: each actor's critic sees every actor's action. The paper uses it to train an ensemble of actors driving one car.",
  "Table V": "The paper's results table: episode length, reward and speed of each method on unseen tracks.",
  "Fig. 4": "The paper's plots of what the agent does in each state: speed → gas, angle to the road → steer, off-centre → steer.",
  "speed cap": "While the car is faster than the cap the gas is cut. The paper's training aid; a cap below about 55 m/s cannot finish a lap in 1000 ticks.",
  episode: "One drive from the start line until the car leaves the road, finishes its lap, or 1000 ticks pass.",
};

function layout() {
  const out = (name, text = "") => el("output", { "data-out": name, "aria-live": "polite", text });
  const root = el("div", { class: "er-root" });
  const term = (word, text = word) => `<abbr class="term" title="${GLOSSARY[word]}">${text}</abbr>`;
  root.innerHTML = `
    <section class="er-stage" aria-label="Track and learning curves">
      <div class="er-view">
        <canvas class="er-track" width="1200" height="680" aria-label="Track"></canvas>
        <p class="er-badge" data-out="badge"></p>
        <figure class="er-scene" hidden>
          <canvas width="96" height="84" aria-label="What the CNN agent sees"></canvas>
          <figcaption>agent's view, 84 × 96</figcaption>
        </figure>
        <p class="er-legend" hidden>arrows: each member's proposed action · white: the executed mean · dashed: braking</p>
      </div>
      <div class="er-actions" data-slot="actions" aria-label="Main actions"></div>
      <div class="er-touch-slot" data-slot="touch" hidden></div>
      <div class="er-cars" data-out="car-legend" aria-label="Which car is which"></div>
      <div data-out="members" aria-label="Each ensemble member's proposed action"></div>
      <div class="er-status" data-slot="status"></div>
      <p class="er-key muted">Blue tiles: visited by a car · black edge: outside the playfield (a car there ends
        its episode) · ${term("tick", "ticks")}: 1/50 s</p>
      <p class="er-error" role="alert" hidden></p>
      <div class="er-race" data-out="race-result" aria-live="polite"></div>
      <h2>Learning curves <small>(dots: episodes, red: mean of the last 20, dashed: stage or setting changed)</small></h2>
      <canvas class="er-curves" aria-label="Learning curves"></canvas>
      <p class="muted er-curves-key">Per training episode: the ${term("stage reward")} the agent is paid, the
        ${term("gym score")}, the share of the track's tiles it visited (100 % = a lap), its ${term("length")} in
        ${term("tick", "ticks")} and its mean speed.</p>
      <div class="er-ghosts" data-slot="ghosts"></div>
      <h2>Evaluation <small>(${term("Table V")} metrics on ${EVAL_EPISODES} unseen tracks, and ${term("Fig. 4")})</small></h2>
      <div class="er-eval" data-slot="eval"></div>
      <canvas class="er-insight" aria-label="State to action plots (Fig. 4)" hidden></canvas>
      <details class="er-glossary"><summary>What the words on this page mean</summary><dl></dl></details>
    </section>
    <aside class="er-panel" aria-label="Controls" data-slot="panel"></aside>`;
  const dl = root.querySelector(".er-glossary dl");
  for (const [word, text] of Object.entries(GLOSSARY)) dl.append(el("dt", { text: word }), el("dd", { text }));
  const status = root.querySelector("[data-slot=status]");
  status.append(out("episodes", "no training yet"), out("eta"), out("visited"), out("cap"), out("rate"), out("telemetry"),
    out("track-info"), out("eval-summary"));
  return { root, out };
}

/** Mounts the playground into `element`; see the options above. */
export function mountPlayground(element, options = {}) {
  // What the caller gives is relative to the page; the defaults to this module (a bundler may
  // replace this module's URL by its source file's, so bundled pages pass `agents`).
  const here = import.meta.url;
  const base = options.base === undefined ? new URL(".", here) : new URL(options.base, document.baseURI);
  const agentsBase = options.agents === null ? null
    : options.agents === undefined ? new URL("agents/", base) : new URL(options.agents, document.baseURI);
  const useHash = options.hash ?? false;
  const storage = options.storage ?? true;
  const { root } = layout();
  element.replaceChildren(root);
  const $ = (sel) => root.querySelector(sel);
  const outEl = (name) => root.querySelector(`[data-out=${name}]`);
  const canvas = $(".er-track");
  const errorBox = $(".er-error");
  const sceneFigure = $(".er-scene");
  const curvesCanvas = $(".er-curves");
  const insightCanvas = $(".er-insight");

  let worker = null;
  let store = null;
  let presets = null;
  let shape = null;
  let fields = null;
  let scene = null; // { key, geometry, view, layer }
  let frame = null; // the latest frame from the worker
  let logs = [];
  let curvesDirty = true;
  let trainerConfig = null; // the config the worker's trainer was built with, or null
  let running = "idle";
  let evalLabel = ""; // which agent the evaluation in progress is of
  const agents = new Map(); // name → { label, json?, file?, source, info }
  let destroyed = false;
  let initialHash = ""; // the settings the page started from
  let finished = false; // the run has trained every episode it was given
  let evalStarted = 0;
  let trainStats = null; // the latest worker stats while training
  let settingMarks = []; // [{ x, label }]: reward edits while training
  let ghosts = []; // earlier runs: [{ label, summary, hidden }]
  let raceHasHuman = false;
  let replay = null; // { episode, points, scene, start }: the finished episode being replayed
  let nextReplay = null; // the newest one, shown when the current replay ends
  let liveFrameAt = 0;
  let syncingSeed = false; // the seed field follows a watch that moved on to the next track
  const driving = driverInput((action) => send({ type: "keys", action }));

  function showError(message) {
    errorBox.textContent = message;
    errorBox.hidden = false;
  }
  function clearError() {
    errorBox.hidden = true;
  }
  const send = (msg) => worker?.postMessage(msg);

  // ---------------------------------------------------------------- worker
  function startWorker() {
    // The literal `new URL("./worker.js", import.meta.url)` is what bundlers (Vite, webpack,
    // Rollup) recognise and emit the worker for; a computed URL only when `base` is given.
    worker = options.base === undefined
      ? new Worker(new URL("./worker.js", import.meta.url), { type: "module" })
      : new Worker(new URL("worker.js", base), { type: "module" });
    worker.onmessage = (event) => onMessage(event.data);
    worker.onerror = (event) => showError(`simulation worker failed: ${event.message ?? "unknown error"}`);
  }

  const onMessageHandlers = {
    ready(msg) {
      const first = !presets;
      if (first) applySchema(msg.schema);
      presets = msg.presets;
      shape = msg.shape;
      fields = msg.fields;
      if (first) init();
      else {
        // A restarted worker: settings are kept, the run is gone.
        trainerConfig = null;
        updateButtons();
      }
    },
    track(msg) {
      const view = overviewView(canvas, msg.tiles);
      scene = { key: msg.key, geometry: msg, view, layer: trackLayer(canvas, view, msg) };
      outEl("track-info").textContent = `${msg.tileCount} tiles · ${msg.lengthM.toFixed(0)} m · ` +
        `${msg.attempts} attempt${msg.attempts === 1 ? "" : "s"}`;
      // Keys are "seed-<seed>", "race-<seed>-<serial>" or "train-<episode>".
      const [kind, seed] = msg.key.split("-");
      canvas.dataset.seed = kind === "train" ? "" : seed;
      // Watch moves on to the next track after each episode: the seed field follows it.
      if (kind === "race" && running === "watch" && Number(seed) !== store.get().seed) {
        syncingSeed = true;
        store.set({ seed: Number(seed) });
        syncingSeed = false;
      }
      requestCapWarning();
    },
    "cap-warning"(msg) {
      const o = outEl("cap-warning");
      o.textContent = msg.text;
      o.hidden = !msg.text;
    },
    frame(msg) {
      // Frames of a watch still in flight when Train was pressed are not what trains.
      if (running === "train" && msg.mode !== "train") return;
      frame = msg;
      if (msg.mode === "train") liveFrameAt = performance.now();
    },
    logs(msg) {
      logs.push(...msg.logs);
      curvesDirty = true;
      showEpisodes();
      showEta();
    },
    stats(msg) {
      trainStats = msg;
      showEta();
      const o = outEl("rate");
      o.textContent = `worker: ${msg.episodesPerS.toFixed(1)} episodes/s · ${Math.round(msg.stepsPerS)} steps/s`;
      o.dataset.episodesPerS = msg.episodesPerS.toFixed(2);
      o.dataset.stepsPerS = msg.stepsPerS.toFixed(0);
      o.dataset.updatesPerS = msg.updatesPerS.toFixed(0);
      o.dataset.steps = String(msg.steps);
      o.dataset.updates = String(msg.updates);
    },
    cap(msg) {
      showCap(msg.speedCap);
    },
    replay(msg) {
      // Kept as it came: most are replaced by a newer one before they are shown.
      if (!replay) startReplay(msg);
      else nextReplay = msg;
    },
    trainer(msg) {
      const previous = trainerConfig;
      trainerConfig = msg.config;
      // Once the person trains, Watch and Evaluate are about the agent trained here.
      if (msg.config) agentSelect().value = "current";
      if (msg.config) finished = false;
      if (!msg.config) {
        // Reset: the run, its car and its numbers are gone; its curves stay as a ghost.
        keepGhost(previous);
        replay = null;
        nextReplay = null;
        settingMarks = [];
        trainStats = null;
        finished = false;
        outEl("eta").textContent = "";
        logs = [];
        curvesDirty = true;
        if (frame?.mode === "train") frame = null;
        outEl("episodes").textContent = "no training yet";
        for (const name of ["rate", "cap", "visited", "telemetry"]) outEl(name).textContent = "";
      }
      updateButtons();
    },
    paused(msg) {
      running = "idle";
      updateButtons();
      if (storage) send({ type: "save", purpose: "store" });
      finished = Boolean(msg.finished);
      if (msg.finished) outEl("eta").textContent = "";
      showEpisodes();
      updateButtons();
    },
    "race-over"(msg) {
      const o = outEl("telemetry");
      o.dataset.termination = msg.termination;
      if (msg.results?.length > 1 || msg.kind === "race") showRaceResults(msg);
      if (running === "race" || running === "drive") {
        running = "idle";
        updateButtons();
      }
    },
    "eval-progress"(msg) {
      const bar = $(".er-eval progress");
      bar.value = msg.progress;
      bar.textContent = `${Math.round(100 * msg.progress)}%`;
      const elapsed = (performance.now() - evalStarted) / 1000;
      const left = msg.progress > 0.02 ? (elapsed * (1 - msg.progress)) / msg.progress : NaN;
      outEl("eval-summary").textContent = `evaluating ${Math.round(100 * msg.progress)} %` +
        (Number.isFinite(left) ? ` · about ${duration(left)} left` : "");
    },
    "eval-done"(msg) {
      showReport(msg.report);
      $("[data-action=evaluate]").disabled = false;
    },
    agent(msg) {
      if (msg.purpose === "download") download(msg.json);
      else if (msg.purpose === "store") {
        try {
          localStorage.setItem(STORAGE_AGENT, msg.json);
        } catch {
          // Quota exceeded (large ensembles): the download button still works.
        }
        addAgent("last-trained", { label: "last trained here (saved)", json: msg.json, source: "trained" });
      }
    },
    inspected(msg) {
      clearError();
      addAgent(`upload-${msg.name}`, { label: `${msg.name} (uploaded)`, json: msg.json, source: "uploaded", info: msg.info });
      agentSelect().value = `upload-${msg.name}`;
      showAgentInfo(msg.info, "uploaded");
    },
    error(msg) {
      const what = { inspect: "Could not load the agent file", train: "Could not start training",
        stages: "The worker refused the reward settings", race: "Could not start",
        evaluate: "Could not evaluate", start: "Simulation" }[msg.context] ?? "Error";
      showError(`${what}: ${msg.message}`);
      if (msg.context === "train" || msg.context === "stepEpisode") running = "idle";
      if (msg.context === "evaluate") $("[data-action=evaluate]").disabled = false;
      updateButtons();
      if (msg.fatal && msg.context !== "start") {
        // The wasm instance trapped: start a fresh worker so the page keeps working.
        worker.terminate();
        running = "idle";
        startWorker();
        showError(`The simulation crashed: ${msg.message} (restarted; training progress was lost)`);
      }
    },
  };

  function onMessage(msg) {
    onMessageHandlers[msg.type]?.(msg);
  }

  // ---------------------------------------------------------------- agents
  function agentSelect() {
    return $("select[data-key=agent]");
  }
  function addAgent(name, agent) {
    agents.set(name, { ...agents.get(name), ...agent });
    const select = agentSelect();
    let option = [...select.options].find((o) => o.value === name);
    if (!option) {
      option = el("option", { value: name });
      select.append(option);
    }
    option.textContent = agent.label;
    if (agent.source === "pretrained") {
      option.title = "Its mean over 100 unseen tracks: episode length in ticks (50 ticks = 1 s, 1000 at most) and gym score (1000 per lap − 0.1 per tick).";
    }
  }
  async function agentJson(name) {
    const agent = agents.get(name);
    if (!agent) throw new Error(`no agent named ${name}`);
    if (!agent.json) {
      const response = await fetch(new URL(agent.file, agentsBase));
      if (!response.ok) throw new Error(`${agent.file}: HTTP ${response.status}`);
      agent.json = await response.text();
    }
    return agent.json;
  }
  function showAgentInfo(info, source) {
    const m = info.summary?.evaluation;
    const metrics = m ? ` · on unseen tracks: ${m.avg_length.toFixed(0)} ticks, ${m.avg_speed.toFixed(1)} m/s, gym score ${m.avg_gym_score.toFixed(0)}` : "";
    $("[data-out=agent-info]").textContent = `${source}: ${METHODS[info.method]?.label ?? info.method}, ` +
      `${info.members} member${info.members === 1 ? "" : "s"}, ${info.summary.episodes} episodes${metrics}`;
  }
  async function loadManifest() {
    if (!agentsBase) return [];
    try {
      const response = await fetch(new URL("index.json", agentsBase));
      if (!response.ok) return [];
      const manifest = await response.json();
      for (const entry of manifest.agents ?? []) {
        const metrics = entry.metrics
          ? ` · ${Math.round(entry.metrics.avg_length)} ticks, gym score ${Math.round(entry.metrics.avg_gym_score)}` : "";
        // `key` tells apart two agents of one method (default: the method).
        addAgent(`pretrained-${entry.key ?? entry.method}`, {
          label: `pretrained ${entry.label ?? METHODS[entry.method]?.label ?? entry.method}${metrics}`,
          name: `pretrained ${entry.label ?? METHODS[entry.method]?.label ?? entry.method}`,
          file: entry.file, source: "pretrained", method: entry.method,
        });
      }
      return manifest.agents ?? [];
    } catch (err) {
      showError(`Could not read the pretrained agents: ${err.message}`);
      return [];
    }
  }

  // ---------------------------------------------------------------- actions
  function config() {
    return trainConfig(store.get(), presets);
  }
  function setRunning(what) {
    running = what;
    updateButtons();
  }
  function train() {
    clearError();
    // Whatever was on screen (a pretrained agent being watched) is not what trains: drop it, so
    // the badge says "training live" from the first moment.
    frame = null;
    send({ type: "train", config: config(), resume: true });
    setRunning("train");
  }
  async function race(kind) {
    clearError();
    const state = store.get();
    let cars;
    try {
      if (kind === "drive") cars = [{ kind: "human", name: "you" }];
      else if (kind === "watch") cars = [await seatFor(agentSelect().value)];
      else cars = await raceCars();
    } catch (err) {
      showError(err.message);
      return;
    }
    if (!cars.length) {
      showError("Pick at least one car for the race (at most 4).");
      return;
    }
    $("[data-out=race-result]").textContent = "";
    raceHasHuman = cars.some((c) => c.kind === "human");
    // The worker runs one thing at a time: watching, racing or driving pauses training. Say so.
    const pausedTraining = running === "train";
    send({ type: "race", kind, cars, seed: state.seed, grassEnds: kind === "drive" ? false : state.grassEnds,
      scene: cars[0].method === "cnn" });
    setRunning(kind);
    if (pausedTraining) outEl("episodes").textContent += ` · training paused while you ${kind}; press Continue training to go on`;
  }
  async function seatFor(name) {
    if (name === "current") return { kind: "trainer", name: "training live", method: trainerConfig?.method };
    const agent = agents.get(name);
    return { kind: "agent", json: await agentJson(name), name: agent.name ?? agent.label, source: agent.source,
      method: agent.method ?? agent.info?.method };
  }
  async function raceCars() {
    const picks = [...root.querySelectorAll("[data-race] input:checked")].map((i) => i.value);
    if (picks.length > 4) throw new Error("A race has at most 4 cars: untick some.");
    const cars = [];
    for (const pick of picks) {
      cars.push(pick === "you" ? { kind: "human", name: "you" } : await seatFor(pick));
    }
    return cars;
  }
  function download(json) {
    const blob = new Blob([json], { type: "application/json" });
    const a = el("a", { href: URL.createObjectURL(blob), download: `${store.get().method}-agent.json` });
    root.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  }
  /** The run's progress line: episodes, the last one's result, whether the run has finished. */
  function showEpisodes() {
    const o = outEl("episodes");
    const last = logs[logs.length - 1];
    if (!last) return;
    o.textContent = `${logs.length} / ${trainerConfig?.episodes ?? "?"} episodes trained · last: ${last.length} ticks, ` +
      `gym ${last.gym_score.toFixed(0)}, ${Math.round(100 * last.tiles_fraction)} % of the tiles` +
      (finished ? " · finished" : "");
    o.dataset.episodes = String(logs.length);
  }
  /** Seconds as "40 s", "3 min", "1 h 20 min". */
  function duration(seconds) {
    if (seconds < 90) return `${Math.max(1, Math.round(seconds))} s`;
    if (seconds < 5400) return `${Math.round(seconds / 60)} min`;
    return `${Math.floor(seconds / 3600)} h ${Math.round((seconds % 3600) / 60)} min`;
  }
  /** How long the run's remaining episodes take at the worker's measured rate. */
  function showEta() {
    const o = outEl("eta");
    const total = trainerConfig?.episodes;
    const rate = trainStats?.episodesPerS;
    if (running !== "train" || !total || !(rate > 0)) {
      o.textContent = "";
      return;
    }
    const left = Math.max(0, total - logs.length);
    o.textContent = left ? `about ${duration(left / rate)} left at ${rate < 1 ? rate.toFixed(2) : rate.toFixed(1)} episodes/s` : "";
  }
  /** The ranked race: laps first (sooner is better), then tiles, then time; gym score shown. */
  function showRaceResults(msg) {
    const box = $("[data-out=race-result]");
    const names = frame?.seats ?? [];
    const rows = [...msg.results].sort((a, b) => a.place - b.place);
    const table = el("table", { class: "er-ranking" });
    table.append(el("caption", { text: `Race over after ${msg.steps} ticks (${(msg.steps / 50).toFixed(1)} s)` }));
    const head = el("tr");
    for (const h of ["#", "car", "result", "tiles", "time", "gym score"]) head.append(el("th", { text: h }));
    table.append(head);
    for (const r of rows) {
      const tr = el("tr", { "data-place": String(r.place), "data-ending": r.ending, "data-ticks": String(r.ticks) });
      const swatch = el("span", { class: "swatch" });
      swatch.style.background = carColour(shape, r.car);
      tr.append(el("td", { text: String(r.place) }), el("td", {}, swatch, names[r.car] ?? `car ${r.car + 1}`),
        el("td", { text: ENDINGS[r.ending] ?? r.ending }), el("td", { text: `${r.tiles} / ${r.tileCount}` }),
        el("td", { text: `${(r.ticks / 50).toFixed(1)} s` }), el("td", { text: r.gymScore.toFixed(0) }));
      table.append(tr);
    }
    box.replaceChildren(table);
  }
  /** The car colours of a race or watch with several cars, named. */
  function showCarLegend(live) {
    const box = $("[data-out=car-legend]");
    const names = live?.mode !== "train" && live?.seats?.length > 1 ? live.seats : [];
    if (box.dataset.names === names.join("|")) return;
    box.dataset.names = names.join("|");
    box.replaceChildren(...names.map((name, i) => {
      const swatch = el("span", { class: "swatch" });
      swatch.style.background = carColour(shape, i);
      return el("span", { class: "er-car" }, swatch, name);
    }));
  }

  // ---------------------------------------------------------------- earlier runs (ghosts)
  function loadGhosts() {
    if (!storage) return;
    try {
      const stored = JSON.parse(localStorage.getItem(STORAGE_GHOSTS) ?? "[]");
      if (Array.isArray(stored)) ghosts = stored.filter((g) => g?.label && g.summary?.xs).slice(-MAX_GHOSTS);
    } catch {
      ghosts = [];
    }
  }
  function saveGhosts() {
    if (!storage) return;
    try {
      localStorage.setItem(STORAGE_GHOSTS, JSON.stringify(ghosts));
    } catch {
      // Quota exceeded: the ghosts stay for this page load.
    }
  }
  /** Keeps the run's learning curves (20-episode means) as a labelled ghost line. */
  function keepGhost(run) {
    if (!run || logs.length < GHOST_MIN_EPISODES) return;
    const label = `${METHODS[run.method]?.label ?? run.method} · seed ${run.seed} · ${logs.length} episodes`;
    ghosts = ghosts.concat([{ label, summary: summarise(logs), hidden: false }]).slice(-MAX_GHOSTS);
    saveGhosts();
    showGhostLegend();
  }
  function showGhostLegend() {
    const box = $("[data-slot=ghosts]");
    box.replaceChildren();
    if (!ghosts.length) return;
    box.append(el("span", { class: "muted", text: "Earlier runs (mean of 20 episodes):" }));
    ghosts.forEach((g, k) => {
      const cb = el("input", { type: "checkbox", id: `er-ghost-${k}`, "data-ghost": String(k) });
      cb.checked = !g.hidden;
      cb.addEventListener("change", () => {
        g.hidden = !cb.checked;
        saveGhosts();
        curvesDirty = true;
      });
      const swatch = el("span", { class: "swatch line" });
      swatch.style.background = ghostColour(k);
      box.append(el("span", { class: "field inline" }, cb, el("label", { for: cb.id }, swatch, g.label)));
    });
    box.append(button("clear-runs", "Forget earlier runs", "Remove the earlier runs' curves from the charts.", () => {
      ghosts = [];
      saveGhosts();
      showGhostLegend();
      curvesDirty = true;
    }).node);
    curvesDirty = true;
  }

  function showReport(r) {
    const terms = Object.entries(r.terminations).map(([k, v]) => `${k} ${v}`).join(", ");
    const o = $("[data-out=report]");
    o.innerHTML = "";
    const table = el("table");
    table.innerHTML = `<caption></caption><tr><th>avg reward (f1)</th><th>avg length</th><th>avg speed</th><th>gym score</th><th>laps completed</th></tr>`;
    table.querySelector("caption").textContent = evalLabel;
    const row = el("tr");
    for (const v of [r.avg_reward.toFixed(0), r.avg_length.toFixed(1), `${r.avg_speed.toFixed(1)} m/s`,
      r.avg_gym_score.toFixed(1), `${(100 * r.laps_completed).toFixed(0)}%`]) row.append(el("td", { text: v }));
    table.append(row);
    o.append(table, el("p", { class: "muted", text:
      // The tracks are named: a pretrained agent's label quotes its own evaluation on tracks 0–99.
      `${evalLabel}: ${r.episodes} episodes on tracks ${EVAL_SEED_START}–${EVAL_SEED_START + r.episodes - 1} · ` +
      `laps completed ${(100 * r.laps_completed).toFixed(0)} % · gym score ${r.avg_gym_score.toFixed(1)} · endings: ${terms}` }));
    outEl("eval-summary").textContent = `evaluated ${evalLabel}: laps completed ${(100 * r.laps_completed).toFixed(0)} % · ` +
      `gym score ${r.avg_gym_score.toFixed(1)} (table below)`;
    o.dataset.avgLength = String(r.avg_length);
    o.dataset.laps = String(r.laps_completed);
    o.dataset.gymScore = String(r.avg_gym_score);
    insightCanvas.hidden = false;
    drawInsight(insightCanvas, r.insight);
  }
  /** Asks the worker whether the speed cap can finish a lap of the track on screen. */
  function requestCapWarning() {
    const cap = store.get().speedCap;
    if (scene) send({ type: "capWarning", speedCap: cap, lengthM: scene.geometry.lengthM });
  }
  function showCap(cap) {
    const o = outEl("cap");
    o.dataset.cap = Number.isFinite(cap) ? String(cap) : "off";
    o.textContent = `speed cap in force (worker): ${Number.isFinite(cap) ? `${cap} m/s` : "off"}`;
  }

  // ---------------------------------------------------------------- panel
  function buildPanel() {
    const panel = $("[data-slot=panel]");
    const section = (title, ...children) => el("fieldset", {}, el("legend", { text: title }), ...children);
    const methodText = el("p", { class: "teach", "data-out": "method-text" });
    const note = el("p", { class: "note", "data-out": "reset-note", hidden: "" });

    // The primary actions and the speed cap sit under the track, so that they are on screen with it.
    const actions = $("[data-slot=actions]");
    const agentPick = el("select", { "data-key": "agent", id: "er-agent", title: "The agent Watch drives and Evaluate tests." });
    agentPick.append(el("option", { value: "current", text: "the agent training here (live)" }));
    const evalButton = button("evaluate", "Evaluate", `Test the chosen agent on ${EVAL_EPISODES} unseen tracks without exploration noise (results below the charts).`, () => evaluateAgent());
    actions.append(
      el("div", { class: "buttons" },
        button("train", "Train", "Start or continue training in the worker.", () => trainOrMore()).node,
        button("pause", "Pause", "Pause training (the agent is kept).", () => { send({ type: "pause" }); setRunning("idle"); }).node,
        button("watch", "Watch", "Watch the chosen agent drive a track without exploration noise.", () => race("watch")).node,
        button("race", "Race", "Race the ticked cars (up to 4) on one track.", () => race("race")).node,
        button("drive", "Drive yourself", "Drive with the arrow keys or WASD, or the on-screen pad; R restarts.", () => race("drive")).node,
        button("stop", "Stop", "Stop watching, racing or driving.", () => { send({ type: "stop" }); setRunning("idle"); }).node,
        evalButton.node),
      el("div", { class: "er-actions-row" },
        el("div", { class: "field er-agent-field" }, el("label", { for: agentPick.id, text: "Agent" }), agentPick),
        el("div", { class: "er-cap" }, numberField(store, "speedCap", { slider: true }),
          el("p", { class: "note", "data-out": "cap-warning", hidden: "" }))));

    const training = el("div", { class: "buttons" },
      button("step", "Step one episode", "Train exactly one more episode, then pause.",
        () => { send({ type: "stepEpisode", config: config() }); setRunning("train"); }).node,
      button("reset", "Reset", "Forget the agent being trained; the next Train starts afresh with the current settings.",
        () => { send({ type: "reset" }); setRunning("idle"); }).node,
      button("defaults", "Restore defaults", "Every setting back to the page's defaults (the laps recipe, track 0).",
        () => restoreDefaults()).node);

    const rewardF1 = el("p", { class: "formula", "data-out": "f1" });
    const rewardF2 = el("p", { class: "formula", "data-out": "f2" });
    const rewardProgress = el("p", { class: "formula", "data-out": "progress" });
    const seedRow = el("div", { class: "row" }, numberField(store, "seed", { compact: true }),
      button("random-track", "Random track", "A new random track seed.", () => store.set({ seed: randomSeed() })).node);

    const upload = el("input", { type: "file", accept: ".json,application/json", "data-action": "upload", id: "er-upload",
      title: "Load an agent file saved by this page or by racer train." });
    upload.addEventListener("change", async () => {
      const file = upload.files[0];
      if (!file) return;
      const text = await file.text();
      upload.value = "";
      send({ type: "inspect", json: text, name: file.name, purpose: "load" });
    });
    const grass = el("input", { type: "checkbox", id: "er-grass", "data-key": "grassEnds", title: "End a watched car's run when it reaches the grass, as in training and evaluation." });
    grass.checked = store.get().grassEnds;
    grass.addEventListener("change", () => store.set({ grassEnds: grass.checked }));
    store.subscribe((s, changed) => changed.includes("grassEnds") && (grass.checked = s.grassEnds));
    const raceList = el("div", { class: "race-list", "data-race": "" });
    const saveButtons = el("div", { class: "buttons" },
      button("save", "Save agent", "Download the agent being trained as JSON.", () => send({ type: "save", purpose: "download" })).node,
      el("label", { for: upload.id, class: "file-label", text: "Load agent…" }), upload);

    panel.append(
      section("Method", choiceField(store, "method"), methodText,
        el("details", {}, el("summary", { text: "Method options" }),
          choiceField(store, "backbone"), choiceField(store, "weights"), choiceField(store, "features"),
          numberField(store, "members"), numberField(store, "episodes"), numberField(store, "trainSeed"))),
      section("Training", training, note, numberField(store, "moreEpisodes", { compact: true }),
        choiceField(store, "sim"), numberField(store, "drawEvery")),
      section("Watch, race, drive",
        el("p", { class: "muted", "data-out": "agent-info" }),
        el("div", { class: "field inline" }, grass, el("label", { for: grass.id, text: "a car on the grass ends its run (as in training)" })),
        seedRow, choiceField(store, "camera"),
        el("p", { class: "muted", text: "Race these (up to 4):" }), raceList, saveButtons),
      section("Stage rewards",
        el("div", { "data-reward": "progress" },
          el("p", { class: "teach", text: "The laps recipe pays for progress along the track. Edits reach the worker on the next tick." }),
          rewardProgress,
          el("div", { class: "grid4" }, ...["progressLap", "progressTiles", "progressTick", "progressCrash"].map((k) => numberField(store, k, { compact: true })))),
        el("div", { "data-reward": "paper" },
          el("p", { class: "teach", text: "Stage 1 pays f1, stage 2 (from the switch episode) pays f2. ψ is the car's heading (radians); right and left are the distances to the road's edges (m). Edits reach the worker on the next tick." }),
          rewardF1,
          el("div", { class: "grid4" }, ...["f1Speed", "f1Angle", "f1Margin", "f1Grass"].map((k) => numberField(store, k, { compact: true }))),
          rewardF2,
          el("div", { class: "grid4" }, ...["f2A", "f2B", "f2C", "f2Grass"].map((k) => numberField(store, k, { compact: true }))),
          el("div", { class: "grid2" }, numberField(store, "stageSwitch", { compact: true }), numberField(store, "stage2SpeedCap", { compact: true })))),
      el("details", { class: "advanced" }, el("summary", { text: "Advanced: learning rates, τ, γ, batch, noise" }),
        el("div", { class: "grid2" }, ...["actorLr", "criticLr", "tau", "gamma", "batch", "sigma", "theta", "crashReplay"]
          .map((k) => numberField(store, k, { compact: true })))));

    let preticked = false;
    const syncRace = () => {
      const checked = new Set([...raceList.querySelectorAll("input:checked")].map((i) => i.value));
      // The first time pretrained agents are listed, tick up to three of them (never "you").
      if (!preticked && [...agentPick.options].some((o) => o.value.startsWith("pretrained-"))) {
        preticked = true;
        for (const o of [...agentPick.options].filter((o) => o.value.startsWith("pretrained-")).slice(0, 3)) checked.add(o.value);
      }
      raceList.replaceChildren();
      for (const option of agentPick.options) {
        const cb = el("input", { type: "checkbox", value: option.value, id: `er-race-${option.value}` });
        cb.checked = checked.has(option.value);
        raceList.append(el("div", { class: "field inline" }, cb, el("label", { for: cb.id, text: option.textContent })));
      }
      const you = el("input", { type: "checkbox", value: "you", id: "er-race-you" });
      you.checked = checked.has("you");
      raceList.append(el("div", { class: "field inline" }, you, el("label", { for: you.id, text: "you (arrow keys / WASD / on-screen pad)" })));
    };
    new MutationObserver(syncRace).observe(agentPick, { childList: true, subtree: true, characterData: true });
    syncRace();

    const evalSlot = $("[data-slot=eval]");
    evalSlot.append(el("progress", { max: "1", value: "0", "aria-label": "Evaluation progress" }),
      el("output", { "data-out": "eval-eta" }), el("div", { "data-out": "report", class: "report" }));

    const touch = $("[data-slot=touch]");
    touch.append(touchPad(driving));
  }

  async function evaluateAgent() {
    clearError();
    const agentPick = agentSelect();
    const name = agentPick.value;
    evalLabel = agentPick.selectedOptions[0].textContent;
    const evalButton = $("[data-action=evaluate]");
    evalButton.disabled = true;
    evalStarted = performance.now();
    try {
      const msg = name === "current"
        ? { source: "trainer" }
        : { source: "agent", json: await agentJson(name) };
      send({ type: "evaluate", ...msg, episodes: EVAL_EPISODES, seedStart: EVAL_SEED_START });
    } catch (err) {
      showError(err.message);
      evalButton.disabled = false;
    }
  }

  /** Train, or, on a finished run, give it the "more episodes" it asks for and go on. */
  function trainOrMore() {
    if (trainerConfig && finished) {
      send({ type: "more", episodes: store.get().moreEpisodes });
      finished = false;
    }
    train();
  }

  function restoreDefaults() {
    clearError();
    const fresh = defaultState(presets);
    store.set({ method: fresh.method });
    store.set(fresh);
  }

  function updateButtons() {
    const b = (name) => root.querySelector(`[data-action=${name}]`);
    if (!b("train")) return;
    b("train").disabled = running === "train";
    b("train").textContent = !trainerConfig ? "Train"
      : finished ? `Train ${store.get().moreEpisodes} more episode${store.get().moreEpisodes === 1 ? "" : "s"}`
        : "Continue training";
    // The on-screen pad while a person drives (alone or in a race).
    $("[data-slot=touch]").hidden = !(running === "drive" || (running === "race" && raceHasHuman));
    b("pause").disabled = running !== "train";
    b("stop").disabled = !["watch", "race", "drive"].includes(running);
    b("save").disabled = !trainerConfig;
    root.dataset.running = running;
    const note = root.querySelector("[data-out=reset-note]");
    const stale = trainerConfig && JSON.stringify(structuralPart(trainerConfig)) !== JSON.stringify(structuralPart(config()));
    note.hidden = !stale;
    note.textContent = "Settings changed: press Reset, then Train, to train with them.";
  }
  function structuralPart(cfg) {
    const { stages, ...rest } = cfg;
    return rest;
  }

  // ---------------------------------------------------------------- drawing
  let frames = 0;
  function draw() {
    if (destroyed) return;
    frames++;
    const now = performance.now();
    const replaying = replay && shape && running === "train" && store.get().sim === "max" &&
      now - liveFrameAt > LIVE_FRESH_MS;
    if (replaying) drawReplay(now);
    else if (scene && shape) {
      const live = frame && frame.key === scene.key ? frame : null;
      const cars = live ? carsFromViews(live.views, fields) : [];
      // On a narrow track view the members' table would be unreadably small: it goes below instead.
      const narrow = canvas.clientWidth < NARROW_TRACK_PX;
      drawFrame(canvas, scene, shape, cars, { camera: store.get().camera, touched: live?.touched, memberBars: !narrow });
      showMemberTable(narrow ? cars.find((c) => c.members.length) : null);
      showFrame(live, cars);
      if (live?.scene) drawScene(sceneFigure.querySelector("canvas"), live.scene);
      root.dataset.ready = "track";
    }
    if (curvesDirty) {
      drawCurves(curvesCanvas, logs, {
        marks: logMarks(logs).concat(settingMarks),
        ghosts: ghosts.filter((g) => !g.hidden),
      });
      curvesDirty = false;
    }
    requestAnimationFrame(draw);
  }
  let memberTableAt = 0;
  /** Each member's proposal as text under the track (narrow screens). */
  function showMemberTable(car) {
    const box = $("[data-out=members]");
    if (!car) {
      if (box.childElementCount) box.replaceChildren();
      return;
    }
    const now = performance.now();
    if (now - memberTableAt < 200) return;
    memberTableAt = now;
    const f = (v) => (v >= 0 ? "+" : "−") + Math.abs(v).toFixed(2);
    const rows = car.members.map((m, k) => [`member ${k + 1}`, m, MEMBER_COLOURS[k % MEMBER_COLOURS.length]])
      .concat([["mean (executed)", car.mean, "#1d232a"]]);
    const table = el("table", { class: "er-members" });
    table.append(el("tr", {}, el("th", { text: "" }), el("th", { text: "steer" }), el("th", { text: "gas / brake" })));
    for (const [name, [steer, axis], colour] of rows) {
      const label = el("td", {}, el("span", { class: "swatch" }), name);
      label.firstChild.style.background = colour;
      table.append(el("tr", {}, label, el("td", { text: f(steer) }), el("td", { text: f(axis) })));
    }
    box.replaceChildren(table);
  }
  /** Starts replaying a `replay` message: its track is drawn into a layer only now. */
  function startReplay(msg) {
    const g = msg.geometry;
    const view = overviewView(canvas, g.tiles);
    replay = { episode: msg.episode, points: msg.path, start: performance.now(),
      scene: { key: g.key, geometry: g, view, layer: trackLayer(canvas, view, g) } };
    nextReplay = null;
  }
  /** The latest finished episode, replayed with the line it drove, while training runs flat out. */
  function drawReplay(now) {
    const ticks = replay.points.length / 3;
    let tick = Math.floor(((now - replay.start) / 1000) * 50 * REPLAY_SPEED);
    if (tick > ticks + REPLAY_HOLD_TICKS && nextReplay) {
      startReplay(nextReplay);
      tick = 0;
    }
    const i = Math.max(0, Math.min(tick, ticks - 1));
    const p = replay.points;
    const car = { x: p[3 * i], y: p[3 * i + 1], angle: p[3 * i + 2], steer: 0, id: 0, members: [], mean: [0, 0] };
    drawFrame(canvas, replay.scene, shape, ticks ? [car] : [], { camera: store.get().camera, path: { points: p, upTo: i } });
    showCarLegend(null);
    $(".er-legend").hidden = true;
    sceneFigure.hidden = true;
    const badge = outEl("badge");
    badge.dataset.kind = "live";
    badge.dataset.replay = String(replay.episode);
    badge.textContent = `training live · episode ${logs.length + 1} · replaying episode ${replay.episode} at ${REPLAY_SPEED}×`;
    const log = logs.find((l) => l.episode + 1 === replay.episode);
    const t = outEl("telemetry");
    t.textContent = log ? `replay of episode ${replay.episode}: ${log.length} ticks, gym ${log.gym_score.toFixed(0)}, ` +
      `${Math.round(100 * log.tiles_fraction)} % of the tiles, ended: ${ENDINGS[log.termination] ?? log.termination}` : "";
    t.dataset.mode = "replay";
    outEl("visited").textContent = "";
    root.dataset.ready = "track";
  }
  function showFrame(live, cars) {
    delete outEl("badge").dataset.replay;
    showCarLegend(cars.length ? live : null);
    const badge = outEl("badge");
    const legend = $(".er-legend");
    if (!live || !cars.length) {
      badge.textContent = running === "train" ? "training live · drawing every Nth episode" : "";
      badge.dataset.kind = running === "train" ? "live" : "";
      legend.hidden = true;
      return;
    }
    const car = cars[0];
    const pretrained = live.mode !== "train" && live.seats[0]?.startsWith("pretrained");
    // The worker's last frame may predate a pause: the page's own state says whether it trains.
    const training = live.mode === "train" && running === "train";
    badge.dataset.kind = live.mode === "train" ? (training ? "live" : "paused") : pretrained ? "pretrained" : "";
    badge.textContent = live.mode === "train"
      ? `${training ? "training live" : "training paused"} · episode ${live.episode} · stage ${live.stage}`
      : live.seats.length > 1 ? `race · ${live.seats.length} cars` : live.seats[0];
    legend.hidden = !cars.some((c) => c.members.length);
    sceneFigure.hidden = !(live.scene);
    const tiles = scene.geometry.tileCount;
    const visited = outEl("visited");
    visited.textContent = `visited ${car.visited} / ${tiles} tiles`;
    visited.dataset.visited = String(car.visited);
    visited.dataset.tiles = String(tiles);
    const t = outEl("telemetry");
    t.textContent = `${car.speed.toFixed(1)} m/s · step ${live.steps}` +
      (live.termination !== "Running" ? ` · ended: ${ENDINGS[live.termination] ?? live.termination}` : "") +
      (live.mode === "drive" && live.steps === 0 ? " · arrows or WASD to drive, R restarts" : "");
    Object.assign(t.dataset, {
      x: car.x.toFixed(3), y: car.y.toFixed(3), angle: car.angle.toFixed(4),
      speed: car.speed.toFixed(3), steps: String(live.steps), mode: live.mode,
    });
  }

  // ---------------------------------------------------------------- state wiring
  function init() {
    const stored = storage ? localStorage.getItem(STORAGE_SETTINGS) : null;
    initialHash = (useHash && location.hash) || options.state || stored || "";
    store = createStore(presets, stateFromHash(initialHash, presets));
    buildPanel();
    const s0 = store.get();
    root.classList.toggle("er-embed", s0.embed);
    root.classList.toggle("er-no-controls", !s0.controls);

    const onState = (state, changed) => {
      const hash = hashFromState(state, presets);
      if (useHash && location.hash !== hash) history.replaceState(null, "", hash);
      if (storage) localStorage.setItem(STORAGE_SETTINGS, hash);
      $("[data-out=method-text]").textContent = METHODS[state.method].text;
      const f = formulas(state);
      $("[data-out=f1]").textContent = f.f1;
      $("[data-out=f2]").textContent = f.f2;
      $("[data-out=progress]").textContent = f.progress;
      const progressReward = presets[state.method].stages.stage1_reward === "Progress";
      $("[data-reward=progress]").hidden = !progressReward;
      $("[data-reward=paper]").hidden = progressReward;
      if (changed.includes("speedCap")) requestCapWarning();
      if (changed.some((k) => ["speedCap", "stage2SpeedCap", "stageSwitch"].includes(k) || /^(f1|f2|progress)/.test(k))) {
        if (trainerConfig) {
          send({ type: "stages", stages: stageConfig(state, presets) });
          // Cap changes show in the logs themselves; a reward edit is marked where it happened.
          const rewards = changed.some((k) => /^(f1|f2|progress)/.test(k));
          const last = settingMarks[settingMarks.length - 1];
          if (rewards && logs.length && last?.x !== logs.length + 0.5) {
            settingMarks.push({ x: logs.length + 0.5, label: "reward edited" });
            curvesDirty = true;
          }
        }
      }
      if (changed.includes("sim") || changed.includes("drawEvery") || changed.includes("method")) {
        send({ type: "settings", sim: state.sim, drawEvery: state.drawEvery, wantScene: state.method === "cnn" });
      }
      if (changed.includes("seed") && running !== "train" && !syncingSeed) {
        if (["watch", "race", "drive"].includes(running)) race(running);
        else send({ type: "geometry", seed: state.seed });
      }
      updateButtons();
    };
    store.subscribe(onState);
    onState(store.get(), ["method", "sim"]);
    if (useHash) {
      window.addEventListener("hashchange", onHashChange);
    }
    keyboardDriver(window, () => ["drive", "race"].includes(running), driving);
    loadGhosts();
    showGhostLegend();
    window.addEventListener("keydown", onRestartKey);
    start();
  }
  function reportHashProblems(hash) {
    const problems = hashProblems(hash);
    if (problems.length) showError(`Ignored in the link: ${problems.join("; ")}`);
  }
  function onHashChange() {
    reportHashProblems(location.hash);
    const next = stateFromHash(location.hash, presets);
    // A new method first (it resets the preset-driven fields), then every key of the hash.
    store.set({ method: next.method });
    store.set(next);
  }
  function onRestartKey(event) {
    if (event.code === "KeyR" && running === "drive" && !(event.target instanceof HTMLInputElement)) race("drive");
  }

  async function start() {
    const stored = storage ? localStorage.getItem(STORAGE_AGENT) : null;
    const manifest = await loadManifest();
    if (stored) addAgent("last-trained", { label: "last trained here (saved)", json: stored, source: "trained" });
    const pick = AUTOPLAY_ORDER.map((k) => manifest.find((a) => (a.key ?? a.method) === k)).find(Boolean);
    send({ type: "geometry", seed: store.get().seed });
    if (pick) {
      agentSelect().value = `pretrained-${pick.key ?? pick.method}`;
      if (options.autoplay ?? true) await race("watch");
    }
    // After the autoplay's own clearError, so that the message stays.
    reportHashProblems(initialHash);
    updateButtons();
  }

  startWorker();
  requestAnimationFrame(draw);
  root.querySelector(".er-track").tabIndex = 0;

  return {
    get store() {
      return store;
    },
    frames: () => frames,
    destroy() {
      destroyed = true;
      worker?.terminate();
      window.removeEventListener("hashchange", onHashChange);
      window.removeEventListener("keydown", onRestartKey);
      element.replaceChildren();
    },
  };
}
