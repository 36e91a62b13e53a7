// What each of the worker's events (protocol.js EVENT) does to the page: one entry per event,
// most of them a write to the run store (state.js), a few a step of the run kept in the browser
// (persist.js) or the agent menu (agents.js). The playground (playground.js) feeds every message
// the worker sends to `workerEvents(…)[msg.type]`.
import { describeAgent } from "./agents.js";
import { COMMAND, EVENT, PURPOSE, STARTUP } from "./protocol.js";
import { CURRENT_AGENT, applyCatalogue, applySchema, own } from "./state.js";

/** The agent menu's name for the run saved in this browser. */
const LAST_TRAINED = "last-trained";
// What an error in each context means to the person.
const FAILED = {
  [COMMAND.INSPECT]: "Could not load the agent file", [COMMAND.TRAIN]: "Could not start training",
  [COMMAND.STAGES]: "The worker refused the reward settings", [COMMAND.RACE]: "Could not start",
  [COMMAND.EVALUATE]: "Could not evaluate", [STARTUP]: "Simulation",
};

/**
 * The playground's answer to each worker event, keyed by EVENT. `pg`: the playground's parts
 * ({ run, settings (the settings store, once made), keeper, agents, curves, showError,
 * clearError, setRunning }); `hooks`: what an event asks of the playground beyond the stores:
 * { init (the first ready event), followWatch(seed), requestCapWarning, download(json),
 * restartWorker, compare (compare.js: the budget check's answer and refusal) }.
 */
export function workerEvents(pg, { init, followWatch, requestCapWarning, download, restartWorker, compare }) {
  const { run, keeper, agents, curves, showError, clearError, setRunning } = pg;
  return {
    [EVENT.READY](msg) {
      const first = !run.get().library;
      if (first) {
        applySchema(msg.schema);
        applyCatalogue(msg.catalogue);
      }
      run.set({ library: library(msg) });
      // A restarted worker: settings are kept, the run is gone.
      if (first) init();
      else run.set({ trainerConfig: null });
    },
    [EVENT.TRACK](msg) {
      run.set({ track: msg });
      // Watch moves on to the next track after each episode: the seed field follows it (only then:
      // the first track of a race is the seed field's, or an earlier race's arriving late).
      const seed = Number(msg.key.split("-")[1]);
      if (msg.movedOn && run.get().running === "watch" && seed !== pg.settings.get().seed) followWatch(seed);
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
    [EVENT.COMPARE_BUDGET](msg) {
      compare.onBudget(msg);
    },
    [EVENT.ERROR](msg) {
      if (msg.context === COMMAND.RESTORE) keeper.refused(msg.message);
      else if (msg.context === COMMAND.COMPARE_BUDGET) compare.onRefused(msg.message);
      else showError(`${own(FAILED, msg.context) ?? "Error"}: ${msg.message}`);
      if (msg.context === COMMAND.TRAIN || msg.context === COMMAND.STEP_EPISODE) setRunning("idle");
      if (msg.context === COMMAND.EVALUATE) run.set({ evaluating: null });
      if (msg.fatal && msg.context !== STARTUP) {
        // The wasm instance trapped: start a fresh worker so the page keeps working.
        restartWorker();
        showError(`The simulation crashed: ${msg.message} (restarted; training progress was lost)`);
      }
    },
  };
}

/** The run store's `library` from the ready event: what the worker sent and what the page reads off the catalogue. */
function library(msg) {
  const c = msg.catalogue;
  return { presets: msg.presets, shape: msg.shape, fields: msg.fields, paperRows: msg.paperRows,
    catalogue: c, raceCars: c.constants.maxRaceCars, testTracks: c.testTracks,
    unused: Object.fromEntries(c.methods.map((m) => [m.name, m.unusedSettings])),
    live: new Set(c.liveFields), rewardKeys: new Set(c.stageRewards.flatMap((r) => r.keys)) };
}
