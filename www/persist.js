// The run kept in this browser, so that a reload loses nothing: the agent training here, its
// episode logs and setting marks, in IndexedDB, saved on Pause and every 30 s of training. Each
// tab owns one run, named by a key it holds as a Web Lock for as long as it lives; a page opening
// takes over the most recent saved run of its method that no live tab holds, so two tabs never
// write the same run. A record this page cannot read (damaged, or of another format) is
// discarded with one line saying why; the worker checks the agent and logs themselves.
import { COMMAND, PURPOSE } from "./protocol.js";
import { METHODS, own } from "./state.js";

const DB_NAME = "ensemble-racer";
const DB_VERSION = 1;
const STORE = "runs";
const LOCK_PREFIX = "ensemble-racer:run:";
/** The layout of a saved record (below); a record of another layout is discarded. */
export const RUN_FORMAT = 1;
/** Saved runs kept besides those of live tabs; older ones are deleted when a page opens. */
const KEEP_RUNS = 4;
/** Training saves at least this often (and on every Pause). */
const SAVE_EVERY_MS = 30_000;
const UNKEPT = "training goes on, but a reload will lose it";
/** How long the page waits for the database to open (another tab can hold it up) before going on without it. */
const OPEN_TIMEOUT_MS = 3_000;

/** A saved run: { format, method, savedAt (ms since 1970), agent (agent-file JSON), logs, settingMarks }. */
function record(method, agent, { logs, settingMarks }) {
  return { format: RUN_FORMAT, method, savedAt: Date.now(), agent, logs, settingMarks };
}

/** Why `value` is not a record this page restores, or "" when it is one. */
function recordProblem(value) {
  if (value === null || typeof value !== "object") return "it is not a saved run";
  if (value.format !== RUN_FORMAT) {
    return `it was saved by another version of the playground (format ${JSON.stringify(value.format) ?? "missing"}, this page reads ${RUN_FORMAT})`;
  }
  if (typeof value.agent !== "string" || !Array.isArray(value.logs) || !own(METHODS, value.method)) {
    return "it is damaged (its agent, episode logs or method are missing)";
  }
  return "";
}

/** An IDBRequest as a promise of its result. */
function settled(req) {
  return new Promise((resolve, reject) => {
    req.onsuccess = () => resolve(req.result);
    req.onerror = () => reject(req.error);
  });
}

/** The database, its one store created on first use; rejects when it does not open in OPEN_TIMEOUT_MS. */
function openDb() {
  if (typeof indexedDB === "undefined") return Promise.reject(new Error("no IndexedDB"));
  const req = indexedDB.open(DB_NAME, DB_VERSION);
  req.onupgradeneeded = () => req.result.createObjectStore(STORE);
  let timer;
  const late = new Promise((_, reject) => {
    timer = setTimeout(() => {
      // Should it open after all, it is not used: close it.
      req.addEventListener("success", () => req.result.close());
      reject(new Error(`it did not open in ${OPEN_TIMEOUT_MS / 1000} s`));
    }, OPEN_TIMEOUT_MS);
  });
  return Promise.race([settled(req), late]).finally(() => clearTimeout(timer));
}

/** Deletes every run saved in this browser, live tabs' too (a clean start: the browser tests use it). */
export async function forgetSavedRuns() {
  const db = await openDb();
  try {
    await inStore(db, "readwrite", (s) => s.clear());
  } finally {
    db.close();
  }
}

/** Runs `body(store)` in a transaction; resolves when it is committed (a full disk rejects). */
function inStore(db, mode, body) {
  return new Promise((resolve, reject) => {
    const tx = db.transaction(STORE, mode);
    const result = body(tx.objectStore(STORE));
    tx.oncomplete = () => resolve(result);
    tx.onabort = () => reject(tx.error ?? new Error("transaction aborted"));
    tx.onerror = () => reject(tx.error);
  });
}

/** Every saved run as { key, value }, the most recent first. */
async function savedRuns(db) {
  const [keys, values] = await inStore(db, "readonly", (s) => Promise.all([settled(s.getAllKeys()), settled(s.getAll())]));
  const runs = keys.map((key, k) => ({ key, value: values[k] }));
  const time = (r) => Number(r.value?.savedAt) || 0;
  return runs.sort((a, b) => time(b) - time(a));
}

/**
 * Takes the lock of run `key` if no other tab holds it; resolves to the function that releases
 * it, or null. Without Web Locks every run counts as free and `shared` is set.
 */
function tryLock(key) {
  const shared = () => Object.assign(() => {}, { shared: true });
  if (!navigator.locks) return Promise.resolve(shared());
  return new Promise((resolve) => {
    navigator.locks.request(LOCK_PREFIX + key, { ifAvailable: true }, (lock) => {
      if (!lock) return resolve(null);
      return new Promise((release) => resolve(release));
    }).catch(() => resolve(shared()));
  });
}

/** A key no other run has. */
function freshKey() {
  return `${Date.now().toString(36)}-${Math.random().toString(36).slice(2, 10)}`;
}

/**
 * Finds the run this tab owns: the most recent free one of `method`, or a fresh key. Deletes
 * unreadable records (their problems in `discarded`) and free ones past KEEP_RUNS.
 */
async function claim(db, method) {
  const discarded = [];
  let owned = null;
  let kept = 0;
  for (const { key, value } of await savedRuns(db)) {
    const release = await tryLock(key);
    if (!release) continue; // a live tab's run
    const problem = recordProblem(value);
    const mine = !owned && !problem && value.method === method;
    if (problem) discarded.push(problem);
    if (problem || (!mine && ++kept > KEEP_RUNS)) await inStore(db, "readwrite", (s) => s.delete(key));
    if (mine) owned = { key, release, value };
    else release();
  }
  // Without locks another tab may restore the same record: this one writes under its own key.
  if (owned?.release.shared) owned.key = freshKey();
  if (!owned) {
    const key = freshKey();
    owned = { key, release: (await tryLock(key)) ?? (() => {}), value: null };
  }
  return { ...owned, discarded };
}

/** "13:52", the time of `ms` on this computer's clock. */
function clock(ms) {
  return new Date(ms).toLocaleTimeString([], { hour: "2-digit", minute: "2-digit", hourCycle: "h23" });
}

/**
 * The keeper of this tab's run, writing `run` (`logs`, `settingMarks`, `persistNote`) and
 * asking the worker through `send`; does nothing when `enabled` is false. Returns
 * { restore(method) (resolves true when a saved run was sent to the worker), restored(),
 * refused(message), due() (saves when training has gone SAVE_EVERY_MS unsaved), saveNow(),
 * saved(json), forget(), release() }.
 */
export function runKeeper(run, send, enabled) {
  let db = null;
  let key = null;
  let release = () => {};
  let pending = null; // the record sent to the worker, until it answers
  let lastSave = 0;
  let failing = false;
  let queue = Promise.resolve(); // writes in the order they were asked for
  const note = (persistNote) => run.set({ persistNote });

  /** Queues `body(db)`; a failure is said in one line and stops no one. */
  function write(body) {
    queue = queue.then(() => db && body(db)).then(() => {
      if (failing) note("");
      failing = false;
    }, (err) => {
      failing = true;
      note(`Could not keep this run in the browser (${err?.name ?? "error"}: ${err?.message ?? err}): ${UNKEPT}.`);
    });
  }

  /** Asks the worker for the agent, to be saved with the logs when it comes (`saved`). */
  function saveNow() {
    if (!db || !run.get().trainerConfig) return;
    lastSave = Date.now();
    send({ type: COMMAND.SAVE, purpose: PURPOSE.STORE });
  }

  return {
    async restore(method) {
      if (!enabled) return false;
      try {
        db = await openDb();
        const owned = await claim(db, method);
        ({ key, release } = owned);
        if (owned.discarded.length) note(`Discarded the run saved in this browser: ${owned.discarded[0]}.`);
        if (!owned.value) return false;
        pending = owned.value;
        send({ type: COMMAND.RESTORE, agent: pending.agent, logs: pending.logs });
        return true;
      } catch (err) {
        db = null;
        note(`This browser cannot keep the run (${err?.message ?? err}): ${UNKEPT}.`);
        return false;
      }
    },
    restored() {
      const { logs, settingMarks, savedAt, method } = pending;
      pending = null;
      const total = run.get().trainerConfig?.episodes ?? "?";
      run.set({ logs, settingMarks: Array.isArray(settingMarks) ? settingMarks : [] });
      note(`Restored from this browser: ${METHODS[method].label}, ${logs.length} of ${total} episodes, ` +
        `saved ${clock(savedAt)} · Train goes on with an empty replay buffer.`);
    },
    refused(message) {
      pending = null;
      note(`Discarded the run saved in this browser: ${message}.`);
      write((db) => inStore(db, "readwrite", (s) => s.delete(key)));
    },
    due() {
      if (run.get().running === "train" && Date.now() - lastSave >= SAVE_EVERY_MS) saveNow();
    },
    saveNow,
    saved(json) {
      const state = run.get();
      const method = state.trainerConfig?.method;
      if (own(METHODS, method)) write((db) => inStore(db, "readwrite", (s) => s.put(record(method, json, state), key)));
    },
    forget() {
      write((db) => inStore(db, "readwrite", (s) => s.delete(key)));
    },
    release() {
      release();
    },
  };
}

/** While `run` trains, leaving the page asks first (until `signal` aborts). */
export function leaveGuard(run, signal) {
  const ask = (event) => {
    event.preventDefault();
    event.returnValue = ""; // what older Chromium still needs
  };
  let armed = false;
  run.subscribe((state) => {
    const training = state.running === "train";
    if (training === armed || signal.aborted) return;
    armed = training;
    if (armed) window.addEventListener("beforeunload", ask, { signal });
    else window.removeEventListener("beforeunload", ask);
  });
}
