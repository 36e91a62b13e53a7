// Compare mode: two to four runs (methods, or seeds of one method) trained at once, one worker
// each, speaking the same protocol (protocol.js) as the page's own worker but sending no frames.
// Before any worker starts, the page's worker checks that the runs' memory fits the budget
// together (the facade's `compareBudget`); a run whose worker fails ends alone, with its message,
// and the others keep training. Each run's agent joins the agent menu (agents.js) when it pauses
// or finishes, so Watch, Race and Evaluate take it like any other. The runs live in the compare
// store (state.js `createCompareStore`); compare-view.js draws them.
import { COMMAND, EVENT, PURPOSE } from "./protocol.js";
import { COMPARE_KEY, METHODS, compareConfig, compareText, createCompareStore } from "./state.js";

/** A run whose worker is still there. */
export const LIVE = new Set(["starting", "training", "paused", "finished"]);

/** A run that takes a core. */
const TRAINING = new Set(["starting", "training"]);

/**
 * The runs that take a core (the compared ones starting or training, and the page's own run while
 * it trains: `running` is the page's) and the cores they have (all of `cores` but the page's).
 */
export function coreUse(runs, cores, running) {
  return { live: runs.filter((r) => TRAINING.has(r.status)).length + (running === "train" ? 1 : 0), free: Math.max(1, cores - 1) };
}

/**
 * How many runs this machine compares at once: a worker per core but the page's own, at least the
 * library's fewest and at most its most (`catalogue().constants`).
 */
export function workerLimit(constants, cores) {
  return Math.min(constants.maxComparedRuns, Math.max(constants.minComparedRuns, cores - 1));
}

/** The agent menu's name for compared run `id`'s agent. */
export const comparedAgent = (id) => `compared-${id}`;

/**
 * Why `n` more runs cannot start beside `live` others ("" when they can): fewer than `least`, or
 * more than this machine's `limit` for its `cores`.
 */
function countRefusal(n, live, least, limit, cores) {
  if (n < least) return `Pick at least ${least} runs to compare.`;
  if (n <= limit - live) return "";
  return `This machine trains at most ${limit} compared runs at once (${cores} cores, one kept for the page)` +
    (live ? `; ${live} run${live === 1 ? " is" : "s are"} still there: remove ${live === 1 ? "it" : "some"} first.` : ".");
}

/**
 * What each event of a compared run's worker does, keyed by EVENT: called with the run's id and
 * the message. `agents`: the agent menu (agents.js); `update(id, patch)`, `runOf(id)`,
 * `post(id, msg)`, `fail(id, message)`: the comparison's.
 */
function runEvents(agents, { update, runOf, post, fail }) {
  return {
    [EVENT.READY](id) {
      post(id, { type: COMMAND.SETTINGS, sim: "max", frames: false });
      post(id, { type: COMMAND.TRAIN, config: runOf(id).config, resume: false });
      update(id, { status: "training" });
    },
    [EVENT.LOGS](id, msg) {
      update(id, (r) => ({ logs: r.logs.concat(msg.logs) }));
    },
    [EVENT.PAUSED](id, msg) {
      update(id, { status: msg.finished ? "finished" : "paused", fingerprint: msg.fingerprint });
      post(id, { type: COMMAND.SAVE, purpose: PURPOSE.STORE });
    },
    [EVENT.AGENT](id, msg) {
      const r = runOf(id);
      const name = `compared ${r.tag}: ${r.label}, ${r.logs.length} episodes`;
      // In the menu in the runs' order, whichever finishes first.
      agents.add(comparedAgent(id), { label: `${name} (compared here)`, name, json: msg.json, source: "compared", method: r.method, order: id });
    },
    [EVENT.ERROR](id, msg) {
      fail(id, msg.message);
    },
  };
}

/**
 * The comparison of playground `pg` (its run store, settings, agents, send to its own worker);
 * `newWorker()` starts a worker as the page's own is started. Returns { store, limit(), start(runs),
 * onBudget(msg), onRefused(message), stop(id), resume(id), remove(id), destroy() }.
 */
export function comparison(pg, newWorker) {
  const store = createCompareStore(navigator.hardwareConcurrency || 1);
  const workers = new Map(); // id → Worker
  let serial = 0;
  const constants = () => pg.run.get().library.catalogue.constants;
  const limit = () => workerLimit(constants(), store.get().cores);

  function update(id, patch) {
    store.set({ runs: store.get().runs.map((r) => (r.id === id ? { ...r, ...(typeof patch === "function" ? patch(r) : patch) } : r)) });
  }
  const runOf = (id) => store.get().runs.find((r) => r.id === id);
  const post = (id, msg) => workers.get(id)?.postMessage(msg);

  /** Ends run `id` with `message`; its worker goes, the others train on. */
  function fail(id, message) {
    workers.get(id)?.terminate();
    workers.delete(id);
    update(id, { status: "failed", message });
  }

  const onRunEvent = runEvents(pg.agents, { update, runOf, post, fail });

  function spawn(runs, configs) {
    const used = new Set(store.get().runs.filter((r) => LIVE.has(r.status)).map((r) => r.style));
    const styles = [0, 1, 2, 3].filter((k) => !used.has(k));
    // A run's number (its tag on the charts, the list and its agent's name) is never reused, so
    // two runs of one comparison's life never share a name; its colour and dash are a free slot's.
    const fresh = runs.map((r, i) => {
      const id = ++serial;
      return {
        id, method: r.method, seed: r.seed, label: `${METHODS[r.method]?.label ?? r.method} · seed ${r.seed}`,
        tag: String(id), style: styles[i], config: configs[i], status: "starting", message: "", logs: [], fingerprint: "",
      };
    });
    store.set({ runs: store.get().runs.concat(fresh), checking: null, refusal: "" });
    // A watch takes much of the core kept for the page (its car drawn 60 times a second, and its
    // worker driving it): where the runs share cores it stops, so that they train faster
    // (docs/performance.md measures them). Watch starts it again.
    const { live, free } = coreUse(store.get().runs, store.get().cores, pg.run.get().running);
    if (live > free && pg.run.get().running === "watch") {
      pg.send({ type: COMMAND.STOP });
      pg.setRunning("idle");
      store.set({ stoppedWatch: true });
    }
    for (const r of fresh) {
      const worker = newWorker();
      workers.set(r.id, worker);
      worker.onmessage = (event) => {
        const msg = event.data;
        if (workers.get(r.id) === worker && Object.hasOwn(onRunEvent, msg?.type)) onRunEvent[msg.type](r.id, msg);
      };
      worker.onerror = (event) => fail(r.id, `its worker failed: ${event.message ?? "unknown error"}`);
    }
  }

  return {
    store,
    limit,
    /**
     * Asks the page's worker whether `runs` ([{ method, seed }]) fit the memory budget together;
     * `onBudget` starts them. Refused at once: fewer runs than the library's fewest, or more than
     * this machine's limit leaves beside the compared runs still there.
     */
    start(runs) {
      const live = store.get().runs.filter((r) => LIVE.has(r.status)).length;
      const refusal = countRefusal(runs.length, live, constants().minComparedRuns, limit(), store.get().cores);
      if (refusal) {
        store.set({ refusal });
        return;
      }
      const configs = runs.map((r) => compareConfig(pg.settings.get(), pg.presets(), r));
      store.set({ checking: { runs, configs }, refusal: "" });
      pg.settings.set({ [COMPARE_KEY]: compareText(runs) });
      pg.send({ type: COMMAND.COMPARE_BUDGET, configs });
    },
    /** The page's worker answered COMPARE_BUDGET: start the runs, or say how many fit. */
    onBudget(msg) {
      const { checking } = store.get();
      if (!checking || msg.configs.length !== checking.configs.length) return;
      if (msg.fit.message) store.set({ checking: null, refusal: `Not started: ${msg.fit.message}.` });
      else spawn(checking.runs, checking.configs);
    },
    /** The page's worker refused one of the configurations, or restarted before it answered. */
    onRefused(message) {
      if (store.get().checking) store.set({ checking: null, refusal: `Not started: ${message}` });
    },
    stop(id) {
      post(id, { type: COMMAND.PAUSE });
    },
    resume(id) {
      const r = runOf(id);
      if (r?.status !== "paused") return;
      post(id, { type: COMMAND.TRAIN, config: r.config, resume: true });
      update(id, { status: "training" });
    },
    /** Ends run `id` and takes it off the list and the charts (its agent stays in the menu). */
    remove(id) {
      workers.get(id)?.terminate();
      workers.delete(id);
      store.set({ runs: store.get().runs.filter((r) => r.id !== id) });
    },
    destroy() {
      for (const w of workers.values()) w.terminate();
      workers.clear();
    },
  };
}
