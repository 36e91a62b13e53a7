// The embeddable playground: `mountPlayground(element, options)` builds the whole UI inside
// `element`, starts the simulation worker and draws what it reports. The page (main.js) and
// embed.html both use it. This module wires the parts: the worker's events (protocol.js) write
// the run store (state.js), the actions below send the worker its commands, the settings store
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
import { agentList, describeAgent } from "./agents.js";
import { driverInput, el, keyboardDriver } from "./controls.js";
import { curvesView } from "./curves.js";
import { layout } from "./layout.js";
import { buildPanel } from "./panel.js";
import { leaveGuard, runKeeper } from "./persist.js";
import { COMMAND, EVENT, PURPOSE, STARTUP } from "./protocol.js";
import { raceTableView } from "./race-table.js";
import { evaluationView } from "./report.js";
import {
  CURRENT_AGENT, applyCatalogue, applySchema, createRunStore, createStore, defaultState, hashFromState, hashProblems,
  stageConfig, stateFromHash, trainConfig,
} from "./state.js";
import { statusView } from "./status.js";
import { trackView } from "./track-view.js";

export { GLOSSARY } from "./layout.js";

const STORAGE_SETTINGS = "ensemble-racer:settings";
const LAST_TRAINED = "last-trained";
// What an error in each context means to the person.
const FAILED = {
  [COMMAND.INSPECT]: "Could not load the agent file", [COMMAND.TRAIN]: "Could not start training",
  [COMMAND.STAGES]: "The worker refused the reward settings", [COMMAND.RACE]: "Could not start",
  [COMMAND.EVALUATE]: "Could not evaluate", [STARTUP]: "Simulation",
};
/** What `options.controls` can ask for. */
const CONTROLS = ["full", "watch"];

/** Mounts the playground into `element`; see the options above. */
export function mountPlayground(element, options = {}) {
  if (options.controls !== undefined && !CONTROLS.includes(options.controls)) {
    throw new Error(`mountPlayground: controls must be ${CONTROLS.map((c) => `"${c}"`).join(" or ")}, got ${JSON.stringify(options.controls)}`);
  }
  // What the caller gives is relative to the page; the defaults to this module (a bundler may
  // replace this module's URL by its source file's, so bundled pages pass `agents`).
  const here = import.meta.url;
  const base = options.base === undefined ? new URL(".", here) : new URL(options.base, document.baseURI);
  const agentsBase = options.agents === null ? null
    : options.agents === undefined ? new URL("agents/", base) : new URL(options.agents, document.baseURI);
  const useHash = options.hash ?? false;
  const storage = options.storage ?? true;
  const root = layout();
  element.replaceChildren(root);
  root.querySelector(".er-track").tabIndex = 0;

  const run = createRunStore();
  let settings = null; // the settings store, once the worker has sent the presets
  let worker = null;
  let view = null; // the track view, once there are settings
  let destroyed = false;
  let frames = 0;
  let initialHash = ""; // the settings the page started from
  let followingWatch = false; // the seed field follows a watch that moved on to the next track
  let started = false; // the pretrained agents are listed and the first watch has begun
  // Every listener the playground puts outside its own elements ends with this.
  const listeners = new AbortController();
  const agents = agentList(run, agentsBase, () => settings.get().grassEnds);
  const curves = curvesView(root, run, storage);
  statusView(root, run);
  raceTableView(root, run);
  const send = (msg) => worker?.postMessage(msg);
  const keeper = runKeeper(run, send, storage);
  leaveGuard(run, listeners.signal);
  const driving = driverInput((action) => send({ type: COMMAND.KEYS, action }));
  const showError = (message) => run.set({ error: message });
  const clearError = () => run.set({ error: null });
  const setRunning = (running) => run.set({ running });
  const presets = () => run.get().library.presets;
  const config = () => trainConfig(settings.get(), presets());

  // ---------------------------------------------------------------- worker
  function startWorker() {
    // The literal `new URL("./worker.js", import.meta.url)` is what bundlers (Vite, webpack,
    // Rollup) recognise and emit the worker for; a computed URL only when `base` is given.
    worker = options.base === undefined
      ? new Worker(new URL("./worker.js", import.meta.url), { type: "module" })
      : new Worker(new URL("worker.js", base), { type: "module" });
    worker.onmessage = (event) => !destroyed && onEvent[event.data.type]?.(event.data);
    worker.onerror = (event) => showError(`simulation worker failed: ${event.message ?? "unknown error"}`);
  }

  const onEvent = {
    [EVENT.READY](msg) {
      const first = !run.get().library;
      if (first) {
        applySchema(msg.schema);
        applyCatalogue(msg.catalogue);
      }
      const c = msg.catalogue;
      run.set({ library: { presets: msg.presets, shape: msg.shape, fields: msg.fields, paperRows: msg.paperRows,
        catalogue: c, raceCars: c.constants.maxRaceCars, testTracks: c.testTracks,
        unused: Object.fromEntries(c.methods.map((m) => [m.name, m.unusedSettings])),
        live: new Set(c.liveFields), rewardKeys: new Set(c.stageRewards.flatMap((r) => r.keys)) } });
      // A restarted worker: settings are kept, the run is gone.
      if (first) init();
      else run.set({ trainerConfig: null });
    },
    [EVENT.TRACK](msg) {
      run.set({ track: msg });
      // Watch moves on to the next track after each episode: the seed field follows it (only then:
      // the first track of a race is the seed field's, or an earlier race's arriving late).
      const seed = Number(msg.key.split("-")[1]);
      if (msg.movedOn && run.get().running === "watch" && seed !== settings.get().seed) {
        followingWatch = true;
        settings.set({ seed });
        followingWatch = false;
      }
      requestCapWarning();
    },
    [EVENT.CAP_WARNING](msg) {
      run.set({ capWarning: msg.text });
    },
    [EVENT.FRAME](msg) {
      // Frames of a watch still in flight when Train was pressed are not what trains.
      if (run.get().running === "train" && msg.mode !== "train") return;
      run.set(msg.mode === "train" ? { frame: msg, liveFrameAt: performance.now() } : { frame: msg });
    },
    [EVENT.LOGS](msg) {
      run.set({ logs: run.get().logs.concat(msg.logs), episodesNote: "" });
    },
    [EVENT.STATS](msg) {
      run.set({ trainStats: msg });
      keeper.due();
    },
    [EVENT.CAP](msg) {
      run.set({ workerCap: { speedCap: msg.speedCap } });
    },
    [EVENT.REPLAY](msg) {
      // Kept as it came: most are replaced by a newer one before they are shown.
      if (run.get().replay) run.set({ nextReplay: msg });
      else run.set({ replay: { ...msg, startedAt: performance.now() }, nextReplay: null });
    },
    [EVENT.TRAINER](msg) {
      // Once the person trains, Watch and Evaluate are about the agent trained here.
      if (msg.config) {
        run.set({ trainerConfig: msg.config, agent: CURRENT_AGENT, finished: false });
        return;
      }
      // Reset: the run, its car and its numbers are gone; its curves stay as a ghost.
      keeper.forget();
      const state = run.get();
      curves.keep(state.trainerConfig, state.logs);
      run.set({
        trainerConfig: null, finished: false, logs: [], settingMarks: [], episodesNote: "", trainStats: null,
        workerCap: null, replay: null, nextReplay: null, frame: state.frame?.mode === "train" ? null : state.frame,
        persistNote: "",
      });
    },
    [EVENT.RESTORED](msg) {
      keeper.restored();
      run.set({ finished: msg.finished });
    },
    [EVENT.PAUSED](msg) {
      const state = run.get();
      run.set({ running: "idle", finished: Boolean(msg.finished), episodesNote: state.logs.length ? "" : state.episodesNote });
      keeper.saveNow();
    },
    [EVENT.WATCHING](msg) {
      run.set({ watching: { name: msg.name, speedCap: msg.speedCap } });
    },
    [EVENT.RACE_OVER](msg) {
      const ended = ["race", "drive"].includes(run.get().running);
      run.set(ended ? { raceOver: msg, running: "idle" } : { raceOver: msg });
    },
    [EVENT.EVAL_PROGRESS](msg) {
      run.set({ evalProgress: { progress: msg.progress } });
    },
    [EVENT.EVAL_DONE](msg) {
      const { evaluating, evaluations } = run.get();
      if (!evaluating) return;
      const { started, ...row } = evaluating;
      const id = (evaluations[evaluations.length - 1]?.id ?? 0) + 1;
      // The rule and the tracks of the row are the ones the evaluator ran (its config), not the ones asked for.
      const { grass_terminates: grassEnds, seed_start: seedStart, episodes } = msg.config;
      run.set({ evaluations: evaluations.concat([{ ...row, id, grassEnds, seedStart, episodes, report: msg.report }]),
        fig4: { ...run.get().fig4, shown: id }, evaluating: null });
    },
    [EVENT.AGENT](msg) {
      if (msg.purpose === PURPOSE.DOWNLOAD) download(msg.json);
      else if (msg.purpose === PURPOSE.STORE) {
        keeper.saved(msg.json);
        agents.add(LAST_TRAINED, { label: "last trained here (saved)", json: msg.json, source: "trained" });
      }
    },
    [EVENT.INSPECTED](msg) {
      clearError();
      const name = `upload-${msg.name}`;
      agents.add(name, { label: `${msg.name} (uploaded)`, json: msg.json, source: "uploaded", info: msg.info });
      run.set({ agent: name, agentInfo: describeAgent(msg.info, "uploaded") });
    },
    [EVENT.ERROR](msg) {
      if (msg.context === COMMAND.RESTORE) keeper.refused(msg.message);
      else showError(`${FAILED[msg.context] ?? "Error"}: ${msg.message}`);
      if (msg.context === COMMAND.TRAIN || msg.context === COMMAND.STEP_EPISODE) setRunning("idle");
      if (msg.context === COMMAND.EVALUATE) run.set({ evaluating: null });
      if (msg.fatal && msg.context !== STARTUP) {
        // The wasm instance trapped: start a fresh worker so the page keeps working.
        worker.terminate();
        setRunning("idle");
        startWorker();
        showError(`The simulation crashed: ${msg.message} (restarted; training progress was lost)`);
      }
    },
  };

  // ---------------------------------------------------------------- actions
  function train() {
    clearError();
    // Whatever was on screen (a pretrained agent being watched) is not what trains: drop it, so
    // the badge says "training live" from the first moment.
    run.set({ frame: null });
    send({ type: COMMAND.TRAIN, config: config(), resume: true });
    setRunning("train");
  }

  /** Watch, race or drive (`kind`) on the track of the seed field. */
  async function race(kind) {
    clearError();
    const state = settings.get();
    let cars;
    try {
      if (kind === "drive") cars = [{ kind: "human", name: "you" }];
      else if (kind === "watch") cars = [await agents.seat(run.get().agent)];
      else cars = await agents.raceCars();
    } catch (err) {
      showError(err.message);
      return;
    }
    if (!cars.length) {
      showError(`Pick at least one car for the race (at most ${run.get().library.raceCars}).`);
      return;
    }
    const grassEnds = kind === "drive" ? false : state.grassEnds;
    run.set({ raceOver: null, raceHasHuman: cars.some((c) => c.kind === "human"), raceRule: { grassEnds } });
    // The worker runs one thing at a time: watching, racing or driving pauses training. Say so.
    const pausedTraining = run.get().running === "train";
    // Driving needs the track and the keys: bring the track into view and give it the focus.
    if (kind === "drive") {
      const track = root.querySelector(".er-track");
      track.scrollIntoView({ block: "nearest", behavior: "instant" });
      track.focus({ preventScroll: true });
    }
    // The seed field now, not when the race was asked for: it can change while an agent loads.
    const seed = settings.get().seed;
    send({ type: COMMAND.RACE, kind, cars, seed, grassEnds, scene: cars[0].method === "cnn" });
    setRunning(kind);
    if (pausedTraining) {
      run.set({ episodesNote: run.get().episodesNote + ` · training paused while you ${kind}; press Continue training to go on` });
    }
  }

  async function evaluate() {
    clearError();
    const { agent, agents: list, trainerConfig } = run.get();
    const picked = list.get(agent);
    run.set({ evaluating: { label: picked.label, started: performance.now() } });
    try {
      const msg = agent === CURRENT_AGENT ? { source: "trainer" } : { source: "agent", json: await agents.json(agent) };
      const { episodes, seed_start: seedStart } = run.get().library.testTracks;
      // What the page's Table V row says of this evaluation besides its rule and tracks (EVAL_DONE's config).
      const method = agent === CURRENT_AGENT ? trainerConfig?.method
        : picked.method ?? picked.info?.method ?? JSON.parse(msg.json).config?.method;
      const name = agent === CURRENT_AGENT ? `trained here, ${run.get().logs.length} episodes` : picked.name ?? picked.label;
      run.set({ evaluating: { ...run.get().evaluating, name, method } });
      send({ type: COMMAND.EVALUATE, ...msg, episodes, seedStart, grassEnds: settings.get().grassEnds });
    } catch (err) {
      showError(err.message);
      run.set({ evaluating: null });
    }
  }

  function download(json) {
    const blob = new Blob([json], { type: "application/json" });
    const a = el("a", { href: URL.createObjectURL(blob), download: `${settings.get().method}-agent.json` });
    root.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  }

  /** Asks the worker whether the speed cap can finish a lap of the track on screen. */
  function requestCapWarning() {
    const track = run.get().track;
    if (track) send({ type: COMMAND.CAP_WARNING, speedCap: settings.get().speedCap, lengthM: track.lengthM });
  }

  const actions = {
    /**
     * The Play/Pause toggle: pause training, or train (on a finished run, after giving it the
     * "more episodes" it asks for).
     */
    play() {
      const { trainerConfig, finished, running } = run.get();
      if (running === "train") {
        send({ type: COMMAND.PAUSE });
        setRunning("idle");
        return;
      }
      if (trainerConfig && finished) {
        send({ type: COMMAND.MORE, episodes: settings.get().moreEpisodes });
        run.set({ finished: false });
      }
      train();
    },
    race,
    stop() {
      send({ type: COMMAND.STOP });
      setRunning("idle");
    },
    evaluate,
    step() {
      send({ type: COMMAND.STEP_EPISODE, config: config() });
      setRunning("train");
    },
    reset() {
      send({ type: COMMAND.RESET });
      setRunning("idle");
      // The track on screen was the run's last training track: back to the seed field's.
      send({ type: COMMAND.GEOMETRY, seed: settings.get().seed });
    },
    restoreDefaults() {
      clearError();
      const fresh = defaultState(presets());
      settings.set({ method: fresh.method });
      settings.set(fresh);
    },
    save() {
      send({ type: COMMAND.SAVE, purpose: PURPOSE.DOWNLOAD });
    },
    upload(json, name) {
      send({ type: COMMAND.INSPECT, json, name, purpose: PURPOSE.LOAD });
    },
  };

  // ---------------------------------------------------------------- settings
  /** What a change of the settings means outside the controls: the link, storage, the worker. */
  function onSettings(state, changed) {
    const hash = hashFromState(state, presets());
    if (useHash && location.hash !== hash) history.replaceState(null, "", hash);
    if (storage) localStorage.setItem(STORAGE_SETTINGS, hash);
    if (changed.includes("speedCap")) requestCapWarning();
    if (changed.includes("grassEnds")) agents.relabel();
    const { trainerConfig, logs, settingMarks, running, library: { live, rewardKeys } } = run.get();
    // The live settings (caps, stage switch, reward weights) reach the running trainer at once.
    if (trainerConfig && changed.some((k) => live.has(k))) {
      send({ type: COMMAND.STAGES, stages: stageConfig(state, presets()) });
      // Cap changes show in the logs themselves; a reward edit is marked where it happened.
      const last = settingMarks[settingMarks.length - 1];
      if (changed.some((k) => rewardKeys.has(k)) && logs.length && last?.x !== logs.length + 0.5) {
        run.set({ settingMarks: settingMarks.concat([{ x: logs.length + 0.5, label: "reward edited" }]) });
      }
    }
    if (changed.includes("sim") || changed.includes("drawEvery") || changed.includes("method")) {
      send({ type: COMMAND.SETTINGS, sim: state.sim, drawEvery: state.drawEvery, wantScene: state.method === "cnn" });
    }
    if (changed.includes("method") && started) watchMethodAgent(state);
    else if (changed.includes("agent") && started && state.agent) {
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
  /** The link follows the agent picked: its `agent` key names a pretrained agent other than the method's own. */
  function onAgentPicked(state, changed) {
    if (!changed.includes("agent") || !settings) return;
    const key = agents.keyOf(state.agent);
    const own = agents.keyOf(agents.pretrained(settings.get().method) ?? "");
    settings.set({ agent: key === own ? "" : key });
  }
  function reportHashProblems(hash, more = []) {
    const problems = hashProblems(hash).concat(more);
    if (problems.length) showError(`Ignored in the link: ${problems.join("; ")}`);
  }
  function onHashChange() {
    reportHashProblems(location.hash);
    const next = stateFromHash(location.hash, presets());
    // A new method first (it resets the preset-driven fields), then every key of the hash.
    settings.set({ method: next.method });
    settings.set(next);
  }
  function onRestartKey(event) {
    if (event.code === "KeyR" && run.get().running === "drive" && !(event.target instanceof HTMLInputElement)) race("drive");
  }
  /**
   * Space plays or pauses training, as in a media player, when focus is on the page or on the
   * playground's track and text: on a control Space is that control's own key (a button or
   * summary presses, a box ticks, a field types), and while a person drives it does nothing.
   */
  function onSpaceKey(event) {
    if (event.code !== "Space" || event.repeat || event.altKey || event.ctrlKey || event.metaKey || event.shiftKey) return;
    const t = event.target;
    if (!(t === document.body || t === document.documentElement || root.contains(t))) return;
    if (t.closest?.("input, select, textarea, button, summary, a[href], label, [contenteditable]:not([contenteditable=false])")) return;
    const { running, raceHasHuman } = run.get();
    if (!settings.get().controls || running === "drive" || (running === "race" && raceHasHuman)) return;
    event.preventDefault();
    actions.play();
  }

  // ---------------------------------------------------------------- start
  /** Once the worker is ready: the settings, the controls and views, the listeners, then autoplay. */
  function init() {
    const stored = storage ? localStorage.getItem(STORAGE_SETTINGS) : null;
    initialHash = (useHash && location.hash) || options.state || stored || "";
    settings = createStore(presets(), stateFromHash(initialHash, presets()));
    const { signal } = listeners;
    buildPanel(root, { settings, run, presets: presets(), actions, driving, signal });
    evaluationView(root, run);
    view = trackView(root, run, settings);
    root.classList.toggle("er-embed", settings.get().embed);
    const controls = options.controls ?? (settings.get().controls ? "full" : "watch");
    root.dataset.controls = controls;
    if (controls === "watch") watchOnly();
    settings.subscribe(onSettings);
    onSettings(settings.get(), ["method", "sim"]);
    if (useHash) window.addEventListener("hashchange", onHashChange, { signal });
    keyboardDriver(window, () => ["drive", "race"].includes(run.get().running), driving, { signal });
    window.addEventListener("keydown", onRestartKey, { signal });
    // The run's lock goes with the page, before the next page (a reload) looks for a free run.
    window.addEventListener("pagehide", () => keeper.release(), { signal });
    window.addEventListener("keydown", onSpaceKey, { signal });
    curves.load();
    start();
  }

  /**
   * Watch-only: the style sheet hides everything but the track, the agent menu, Watch, Race and
   * Stop; here, what would still speak of the hidden parts (the agent training here, the race's
   * ticked cars) goes too.
   */
  function watchOnly() {
    root.classList.add("er-watch-only");
    const current = root.querySelector(`select[data-key=agent] option[value=${CURRENT_AGENT}]`);
    if (current) current.hidden = true;
    root.querySelector("[data-action=race]").title = "Race pretrained agents on this track.";
  }

  /** Restores the run kept in this browser, or autoplays the first pretrained agent there is. */
  async function start() {
    const [restoring, manifest] = await Promise.all([keeper.restore(settings.get().method), agents.loadManifest()]);
    if (destroyed) return;
    const { method, agent: key } = settings.get();
    const pick = (key && agents.pretrained(method, key)) || agents.pretrained(method);
    const problems = key && !agents.pretrained(method, key) && manifest.length
      ? [`agent: no pretrained agent ${JSON.stringify(key.slice(0, 40))}`] : [];
    send({ type: COMMAND.GEOMETRY, seed: settings.get().seed });
    run.subscribe(onAgentPicked);
    if (pick && !restoring) {
      run.set({ agent: pick });
      // A car that starts moving by itself is motion the person did not ask for: not with
      // prefers-reduced-motion (Watch still drives it).
      const still = window.matchMedia?.("(prefers-reduced-motion: reduce)").matches;
      if ((options.autoplay ?? true) && !still) await race("watch");
    }
    started = true;
    // After the autoplay's own clearError, so that the message stays.
    reportHashProblems(initialHash, problems);
  }

  function draw() {
    if (destroyed) return;
    frames++;
    view?.draw(performance.now());
    curves.draw();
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
      element.replaceChildren();
    },
  };
}
