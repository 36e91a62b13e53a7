// What the person's presses send the worker (protocol.js COMMAND) and write to the run store
// (state.js): train, pause, watch, race, drive, stop, evaluate, step, reset, save, load. The
// controls (panel.js) call `actions`; the playground (playground.js) calls them too, for the
// keyboard, the settings that follow the seed field, and autoplay.
import { el } from "./controls.js";
import { COMMAND, PURPOSE } from "./protocol.js";
import { CURRENT_AGENT, defaultState } from "./state.js";

// Every function here takes `pg`, the playground's parts: { root, run, settings (the settings
// store, once made), send, agents, showError, clearError, setRunning, presets(), config() }.

/**
 * What buildPanel's buttons call: { play (train or pause), race(kind), stop, evaluate, step,
 * reset, restoreDefaults, save, upload(json, name) }.
 */
export function playgroundActions(pg) {
  const { run, send, setRunning } = pg;
  return {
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
        send({ type: COMMAND.MORE, episodes: pg.settings.get().moreEpisodes });
        run.set({ finished: false });
      }
      train(pg);
    },
    race: (kind) => race(pg, kind),
    stop() {
      send({ type: COMMAND.STOP });
      setRunning("idle");
    },
    evaluate: () => evaluate(pg),
    step() {
      send({ type: COMMAND.STEP_EPISODE, config: pg.config() });
      setRunning("train");
    },
    reset() {
      send({ type: COMMAND.RESET });
      setRunning("idle");
      // The track on screen was the run's last training track: back to the seed field's.
      send({ type: COMMAND.GEOMETRY, seed: pg.settings.get().seed });
    },
    restoreDefaults() {
      pg.clearError();
      const fresh = defaultState(pg.presets());
      pg.settings.set({ method: fresh.method });
      pg.settings.set(fresh);
    },
    save() {
      send({ type: COMMAND.SAVE, purpose: PURPOSE.DOWNLOAD });
    },
    upload(json, name) {
      send({ type: COMMAND.INSPECT, json, name, purpose: PURPOSE.LOAD });
    },
  };
}

function train(pg) {
  const { run, send, clearError, setRunning } = pg;
  clearError();
  // Whatever was on screen (a pretrained agent being watched) is not what trains: drop it, so
  // the badge says "training live" from the first moment.
  run.set({ frame: null });
  send({ type: COMMAND.TRAIN, config: pg.config(), resume: true });
  setRunning("train");
}

/** Watch, race or drive (`kind`) on the track of the seed field. */
async function race(pg, kind) {
  const { root, run, send, agents, showError, clearError, setRunning } = pg;
  clearError();
  const state = pg.settings.get();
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
  const seed = pg.settings.get().seed;
  send({ type: COMMAND.RACE, kind, cars, seed, grassEnds, scene: cars[0].method === "cnn" });
  setRunning(kind);
  if (pausedTraining) {
    run.set({ episodesNote: run.get().episodesNote + ` · training paused while you ${kind}; press Continue training to go on` });
  }
}

async function evaluate(pg) {
  const { run, send, agents, showError, clearError } = pg;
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
    send({ type: COMMAND.EVALUATE, ...msg, episodes, seedStart, grassEnds: pg.settings.get().grassEnds });
  } catch (err) {
    showError(err.message);
    run.set({ evaluating: null });
  }
}

/** Hands the person agent-file JSON `json` as a download named after the method. */
export function download(pg, json) {
  const { root } = pg;
  const blob = new Blob([json], { type: "application/json" });
  const a = el("a", { href: URL.createObjectURL(blob), download: `${pg.settings.get().method}-agent.json` });
  root.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

/** Asks the worker whether the speed cap can finish a lap of the track on screen. */
export function requestCapWarning(pg) {
  const { run, send } = pg;
  const track = run.get().track;
  if (track) send({ type: COMMAND.CAP_WARNING, speedCap: pg.settings.get().speedCap, lengthM: track.lengthM });
}
