// The wasm facade on node, fed generated hostile input: wrong types, NaN, negative and huge
// numbers, text that is not JSON, configurations and agent files with sizes past the budget.
// Every call must either work or throw an Error with a message; none may trap the instance
// (a WebAssembly.RuntimeError), and the instance keeps working afterwards.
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
  assert.match(messages[1], /wider than 2048/);
  assert.match(messages[2], /GiB one run may use/);
  const a = structuredClone(agent);
  a.config.policy.net.actor_hidden = [100000, 100000];
  assert.match(attempt(() => wasm.agentInfo(JSON.stringify(a)), "agent"), /wider than 2048/);
  // Counts from JavaScript do not wrap: -1 episodes is refused, not 4,294,967,295.
  assert.match(attempt(() => wasm.WasmEvaluator.forAgent(agentText, -1, 0), "episodes"), /whole number from 1/);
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
