// The messages between the page (playground.js) and the simulation worker (worker.js), declared
// once for both. Every message is an object `{ type, ...fields }`; each entry below names its
// type and the fields it carries. Configurations, logs, reports and agent files cross as the
// library's JSON (parsed), car views, visited tiles and pictures as transferred typed arrays.

/** Page → worker. The worker handles one at a time; a command that fails answers with EVENT.ERROR. */
export const COMMAND = Object.freeze({
  /** { config, resume }: build a trainer from the TrainConfig `config` (kept when `resume` and one exists), then train. */
  TRAIN: "train",
  /** { agent, logs }: continue the run saved as agent-file JSON `agent` and its EpisodeLogs (EVENT.TRAINER, then EVENT.RESTORED). */
  RESTORE: "restore",
  /** {}: pause training; the trainer is kept. */
  PAUSE: "pause",
  /** { episodes }: give a finished run that many more episodes. */
  MORE: "more",
  /** { config }: as TRAIN with `resume`, but pause at the end of the current episode. */
  STEP_EPISODE: "stepEpisode",
  /** {}: forget the trainer. */
  RESET: "reset",
  /** { stages }: new StageConfig (rewards, caps, switch) for the running trainer, from the next tick. */
  STAGES: "stages",
  /** { sim, drawEvery, wantScene, frames }: simulation speed, which episodes are drawn, whether to send the CNN's picture; `frames: false`: send no frames or replays at all (a compared run's worker). */
  SETTINGS: "settings",
  /** { kind: "watch"|"race"|"drive", cars: [{ kind: "agent", json, name } | { kind: "trainer" } | { kind: "human" }], seed, grassEnds, scene }: start a run on track `seed`. */
  RACE: "race",
  /** {}: stop watching, racing or driving. */
  STOP: "stop",
  /** { action: [steer, gas, brake] }: what the person driving holds. */
  KEYS: "keys",
  /** { source: "trainer"|"agent", json?, episodes, seedStart, grassEnds }: evaluate on tracks seedStart… without noise; `grassEnds`: a car on the grass ends its episode. */
  EVALUATE: "evaluate",
  /** { purpose: PURPOSE.STORE|PURPOSE.DOWNLOAD }: send the trainer's agent file back (EVENT.AGENT, after the logs so far). */
  SAVE: "save",
  /** { json, name, purpose }: check an agent file (EVENT.INSPECTED or EVENT.ERROR). */
  INSPECT: "inspect",
  /** { speedCap, lengthM }: whether the cap can finish a lap of that length (EVENT.CAP_WARNING). */
  CAP_WARNING: "capWarning",
  /** { seed }: the geometry of track `seed` (EVENT.TRACK). */
  GEOMETRY: "geometry",
  /** { configs }: whether the TrainConfigs of a comparison fit the memory budget together (EVENT.COMPARE_BUDGET). */
  COMPARE_BUDGET: "compareBudget",
});

/** Worker → page. */
export const EVENT = Object.freeze({
  /** { presets, schema, catalogue, shape, fields, paperRows }: the facade loaded: each method's preset, the config schema, the catalogue (`catalogue()`: every method and choice with its label and help, each method's unused settings, the live fields and reward keys, the evaluation tracks and the shared constants), the car's shape, the car-view field offsets, the paper's Table V rows (`paperTable()`). */
  READY: "ready",
  /** { key, tiles, kerbs, kerbRed, floatsPerQuad, playfieldM, tileCount, lengthM, attempts, movedOn }: the track that the next frames (or `key`) are on; `tiles` and `kerbs` hold `floatsPerQuad` numbers per quad; `movedOn` (races only): a watch went on to this next track by itself. */
  TRACK: "track",
  /** { text }: why the speed cap cannot finish a lap ("" when it can). */
  CAP_WARNING: "cap-warning",
  /** { mode, key, views, touched, scene, steps, episode, stage, termination, seats }: a snapshot to draw. */
  FRAME: "frame",
  /** { logs }: EpisodeLogs of the episodes that ended, in order. */
  LOGS: "logs",
  /** { episodesPerS, stepsPerS, updatesPerS, episodes, steps, updates, finished, training, trainSeconds, trainSteps }: once a second while a trainer exists; `training`: it is training now; `trainSeconds` and `trainSteps`: the wall time and env steps this worker has trained the run (a restored run's earlier ones are not counted). */
  STATS: "stats",
  /** { speedCap }: the cap the trainer applies now (after TRAIN and every STAGES). */
  CAP: "cap",
  /** { episode, path, geometry }: the latest finished episode's path (x, y, angle per tick) and its track, for the replay. */
  REPLAY: "replay",
  /** { config }: the trainer's config (a new or extended run), or null after RESET. */
  TRAINER: "trainer",
  /** { episodes, finished }: the run COMMAND.RESTORE sent is the trainer now, after that many episodes. */
  RESTORED: "restored",
  /** { finished, fingerprint }: training paused (asked, one episode stepped, or every episode trained); `fingerprint`: the run's history so far as 16 hex digits (`WasmTrainer.fingerprint()`). */
  PAUSED: "paused",
  /** { name, speedCap }: a watch started: the car's name and the speed cap it was trained with (m/s; null: none; the final stage's for two stages). */
  WATCHING: "watching",
  /** { kind, seed, termination, steps, results }: a watch, race or drive on track `seed` ended; `results` ranks the cars. */
  RACE_OVER: "race-over",
  /** { progress }: the share of the evaluation done. */
  EVAL_PROGRESS: "eval-progress",
  /** { report, config }: the EvalReport (Table V metrics and the Fig. 4 bins) and the EvalConfig it ran (tracks, grass rule). */
  EVAL_DONE: "eval-done",
  /** { purpose, json }: the agent file SAVE asked for. */
  AGENT: "agent",
  /** { name, purpose, json, info }: an agent file INSPECT accepted, with its summary. */
  INSPECTED: "inspected",
  /** { configs, fit }: COMMAND.COMPARE_BUDGET's answer, the facade's `compareBudget` ({ runs, fits, needBytes, budgetBytes, message }). */
  COMPARE_BUDGET: "compare-budget",
  /** { context, message, fatal }: `context` is the command or mode that failed, or STARTUP; `fatal`: the instance trapped. */
  ERROR: "error",
});

/** What an agent file is saved for (COMMAND.SAVE, EVENT.AGENT) or inspected for (COMMAND.INSPECT). */
export const PURPOSE = Object.freeze({
  /** Kept in this browser with the run's logs (persist.js), and listed as "last trained here". */
  STORE: "store",
  /** Offered to the person as a file. */
  DOWNLOAD: "download",
  /** Uploaded by the person, to drive. */
  LOAD: "load",
});

/** EVENT.ERROR's context when the worker could not load the facade at all. */
export const STARTUP = "start";
