// Types of the playground (`import { mountPlayground } from "ensemble-racer"`) and of the JSON
// the wasm facade (`ensemble-racer/facade`) takes and returns as text.

// The unions of values the library owns are its catalogue's lists (`catalogue()`, in Rust's
// order); tests/e2e/catalogue.test.mjs fails when one here names a value Rust lacks or misses one.

/** The methods a configuration names (`methods`): the paper's five and the project's laps recipe. */
export type Method = "cnn" | "sensor" | "bootstrap" | "multistage" | "ensemble" | "laps";

/** The learning algorithm under every method (`backbones`). */
export type Backbone = "ddpg" | "td3";

/** How the ensemble combines its members' actions (`ensembleWeights`). */
export type EnsembleWeights = "mean" | "learned";

/** Which sensors feed the nets (`featureSets`). */
export type FeatureSet = "paper" | "lookahead" | "track";

/** The shaped reward a stage pays (`stageRewards`), as `stages.stage1_reward` names it. */
export type StageReward = "F1" | "F2" | "Progress";

/** One value of a catalogue list: its name, what a menu shows, and a sentence or three of help. */
export interface CatalogueEntry<Name extends string> {
  name: Name;
  label: string;
  help: string;
}

/** What `catalogue()` (in `ensemble-racer/facade`) returns, parsed: every value the page offers and the shared constants. */
export interface Catalogue {
  /** In the page's menu order; `unusedSettings`: the page's keys that mean nothing for the method. */
  methods: (CatalogueEntry<Method> & { unusedSettings: string[] })[];
  featureSets: CatalogueEntry<FeatureSet>[];
  backbones: CatalogueEntry<Backbone>[];
  ensembleWeights: CatalogueEntry<EnsembleWeights>[];
  /** `weights`: the key of its weights under `stages`; `keys`: the schema keys of those weights. */
  stageRewards: (CatalogueEntry<StageReward> & { weights: string; keys: string[] })[];
  /** The schema keys (`configSchema()`) whose settings take effect on a running trainer's next tick. */
  liveFields: string[];
  /** The tracks the page evaluates on: the development tracks 0–99. */
  testTracks: { seed_start: number; episodes: number; label: string };
  constants: {
    /** Env ticks per simulated second (gym's FPS). */
    ticksPerS: number;
    /** Numbers per quad in a track's tile and kerb arrays. */
    floatsPerQuad: number;
    /** Bytes of the agent's-eye picture (84 × 96 RGB). */
    sceneLen: number;
    /** Most cars in one race. */
    maxRaceCars: number;
    /** Largest seed a JavaScript number holds exactly (2^53 − 1). */
    maxExactSeed: number;
    /** Fewest runs a comparison trains. */
    minComparedRuns: number;
    /** Most runs a comparison trains at once, one worker each. */
    maxComparedRuns: number;
  };
}

/** Every setting of the playground, as the URL hash and `store.get()` hold them. */
export interface PlaygroundState {
  /** Track seed of the track on screen. */
  seed: number;
  method: Method;
  backbone: Backbone;
  weights: EnsembleWeights;
  features: FeatureSet;
  members: number;
  episodes: number;
  trainSeed: number;
  /** m/s; 0 = off. */
  speedCap: number;
  stage2SpeedCap: number;
  stageSwitch: number;
  sim: "realtime" | "4x" | "max";
  drawEvery: number;
  camera: "overview" | "chase";
  /** The runs of a comparison, `method:trainSeed` joined by commas (`"laps:0,sensor:0"`); "" when none is planned. */
  compare: string;
  /** Every other field of the configuration's schema (`configSchema()`), by its key. */
  [key: string]: unknown;
}

/** The playground's state: the one owner of every setting. */
export interface PlaygroundStore {
  get(): PlaygroundState;
  /** Changes settings exactly as the controls would (not range-checked here). */
  set(patch: Partial<PlaygroundState>): void;
  /** Calls `fn` after every change with the keys that changed; returns the unsubscribe. */
  subscribe(fn: (state: PlaygroundState, changed: string[]) => void): () => void;
}

export interface MountOptions {
  /** Initial settings as a URL-hash string, e.g. `"#method=bootstrap&speedCap=45&seed=7"`. */
  state?: string;
  /** Keep the settings in the page's `location.hash` (default false). */
  hash?: boolean;
  /** Keep the run (agent, curves, episode count) in IndexedDB, restored on reload, and the settings in `localStorage` (default true). */
  storage?: boolean;
  /** Watch the best pretrained agent of the manifest at once (default true; never when the reader prefers reduced motion). */
  autoplay?: boolean;
  /**
   * `"full"`: the whole playground (default). `"watch"`: watch-only — the track, the agent menu,
   * Watch, Race and Stop, nothing about training or evaluation; the playground fills the
   * element's height and the track scales to what is left (give the element a height, e.g. the
   * whole of a 600 × 400 iframe). Without this option the state's `controls=0` asks for
   * watch-only. Any other value throws.
   */
  controls?: "full" | "watch";
  /** Where `worker.js` and `pkg/` are (default: this module's folder). */
  base?: string | URL;
  /**
   * Folder with `index.json` and the agent files it lists (default: `agents/` beside this
   * module, which holds the laps agent); `null` for none.
   */
  agents?: string | URL | null;
}

export interface Playground {
  /** The settings; `null` until the worker has sent the presets. */
  readonly store: PlaygroundStore | null;
  /** Frames drawn so far. */
  frames(): number;
  /** Stops the worker and removes the playground and its listeners. */
  destroy(): void;
}

/** Builds the whole playground inside `element` and starts its worker. */
export function mountPlayground(element: HTMLElement, options?: MountOptions): Playground;

// ------------------------------------------------------------------------------------------
// The JSON the facade speaks (configurations, logs, reports, agent files), by field.

export interface NetConfig {
  actor_lr: number;
  critic_lr: number;
  gamma: number;
  tau: number;
  batch_size: number;
  buffer_capacity: number;
  actor_hidden: number[];
  critic_state_hidden: number[];
  critic_joint_hidden: number[];
}

export interface RewardWeights {
  [term: string]: number;
}

/** A training configuration (`presetConfig(method)`, `new WasmTrainer(json)`); a partial one is
 *  filled from the method's preset, unknown keys are refused. */
export interface TrainConfig {
  method: Method;
  episodes: number;
  seed: number;
  track_seed: number;
  features: FeatureSet;
  policy: {
    backbone: Backbone;
    ensemble_size: number;
    ensemble_weights: EnsembleWeights;
    net: NetConfig;
    [key: string]: unknown;
  };
  stages: {
    speed_cap: number | null;
    stage2_speed_cap: number | null;
    stage_switch: number | null;
    stage1_reward: StageReward;
    f1: RewardWeights;
    f2: RewardWeights;
    progress: RewardWeights;
    [key: string]: unknown;
  };
  noise: { sigma: number; theta: number; [key: string]: unknown };
  crash_replay: { crash_replay_ticks: number; [key: string]: unknown };
  warmup_steps: number;
  max_steps: number;
  [key: string]: unknown;
}

export type Termination = "Running" | "AllTilesVisited" | "OutOfBounds" | "Grass" | "TimeLimit" | "Stalled";

/** One finished training episode. */
export interface EpisodeLog {
  episode: number;
  stage: 1 | 2;
  stage_reward: number;
  f1_terms: [number, number, number, number];
  gym_score: number;
  length: number;
  mean_speed: number;
  tiles_fraction: number;
  termination: Termination;
  speed_cap: number | null;
  noise_sigma: number;
}

/** An evaluation's report (`WasmEvaluator.reportJson()`, `racer eval --json`). */
export interface EvalReport {
  avg_reward: number;
  avg_length: number;
  avg_speed: number;
  avg_gym_score: number;
  laps_completed: number;
  episodes: number;
  terminations: Record<string, number>;
  [key: string]: unknown;
}

/** One row of the paper's Table V (`paperTable()`), as `racer table5` prints it beside ours. */
export interface PaperRow {
  /** The row's key in `racer table5`: `cnn`, `sensor`, `bootstrap`, `multistage`, `ensemble`. */
  key: string;
  label: string;
  method: Method;
  /** The paper's average reward: the f1 sum over an episode. */
  reward: number;
  /** The paper's average episode length, ticks. */
  length: number;
  /** The paper's average speed, as it prints it. */
  speed: number;
}

/** An agent file (docs/formats.md in the repository). */
export interface AgentFile {
  format: "ensemble-racer-agent";
  version: 1;
  config: TrainConfig;
  normalisation: { offset: number[]; scale: number[] };
  weights: { kind: "ddpg" | "td3" | "ensemble" | "cnn"; [key: string]: unknown };
  summary: {
    episodes: number;
    steps: number;
    updates: number;
    last20_stage_reward: number;
    last20_length: number;
    last20_gym_score: number;
    evaluation?: EvalReport;
  };
}
