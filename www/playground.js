// The embeddable playground: `mountPlayground(element, options)` builds the whole UI inside
// `element`, starts the simulation worker and draws what it reports. The page (main.js) and
// embed.html both use it. This module wires the parts: the worker's events (events.js) write
// the run store (state.js), the actions (actions.js) send the worker its commands, the settings store
// follows the URL hash and localStorage, the run is kept in the browser (persist.js), and the views
// (panel, status, track, curves, race table, evaluation) draw from the stores.
//
// options:
//   hash      keep the state in location.hash (default true on the page, false when embedded)
//   state     initial settings as a hash string, e.g. "#method=bootstrap&controls=0"
//   base      URL of the folder holding worker.js and pkg/, relative to the page (default: this
//             module's folder)
//   agents    URL of the folder holding index.json and the agent files, relative to the page
//             (default: base + "agents/"; null: no pretrained agents)
//   storage   keep the run (agent, curves, episode count) in IndexedDB, restored on reload, and the
//             settings and earlier runs' curves in localStorage (default true)
//   autoplay  watch the best pretrained agent at once (default true; never with
//             prefers-reduced-motion: reduce)
//   controls  "full": the whole playground (default); "watch": watch-only, the track, the agent menu,
//             Watch, Race and Stop, the track scaled to the element's height (the hash's
//             `controls=0` asks for this too)
// Returns { store, frames(), destroy() }.
import { download, playgroundActions, requestCapWarning } from "./actions.js";
import { agentList } from "./agents.js";
import { comparison } from "./compare.js";
import { compareView } from "./compare-view.js";
import { driverInput, keyboardDriver } from "./controls.js";
import { curvesView } from "./curves.js";
import { workerEvents } from "./events.js";
import { layout } from "./layout.js";
import { buildPanel } from "./panel.js";
import { leaveGuard, runKeeper } from "./persist.js";
import { COMMAND } from "./protocol.js";
import { raceTableView } from "./race-table.js";
import { evaluationView } from "./report.js";
import {
  CURRENT_AGENT, createRunStore, createStore, hashFromState, hashProblems, stageConfig, stateFromHash, trainConfig,
} from "./state.js";
import { statusView } from "./status.js";
import { trackView } from "./track-view.js";

export { GLOSSARY } from "./layout.js";

const STORAGE_SETTINGS = "ensemble-racer:settings";
/** What `options.controls` can ask for. */
const CONTROLS = ["full", "watch"];

/** Mounts the playground into `element`; see the options above. */
export function mountPlayground(element, options = {}) {
  const { base, agentsBase } = folders(options);
  const root = layout();
  element.replaceChildren(root);
  root.querySelector(".er-track").tabIndex = 0;

  const run = createRunStore();
  let settings = null; // the settings store, once the worker has sent the presets
  let worker = null;
  let view = null; // the track view, once there are settings
  let compared = null; // the compare section, once there are settings
  let destroyed = false;
  let frames = 0;
  // Every listener the playground puts outside its own elements ends with this.
  const listeners = new AbortController();
  const send = (msg) => worker?.postMessage(msg);
  const storage = options.storage ?? true;
  const agents = agentList(run, agentsBase, () => settings.get().grassEnds);
  const curves = curvesView(root, run, storage);
  statusView(root, run);
  raceTableView(root, run);
  const keeper = runKeeper(run, send, storage);
  leaveGuard(run, listeners.signal);
  /** The playground's parts, as events.js, actions.js and the settings' followers below use them. */
  const pg = {
    root, run, send, options, agents, curves, keeper, storage,
    useHash: options.hash ?? false,
    get settings() {
      return settings;
    },
    showError: (message) => run.set({ error: message }),
    clearError: () => run.set({ error: null }),
    setRunning: (running) => run.set({ running }),
    presets: () => run.get().library.presets,
    config: () => trainConfig(settings.get(), pg.presets()),
    /** The pretrained agents are listed and the first watch has begun. */
    started: false,
  };
  const driving = driverInput((action) => send({ type: COMMAND.KEYS, action }));
  const actions = playgroundActions(pg);
  const follow = settingsFollower(pg, actions.race);
  // The literal `new URL("./worker.js", import.meta.url)` is what bundlers (Vite, webpack,
  // Rollup) recognise and emit the worker for; a computed URL only when `base` is given.
  const newWorker = () => (options.base === undefined
    ? new Worker(new URL("./worker.js", import.meta.url), { type: "module" })
    : new Worker(new URL("worker.js", base), { type: "module" }));
  const compare = comparison(pg, newWorker);
  const onEvent = workerEvents(pg, {
    init, followWatch: follow.followWatch, requestCapWarning: () => requestCapWarning(pg),
    download: (json) => download(pg, json), restartWorker, compare,
  });

  function startWorker() {
    worker = newWorker();
    worker.onmessage = (event) => !destroyed && Object.hasOwn(onEvent, event.data?.type) && onEvent[event.data.type](event.data);
    worker.onerror = (event) => pg.showError(`simulation worker failed: ${event.message ?? "unknown error"}`);
  }
  function restartWorker() {
    worker.terminate();
    pg.setRunning("idle");
    compare.onRefused("the simulation restarted before it checked the runs; press Train these runs again");
    startWorker();
  }

  /** Once the worker is ready: the settings, the controls and views, the listeners, then autoplay. */
  function init() {
    const stored = storage ? localStorage.getItem(STORAGE_SETTINGS) : null;
    const initialHash = (pg.useHash && location.hash) || options.state || stored || "";
    settings = createStore(pg.presets(), stateFromHash(initialHash, pg.presets()));
    const { signal } = listeners;
    buildPanel(root, { settings, run, presets: pg.presets(), actions, driving, signal });
    evaluationView(root, run);
    view = trackView(root, run, settings);
    compared = compareView(root, { settings, compare, run });
    settings.subscribe(compared.onSettings);
    root.classList.toggle("er-embed", settings.get().embed);
    const controls = options.controls ?? (settings.get().controls ? "full" : "watch");
    root.dataset.controls = controls;
    if (controls === "watch") watchOnly(root);
    settings.subscribe(follow.onSettings);
    follow.onSettings(settings.get(), ["method", "sim"]);
    if (pg.useHash) window.addEventListener("hashchange", follow.onHashChange, { signal });
    keyboardDriver(window, () => ["drive", "race"].includes(run.get().running), driving, { signal });
    window.addEventListener("keydown", (event) => onRestartKey(pg, actions, event), { signal });
    // The run's lock goes with the page, before the next page (a reload) looks for a free run.
    window.addEventListener("pagehide", () => keeper.release(), { signal });
    window.addEventListener("keydown", (event) => onSpaceKey(pg, actions, event), { signal });
    curves.load();
    start(pg, actions, follow, initialHash, () => destroyed);
  }

  function draw() {
    if (destroyed) return;
    frames++;
    view?.draw(performance.now());
    curves.draw();
    compared?.draw();
    requestAnimationFrame(draw);
  }

  startWorker();
  requestAnimationFrame(draw);

  return {
    get store() {
      return settings;
    },
    frames: () => frames,
    /** Stops the worker and the drawing, removes every listener outside `element`, and empties it. */
    destroy() {
      destroyed = true;
      listeners.abort();
      keeper.release();
      worker?.terminate();
      worker = null;
      compare.destroy();
      element.replaceChildren();
    },
  };
}

/** Checks `options.controls`; the folders of worker.js and pkg/ (`base`) and of the agents (`agentsBase`, or null). */
function folders(options) {
  if (options.controls !== undefined && !CONTROLS.includes(options.controls)) {
    throw new Error(`mountPlayground: controls must be ${CONTROLS.map((c) => `"${c}"`).join(" or ")}, got ${JSON.stringify(options.controls)}`);
  }
  // What the caller gives is relative to the page; the defaults to this module (a bundler may
  // replace this module's URL by its source file's, so bundled pages pass `agents`).
  const here = import.meta.url;
  const base = options.base === undefined ? new URL(".", here) : new URL(options.base, document.baseURI);
  const agentsBase = options.agents === null ? null
    : options.agents === undefined ? new URL("agents/", base) : new URL(options.agents, document.baseURI);
  return { base, agentsBase };
}

/**
 * What a change of the settings means outside the controls (the link, storage, the worker, the
 * agent picked), and the reverse: the link following the agent picked and an edited hash. `race` is the
 * actions' (actions.js).
 */
function settingsFollower(pg, race) {
  const { run, send, agents } = pg;
  let followingWatch = false; // the seed field follows a watch that moved on to the next track

  function onSettings(state, changed) {
    const presets = pg.presets();
    const hash = hashFromState(state, presets);
    if (pg.useHash && location.hash !== hash) history.replaceState(null, "", hash);
    if (pg.storage) localStorage.setItem(STORAGE_SETTINGS, hash);
    if (changed.includes("speedCap")) requestCapWarning(pg);
    if (changed.includes("grassEnds")) agents.relabel();
    const { trainerConfig, logs, settingMarks, running, library: { live, rewardKeys } } = run.get();
    // The live settings (caps, stage switch, reward weights) reach the running trainer at once.
    if (trainerConfig && changed.some((k) => live.has(k))) {
      send({ type: COMMAND.STAGES, stages: stageConfig(state, presets) });
      // Cap changes show in the logs themselves; a reward edit is marked where it happened.
      const last = settingMarks[settingMarks.length - 1];
      if (changed.some((k) => rewardKeys.has(k)) && logs.length && last?.x !== logs.length + 0.5) {
        run.set({ settingMarks: settingMarks.concat([{ x: logs.length + 0.5, label: "reward edited" }]) });
      }
    }
    if (changed.includes("sim") || changed.includes("drawEvery") || changed.includes("method")) {
      send({ type: COMMAND.SETTINGS, sim: state.sim, drawEvery: state.drawEvery, wantScene: state.method === "cnn" });
    }
    if (changed.includes("method") && pg.started) watchMethodAgent(state);
    else if (changed.includes("agent") && pg.started && state.agent) {
      // A link that names another pretrained agent (the hash was edited).
      const name = agents.pretrained(state.method, state.agent);
      if (name && name !== run.get().agent) run.set({ agent: name });
    }
    if (changed.includes("seed") && running !== "train" && !followingWatch) {
      if (["watch", "race", "drive"].includes(running)) race(running);
      else send({ type: COMMAND.GEOMETRY, seed: state.seed });
    }
  }
  /**
   * A new method: Watch and Evaluate turn to its pretrained agent, which starts driving unless
   * the worker is training, racing or being driven.
   */
  function watchMethodAgent(state) {
    const name = agents.pretrained(state.method);
    const { running } = run.get();
    if (!name || running === "train") return;
    run.set({ agent: name });
    if (running === "idle" || running === "watch") race("watch");
  }
  return {
    onSettings,
    /** The seed field follows a watch that moved on to track `seed` by itself, without restarting it. */
    followWatch(seed) {
      followingWatch = true;
      pg.settings.set({ seed });
      followingWatch = false;
    },
    /** The link follows the agent picked: its `agent` key names a pretrained agent other than the method's own. */
    onAgentPicked(state, changed) {
      if (!changed.includes("agent") || !pg.settings) return;
      const key = agents.keyOf(state.agent);
      const own = agents.keyOf(agents.pretrained(pg.settings.get().method) ?? "");
      pg.settings.set({ agent: key === own ? "" : key });
    },
    reportHashProblems,
    onHashChange() {
      reportHashProblems(location.hash);
      const next = stateFromHash(location.hash, pg.presets());
      // A new method first (it resets the preset-driven fields), then every key of the hash.
      pg.settings.set({ method: next.method });
      pg.settings.set(next);
    },
  };

  function reportHashProblems(hash, more = []) {
    const problems = hashProblems(hash).concat(more);
    if (problems.length) pg.showError(`Ignored in the link: ${problems.join("; ")}`);
  }
}

/** R restarts a drive. */
function onRestartKey(pg, actions, event) {
  if (event.code === "KeyR" && pg.run.get().running === "drive" && !(event.target instanceof HTMLInputElement)) actions.race("drive");
}

/**
 * Space plays or pauses training, as in a media player, when focus is on the page or on the
 * playground's track and text: on a control Space is that control's own key (a button or
 * summary presses, a box ticks, a field types), and while a person drives it does nothing.
 */
function onSpaceKey(pg, actions, event) {
  if (event.code !== "Space" || event.repeat || event.altKey || event.ctrlKey || event.metaKey || event.shiftKey) return;
  const t = event.target;
  if (!(t === document.body || t === document.documentElement || pg.root.contains(t))) return;
  if (t.closest?.("input, select, textarea, button, summary, a[href], label, [contenteditable]:not([contenteditable=false])")) return;
  const { running, raceHasHuman } = pg.run.get();
  if (!pg.settings.get().controls || running === "drive" || (running === "race" && raceHasHuman)) return;
  event.preventDefault();
  actions.play();
}

/**
 * Watch-only: the style sheet hides everything but the track, the agent menu, Watch, Race and
 * Stop; here, what would still speak of the hidden parts (the agent training here, the race's
 * ticked cars) goes too.
 */
function watchOnly(root) {
  root.classList.add("er-watch-only");
  const current = root.querySelector(`select[data-key=agent] option[value=${CURRENT_AGENT}]`);
  if (current) current.hidden = true;
  root.querySelector("[data-action=race]").title = "Race pretrained agents on this track.";
}

/**
 * Restores the run kept in this browser, or autoplays the first pretrained agent there is; then
 * says what of `initialHash` (the settings the page started from) was ignored.
 */
async function start(pg, actions, follow, initialHash, destroyed) {
  const { run, settings, agents, keeper } = pg;
  const [restoring, manifest] = await Promise.all([keeper.restore(settings.get().method), agents.loadManifest()]);
  if (destroyed()) return;
  const { method, agent: key } = settings.get();
  const pick = (key && agents.pretrained(method, key)) || agents.pretrained(method);
  const problems = key && !agents.pretrained(method, key) && manifest.length
    ? [`agent: no pretrained agent ${JSON.stringify(key.slice(0, 40))}`] : [];
  pg.send({ type: COMMAND.GEOMETRY, seed: settings.get().seed });
  run.subscribe(follow.onAgentPicked);
  if (pick && !restoring) {
    run.set({ agent: pick });
    // A car that starts moving by itself is motion the person did not ask for: not with
    // prefers-reduced-motion (Watch still drives it).
    const still = window.matchMedia?.("(prefers-reduced-motion: reduce)").matches;
    if ((pg.options.autoplay ?? true) && !still) await actions.race("watch");
  }
  pg.started = true;
  // After the autoplay's own clearError, so that the message stays.
  follow.reportHashProblems(initialHash, problems);
}
