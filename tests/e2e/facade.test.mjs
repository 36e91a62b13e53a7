// The wasm facade on node, fed generated hostile input: wrong types, NaN, negative and huge
// numbers, text that is not JSON, configurations and agent files with sizes past the budget,
// array-likes with lengths that would overflow an allocation, arguments whose valueOf or getters
// free or re-enter the object mid-call, objects forged from a class's prototype. Every call must
// either work or throw an Error with a one-line message; none may trap the instance (a
// WebAssembly.RuntimeError), and the objects keep working afterwards.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { test } from "node:test";
import { ROOT, loadFacade, rng } from "./harness.mjs";

const wasm = await loadFacade();

const agentText = readFileSync(join(ROOT, "www", "agents", "sensor.json"), "utf8");
const agent = JSON.parse(agentText);

function mutatedAgent(pick) {
  const a = structuredClone(agent);
  const net = a.config.policy.net;
  const choices = [
    () => { net.batch_size = 1e11; },
    () => { net.buffer_capacity = 1e12; },
    () => { net.actor_hidden = [100000, 100000]; },
    () => { a.config.policy.ensemble_size = 1e6; },
    () => { a.version = 1.0 + 0.5; },
    () => { a.weights = "weights"; },
    () => { a.config.episodes = -1; },
    () => { delete a.config; },
    () => { a.normalisation = null; },
  ];
  choices[Math.floor(pick() * choices.length)]();
  return JSON.stringify(a);
}

function value(pick) {
  const plain = [undefined, null, true, false, 0, -1, 1, 2.5, NaN, Infinity, -Infinity, 1e12, 2 ** 53, 2 ** 32,
    -(2 ** 31), "", "x", "5", "[]", "{}", "null", "{\"method\": \"sensor\"}", "{\"method\": \"laps\", \"episodes\": 1e9}",
    "{\"method\": \"sensor\", \"epsiodes\": 5}", "{\"method\": \"sensor\", \"policy\": {\"net\": {\"batch_size\": 1e11}}}",
    "{\"method\": \"sensor\", \"policy\": {\"net\": {\"buffer_capacity\": 100000000}}}",
    "{\"method\": \"cnn\", \"pixels\": {\"replay_capacity\": 1000000}}", {}, [], [1, 2, 3], { method: "sensor" },
    "\u0000\uffff", "x".repeat(10_000)];
  const r = pick();
  if (r < 0.15) return mutatedAgent(pick);
  if (r < 0.2) return pick() * 2e9 - 1e9;
  return plain[Math.floor(pick() * plain.length)];
}

/** Runs `fn`; returns "ok" or the error's message; fails the test on a trap or a non-Error. */
function attempt(fn, label) {
  try {
    const out = fn();
    if (out && typeof out.free === "function") out.free();
    return "ok";
  } catch (err) {
    assert.ok(!(err instanceof WebAssembly.RuntimeError), `${label}: trapped: ${err.message}`);
    assert.ok(err instanceof Error, `${label}: threw ${typeof err}: ${String(err)}`);
    assert.ok(err.message.length > 0 && err.message.length < 2000, `${label}: message ${JSON.stringify(err.message?.slice(0, 200))}`);
    return err.message;
  }
}

test("generated hostile arguments get messages, never a trap, and the instance keeps working", () => {
  const pick = rng(20261218);
  const trainer = new wasm.WasmTrainer(JSON.stringify({ method: "sensor", policy: { net: { buffer_capacity: 2000 } } }));
  const race = new wasm.WasmRace(true, 100);
  const calls = [
    ["agentInfo", (v) => wasm.agentInfo(v)],
    ["presetConfig", (v) => wasm.presetConfig(v)],
    ["new WasmTrainer", (v) => new wasm.WasmTrainer(v)],
    ["setStages", (v) => trainer.setStages(v)],
    ["run", (v) => trainer.run(typeof v === "number" ? Math.min(v, 50) : v)],
    ["addEpisodes", (v) => trainer.addEpisodes(v)],
    ["new WasmRace", (v, w) => new wasm.WasmRace(Boolean(w), v)],
    ["addAgent", (v) => race.addAgent(v)],
    ["forAgent", (v, w, x) => wasm.WasmEvaluator.forAgent(v, w, x)],
    ["capWarning", (v, w, x) => wasm.capWarning(v, w, x)],
    ["trackGeometry", (v) => wasm.trackGeometry(v)],
  ];
  let n = 0;
  let refused = 0;
  for (let round = 0; round < 250; round++) {
    for (const [label, call] of calls) {
      const args = [value(pick), value(pick), value(pick)];
      const result = attempt(() => call(...args), `${label}(${args.map((a) => String(a).slice(0, 40)).join(", ")})`);
      n++;
      if (result !== "ok") refused++;
    }
  }
  console.log(`facade fuzz: ${n} calls, ${refused} refused with a message, 0 traps`);
  assert.ok(n >= 2500);
  // Still whole: a fresh trainer trains, the agent file is read back.
  const fresh = new wasm.WasmTrainer(JSON.stringify({ method: "sensor", episodes: 2, policy: { net: { buffer_capacity: 2000 } } }));
  fresh.run(200);
  assert.ok(fresh.totalSteps >= 200);
  assert.match(wasm.agentInfo(agentText), /"method":"sensor"/);
  fresh.free();
  trainer.free();
  race.free();
});

test("sizes past the budget in a configuration or an agent file are refused by name", () => {
  const messages = [
    attempt(() => new wasm.WasmTrainer(JSON.stringify({ method: "sensor", policy: { net: { batch_size: 1e11 } } })), "batch"),
    attempt(() => new wasm.WasmTrainer(JSON.stringify({ method: "sensor", policy: { net: { actor_hidden: [100000, 100000] } } })), "hidden"),
    attempt(() => new wasm.WasmTrainer(JSON.stringify({ method: "sensor", policy: { net: { buffer_capacity: 100000000 } } })), "buffer"),
  ];
  assert.match(messages[0], /batch/);
  assert.match(messages[1], /actor_hidden\[0\] must be a whole number from 1 to 2048/);
  assert.match(messages[2], /GiB one run may use/);
  const a = structuredClone(agent);
  a.config.policy.net.actor_hidden = [100000, 100000];
  assert.match(attempt(() => wasm.agentInfo(JSON.stringify(a)), "agent"), /actor_hidden\[0\] must be a whole number from 1 to 2048/);
  // Counts from JavaScript do not wrap: -1 episodes is refused, not 4,294,967,295.
  assert.match(attempt(() => wasm.WasmEvaluator.forAgent(agentText, -1, 0), "episodes"), /whole number from 1/);
});

test("a compact, actor-only agent file drives; training from it and malformed ones are refused in one line", () => {
  const light = readFileSync(join(ROOT, "www", "agents", "sensor.actor.json"), "utf8");
  assert.deepEqual(JSON.parse(wasm.agentInfo(light)), JSON.parse(wasm.agentInfo(agentText)));
  assert.match(attempt(() => wasm.WasmTrainer.fromAgent(light, "[]"), "train on"), /holds the actor only/);
  const bias = (v) => {
    const a = JSON.parse(light);
    a.weights.actor.net.layers[0].bias = v;
    return JSON.stringify(a);
  };
  for (const [text, want] of [
    [bias("!!!!"), /layers\[0\]\.bias: not base64 text/],
    [bias("AAAA"), /3 bytes is not a whole number of f32 values/],
    [bias("AADAfw=="), /NaN or infinite/],
    [bias([0.5]), /base64 text, not an array/],
    [light.replace('"parts":"actor"', '"parts":"critic"'), /parts must be "all" or "actor"/],
  ]) {
    const message = attempt(() => wasm.agentInfo(text), String(want));
    assert.match(message, want);
    assert.ok(!message.includes("\n"), message);
  }
});

test("the catalogue's maxRaceCars is the number of cars a race takes, one more is refused", () => {
  const max = JSON.parse(wasm.catalogue()).constants.maxRaceCars;
  assert.ok(Number.isInteger(max) && max >= 2, `maxRaceCars = ${max}`);
  const race = new wasm.WasmRace(true, 100);
  for (let i = 0; i < max; i += 1) race.addHuman();
  assert.match(attempt(() => race.addHuman(), "one more"), new RegExp(`at most ${max} cars`));
  assert.equal(race.numCars, max);
  race.free();
});

test("paperTable is the paper's five Table V rows, each for a method the facade names", () => {
  const rows = JSON.parse(wasm.paperTable());
  const methods = JSON.parse(wasm.catalogue()).methods.map((m) => m.name);
  assert.deepEqual(rows.map((r) => r.key), ["cnn", "sensor", "bootstrap", "multistage", "ensemble"]);
  for (const r of rows) {
    assert.ok(methods.includes(r.method), `${r.key}: method ${r.method}`);
    assert.ok(r.label.length > 0 && r.reward > 0 && r.length > 0 && r.speed > 0, JSON.stringify(r));
  }
  // The numbers docs/table5.md prints in its "Paper" columns: both come from experiment::variants.
  const table = readFileSync(join(ROOT, "docs", "table5.md"), "utf8").split("\n");
  for (const r of rows) {
    const line = table.find((l) => l.startsWith(`| ${r.label} |`));
    assert.ok(line, `docs/table5.md has a row ${r.label}`);
    assert.deepEqual(line.split("|").slice(2, 5).map(Number), [r.reward, r.length, r.speed], r.label);
  }
});

// ---------------------------------------------------------------------------------------------
// Hostile calls by family, each a seeded generated set of at least CASES calls. Each family runs
// on an instance of its own (its own wasm memory), so damage one left could not pass unseen
// into the next.

const CASES = 256;
const WASM_BYTES = readFileSync(join(ROOT, "www", "pkg", "ensemble_racer_bg.wasm"));
let instances = 0;

/** A facade with a wasm instance of its own. */
async function freshFacade() {
  const w = await import(`${join(ROOT, "www", "pkg", "ensemble_racer.js")}?instance=${instances++}`);
  w.initSync({ module: WASM_BYTES });
  return w;
}

/**
 * Runs `fn`: "ok", or the message of the Error it threw, which must be one line; fails the test
 * on a trap or on anything thrown that is not an Error.
 */
function refusal(fn, label) {
  try {
    fn();
    return "ok";
  } catch (err) {
    assert.ok(!(err instanceof WebAssembly.RuntimeError), `${label}: trapped: ${err.message}`);
    assert.ok(err instanceof Error, `${label}: threw ${typeof err}: ${String(err)}`);
    assert.ok(err.message.length > 0 && err.message.length < 500 && !err.message.includes("\n"),
      `${label}: not a one-line message: ${JSON.stringify(err.message.slice(0, 300))}`);
    return err.message;
  }
}

const pickOf = (pick) => (list) => list[Math.floor(pick() * list.length)];
const SMALL = { method: "sensor", policy: { net: { buffer_capacity: 2000 } } };

/** The objects a family calls into, each replaced by a fresh one once a case freed it. */
function objects(w) {
  const made = {
    trainer: () => new w.WasmTrainer(JSON.stringify(SMALL)),
    race: () => {
      const r = new w.WasmRace(false, 1_000_000);
      r.addHuman();
      r.start(3);
      return r;
    },
    evaluator: () => w.WasmEvaluator.forAgent(agentText, 3, 0, true),
  };
  const live = Object.fromEntries(Object.entries(made).map(([k, make]) => [k, make()]));
  return {
    live,
    /** Asserts that every object answers a good call; `freed` ones are replaced first (a call on each must be an Error). */
    check(freed, label) {
      for (const key of freed) {
        assert.match(refusal(() => live[key].free(), `${label}: free again`), /null pointer/, label);
        live[key] = made[key]();
      }
      assert.equal(refusal(() => live.trainer.run(2), `${label}: trainer.run`), "ok", `${label}: the trainer still runs`);
      assert.equal(refusal(() => live.race.step([0, 0.5, 0]), `${label}: race.step`), "ok", `${label}: the race still steps`);
      assert.equal(refusal(() => live.evaluator.run(5), `${label}: evaluator.run`), "ok", `${label}: the evaluation still runs`);
      if (live.evaluator.finished) live.evaluator = made.evaluator();
    },
    free() {
      for (const o of Object.values(live)) o.free();
    },
  };
}

test("the calls that trapped are Errors, and each object answers afterwards", async () => {
  const w = await freshFacade();
  const o = objects(w);
  const { live } = o;
  const freeing = (key, value) => ({ valueOf() { live[key].free(); return value; } });
  const cases = [
    ["race.step({length: -1})", () => live.race.step({ length: -1 }), /array of 3 numbers, got length -1/, []],
    ["race.step({length: 2 ** 29})", () => live.race.step({ length: 2 ** 29 }), /got length 536870912/, []],
    ["race.step(new Array(2 ** 31))", () => live.race.step(new Array(2 ** 31 - 1)), /got length/, []],
    ["trainer.run(valueOf frees it)", () => live.trainer.run(freeing("trainer", 1)), /must be a number, got object/, []],
    ["trainer.runFor(valueOf frees it)", () => live.trainer.runFor(freeing("trainer", 0.01)), /must be a number/, []],
    ["trainer.addEpisodes(valueOf frees it)", () => live.trainer.addEpisodes(freeing("trainer", 1)), /must be a number/, []],
    ["race.start(valueOf frees it)", () => live.race.start(freeing("race", 1)), /seed must be a number/, []],
    ["race.totalReward(valueOf frees it)", () => live.race.totalReward(freeing("race", 0)), /car must be a number/, []],
    ["race.isAgent(valueOf frees it)", () => live.race.isAgent(freeing("race", 0)), /car must be a number/, []],
    ["race.scenePtr(valueOf frees it)", () => live.race.scenePtr(freeing("race", 0)), /car must be a number/, []],
    ["evaluator.run(valueOf frees it)", () => live.evaluator.run(freeing("evaluator", 10)), /must be a number/, []],
    ["forTrainer(trainer, valueOf frees the trainer)",
      () => w.WasmEvaluator.forTrainer(live.trainer, freeing("trainer", 2), 0, true), /episodes must be a number/, []],
    ["race.step(entry getter frees the race)", () => {
      const keys = [0, 1, 0];
      Object.defineProperty(keys, 1, { get() { live.race.free(); return 1; } });
      return live.race.step(keys);
    }, /reading it threw/, ["race"]],
    ["forged trainer.run", () => Object.create(w.WasmTrainer.prototype).run(1), /null pointer passed to rust/, []],
    ["forged trainer into forTrainer",
      () => w.WasmEvaluator.forTrainer(Object.create(w.WasmTrainer.prototype), 1, 0, true), /null pointer/, []],
  ];
  for (const [label, call, expected, freed] of cases) {
    assert.match(refusal(call, label), expected, label);
    o.check(freed, label);
  }
  // After a real free() every call is an Error, the getters included.
  const gone = o.live.trainer;
  gone.free();
  assert.match(refusal(() => gone.totalSteps, "freed getter"), /null pointer/);
  assert.match(refusal(() => gone.run(1), "freed run"), /null pointer/);
  o.live.trainer = new w.WasmTrainer(JSON.stringify(SMALL));
  o.check([], "after free");
  o.free();
});

/** An argument for `race.step`: an array-like of some length, shape and entries. */
function arrayLike(pick) {
  const one = pickOf(pick);
  const n = () => one([0, 1, -1, 0.5, NaN, Infinity, -0, 1e30, "1", null, undefined, {}, 2n]);
  const lengths = [-1, 0, 1, 2, 3, 4, 2 ** 29, 2 ** 31, 2 ** 32, 2 ** 53, NaN, Infinity, 3.5, "3", null, -0];
  const kind = Math.floor(pick() * 9);
  if (kind === 0) return Array.from({ length: Math.floor(pick() * 7) }, n);
  if (kind === 1) return Array.from({ length: 3 }, () => pick() * 2 - 1);
  if (kind === 2) return { length: one(lengths), 0: 0, 1: 1, 2: 0 };
  if (kind === 3) {
    const T = one([Float32Array, Float64Array, Int8Array, Uint8Array, Int32Array, Uint16Array]);
    return new T(Math.floor(pick() * 6));
  }
  if (kind === 4) return one(["abc", 3, null, undefined, true, 0n, Symbol("keys"), () => 3, new ArrayBuffer(12)]);
  if (kind === 5) return new Array(one([2 ** 20, 2 ** 29, 2 ** 32 - 1]));
  if (kind === 6) {
    const a = [0, 1, 0];
    Object.defineProperty(a, Math.floor(pick() * 3), { get: one([() => { throw new Error("entry"); }, () => "x", () => 0.5]) });
    return a;
  }
  if (kind === 7) {
    return new Proxy([0, 1, 0], { get(target, key) {
      if (key === "length") return one([3, 2 ** 30, -1]);
      if (pick() < 0.3) throw new Error("trap");
      return target[key];
    } });
  }
  return { get length() { throw new Error("length"); } };
}

/** What an array-like is, for a failure's message, without reading what could throw. */
function describe(keys) {
  const type = typeof keys;
  if (type !== "object" || keys === null) return type === "symbol" ? "a symbol" : `${type} ${String(keys)}`;
  const length = Object.getOwnPropertyDescriptor(keys, "length");
  return `${Object.getPrototypeOf(keys)?.constructor?.name ?? "object"} of length ${length && !length.get ? length.value : "(getter)"}`;
}

test(`lengths: ${CASES} generated array-likes for race.step are stepped or refused, never trapped on`, async () => {
  const w = await freshFacade();
  const o = objects(w);
  const pick = rng(27001);
  let refused = 0;
  for (let i = 0; i < CASES; i++) {
    const keys = arrayLike(pick);
    const label = `case ${i}: step(${describe(keys)})`;
    const result = refusal(() => {
      if (o.live.race.step(keys)) o.live.race.start(i);
    }, label);
    if (result !== "ok") refused++;
    o.check([], label);
  }
  console.log(`lengths: ${CASES} cases, ${refused} refused`);
  assert.ok(refused > CASES / 2);
  o.free();
});

/**
 * A hostile argument for `call`: an object whose valueOf / toPrimitive / getters (or, for arrays,
 * an entry's getter) frees an object, calls back into one (a re-borrow), or throws.
 */
function reentrant(pick, live, freed) {
  const one = pickOf(pick);
  const target = one(["trainer", "race", "evaluator"]);
  const action = one([
    () => { freed.add(target); live[target].free(); },
    () => live.trainer.run(1),
    () => live.race.step([0, 1, 0]),
    () => live.race.numCars,
    () => live.evaluator.run(1),
    () => { throw new Error("from valueOf"); },
    () => { throw "a string"; },
  ]);
  const act = (value) => () => {
    action();
    return value;
  };
  const kind = Math.floor(pick() * 5);
  if (kind === 0) return { valueOf: act(1) };
  if (kind === 1) return { [Symbol.toPrimitive]: act(2) };
  if (kind === 2) return { toString: act("3"), valueOf: act(3) };
  if (kind === 3) {
    const keys = [0, 1, 0];
    Object.defineProperty(keys, Math.floor(pick() * 3), { get: act(0.5) });
    return keys;
  }
  return { get length() { return act(3)(); }, 0: 0, 1: 1, 2: 0 };
}

test(`re-entrancy: ${CASES} generated arguments that free or re-enter the object mid-call never trap`, async () => {
  const w = await freshFacade();
  const o = objects(w);
  const { live } = o;
  const pick = rng(27002);
  const one = pickOf(pick);
  const calls = [
    ["trainer.run", (x) => live.trainer.run(x)],
    ["trainer.runFor", (x) => live.trainer.runFor(x)],
    ["trainer.addEpisodes", (x) => live.trainer.addEpisodes(x)],
    ["trainer.setStages", (x) => live.trainer.setStages(x)],
    ["race.start", (x) => live.race.start(x)],
    ["race.step", (x) => live.race.step(x)],
    ["race.isAgent", (x) => live.race.isAgent(x)],
    ["race.totalReward", (x) => live.race.totalReward(x)],
    ["race.scenePtr", (x) => live.race.scenePtr(x)],
    ["race.addAgent", (x) => live.race.addAgent(x)],
    ["evaluator.run", (x) => live.evaluator.run(x)],
    ["forTrainer episodes", (x) => w.WasmEvaluator.forTrainer(live.trainer, x, 0, true).free()],
    ["forTrainer grass_ends", (x) => w.WasmEvaluator.forTrainer(live.trainer, 1, 0, x).free()],
    ["forAgent seed", (x) => w.WasmEvaluator.forAgent(agentText, 1, x, false).free()],
  ];
  let refused = 0;
  for (let i = 0; i < CASES; i++) {
    const freed = new Set();
    const [name, call] = one(calls);
    const label = `case ${i}: ${name}`;
    if (refusal(() => call(reentrant(pick, live, freed)), label) !== "ok") refused++;
    o.check(freed, label);
  }
  // The trainer's clock is the page's too: a performance.now() (and Date.now()) that frees or
  // re-enters the trainer, or throws, while runFor trains. (It moves on as a clock does: runFor
  // reads it until the slice has passed.)
  const performance = Object.getOwnPropertyDescriptor(globalThis, "performance");
  const dateNow = Date.now;
  for (let i = 0; i < CASES / 8; i++) {
    const freed = new Set();
    const hostile = reentrant(pick, live, freed);
    const act = hostile.valueOf ?? hostile[Symbol.toPrimitive] ?? (() => hostile.length);
    const clock = () => {
      act();
      return dateNow();
    };
    Object.defineProperty(globalThis, "performance", { value: { now: clock }, configurable: true, writable: true });
    if (pick() < 0.5) Date.now = clock;
    try {
      refusal(() => live.trainer.runFor(0.002), `clock ${i}`);
    } finally {
      Object.defineProperty(globalThis, "performance", performance);
      Date.now = dateNow;
    }
    o.check(freed, `clock ${i}`);
  }
  console.log(`re-entrancy: ${CASES + CASES / 8} cases, ${refused} of the first ${CASES} refused`);
  o.free();
});

test(`forged objects: ${CASES} generated calls on objects without a live pointer are Errors`, async () => {
  const w = await freshFacade();
  const o = objects(w);
  const pick = rng(27003);
  const one = pickOf(pick);
  const classes = {
    WasmTrainer: () => new w.WasmTrainer(JSON.stringify(SMALL)),
    WasmRace: () => new w.WasmRace(true, 100),
    WasmEvaluator: () => w.WasmEvaluator.forAgent(agentText, 1, 0, true),
    TrackGeometry: () => w.trackGeometry(1),
  };
  const forge = (name) => {
    const proto = w[name].prototype;
    const kind = Math.floor(pick() * 4);
    if (kind === 0) return Object.create(proto);
    if (kind === 1) return Object.setPrototypeOf({ __wbg_ptr: one([0, undefined, null, NaN, "0"]) }, proto);
    if (kind === 2) return Object.freeze(Object.create(proto));
    const freed = classes[name]();
    freed.free();
    return freed;
  };
  const args = () => one([[], [1], [0, [0, 1, 0]], ["{}"], [agentText]]);
  let n = 0;
  while (n < CASES) {
    const name = one(Object.keys(classes));
    const proto = w[name].prototype;
    const member = one(Object.getOwnPropertyNames(proto).filter((k) => k !== "constructor" && k !== "__destroy_into_raw"));
    const d = Object.getOwnPropertyDescriptor(proto, member);
    const forged = forge(name);
    const label = `case ${n}: forged ${name}.${member}`;
    const result = refusal(() => (d.get ? d.get.call(forged) : d.value.apply(forged, args())), label);
    assert.notEqual(result, "ok", label);
    n++;
    // A forged trainer handed to what borrows one.
    const trainer = forge("WasmTrainer");
    const into = one([
      () => w.WasmEvaluator.forTrainer(trainer, 1, 0, true),
      () => o.live.race.addTrainerAgent(trainer),
      () => w.WasmEvaluator.forTrainer(o.live.race, 1, 0, true),
      () => o.live.race.addTrainerAgent(o.live.evaluator),
    ]);
    assert.notEqual(refusal(into, `case ${n}: a forged trainer as an argument`), "ok");
    n++;
    o.check([], label);
  }
  o.free();
});

test(`out-of-range numbers: ${CASES} generated arguments outside each declared range are refused by name`, async () => {
  const w = await freshFacade();
  const o = objects(w);
  const { live } = o;
  const pick = rng(27004);
  const one = pickOf(pick);
  const maxCars = JSON.parse(w.catalogue()).constants.maxRaceCars;
  const maxSeed = 2 ** 53 - 1;
  // [name, call, min, max, whole, the message's words]; valid values stay small so that no case
  // trains or evaluates for long.
  const ranges = [
    ["trainer.run", (x) => live.trainer.run(x), 0, 1e6, true, /run's steps must be/],
    ["trainer.runFor", (x) => live.trainer.runFor(x), 0, 60, false, /runFor's seconds must be/],
    ["trainer.addEpisodes", (x) => live.trainer.addEpisodes(x), 1, 1e6, true, /addEpisodes' episodes must be/],
    ["race.start", (x) => live.race.start(x), 0, maxSeed, true, /seed must be/],
    ["race.isAgent", (x) => live.race.isAgent(x), 0, maxCars - 1, true, /car must be/],
    ["race.totalReward", (x) => live.race.totalReward(x), 0, maxCars - 1, true, /car must be/],
    ["race.scenePtr", (x) => live.race.scenePtr(x), 0, maxCars - 1, true, /car must be/],
    ["evaluator.run", (x) => live.evaluator.run(x), 0, 1e6, true, /run's ticks must be/],
    ["forAgent episodes", (x) => w.WasmEvaluator.forAgent(agentText, x, 0, true).free(), 1, 100000, true, /episodes must be/],
    ["forTrainer seed", (x) => w.WasmEvaluator.forTrainer(live.trainer, 1, x, true).free(), 0, maxSeed, true, /seed must be/],
    // Functions that borrow no object take their numbers typed, coerced as JavaScript does.
    ["new WasmRace max_steps", (x) => new w.WasmRace(true, x).free(), 1, 2 ** 32 - 1, true, /max_steps must be/, true],
    ["trackGeometry", (x) => w.trackGeometry(x).free(), 0, maxSeed, true, /seed must be/, true],
    ["benchEnv", (x) => w.benchEnv(x), 0, 600, false, /seconds must be/, true],
  ];
  const outside = (min, max, whole) => one([
    min - 1, max + 1, min - 0.5, max + 1e-9 * Math.max(1, max), whole ? min + 0.5 : NaN, NaN, Infinity, -Infinity,
    -1e308, 1e308, 2 ** 64, -(2 ** 31), "5", "", null, undefined, true, {}, [], [1], 5n,
  ]);
  let refused = 0;
  for (let i = 0; i < CASES; i++) {
    const [name, call, min, max, whole, words, coerces] = one(ranges);
    let x = outside(min, max, whole);
    const seen = coerces && typeof x !== "bigint" ? Number(x) : x;
    if (typeof seen === "number" && seen >= min && seen <= max && !(whole && !Number.isInteger(seen))) x = max + 1;
    const label = `case ${i}: ${name}(${typeof x === "bigint" ? `${x}n` : String(x)})`;
    const message = refusal(() => call(x), label);
    assert.notEqual(message, "ok", `${label} is outside ${min} ..= ${max}`);
    // Facade functions that take a number typed (no object borrowed) may coerce it first; the
    // methods refuse what is not a number before looking at it.
    if (!/must be a number|must be true or false|Cannot convert|Cannot mix BigInt/.test(message)) {
      assert.match(message, words, label);
    }
    refused++;
    o.check([], label);
  }
  // Each range's own ends are taken where that is quick.
  assert.equal(refusal(() => live.race.isAgent(maxCars - 1), "last car"), "ok");
  assert.equal(refusal(() => w.trackGeometry(maxSeed).free(), "largest seed"), "ok");
  assert.equal(refusal(() => live.trainer.runFor(0), "runFor(0)"), "ok");
  console.log(`out-of-range numbers: ${refused} of ${CASES} refused`);
  o.free();
});
