// The page's state on node, fed generated links: random keys (real and made up, prototype names
// such as "constructor" and "__proto__" among them) with random values (valid, out of range,
// NaN, not numbers, huge, repeated). Reading a link never throws, every value it keeps is in its
// field's range (so nothing invalid reaches the worker or localStorage), and the link written
// back from a state reads back as the same state. Then the page itself, in Chromium, opened at
// links that name prototype members: it starts and reports them as unknown keys.
import assert from "node:assert/strict";
import { test } from "node:test";
import { loadFacade, openPlayground, rng, useServerAndBrowser } from "./harness.mjs";
import {
  CHOICES, FIELDS, applyCatalogue, applySchema, checkField, compareRuns, defaultState, hashFromState, hashProblems,
  stateFromHash,
} from "../../www/state.js";

const ctx = useServerAndBrowser();
/** Names every object has through its prototype; a link may carry any of them as a key or a value. */
const PROTOTYPE_NAMES = ["constructor", "__proto__", "toString", "hasOwnProperty", "valueOf", "prototype", "isPrototypeOf"];

const wasm = await loadFacade();
const catalogue = JSON.parse(wasm.catalogue());
applySchema(JSON.parse(wasm.configSchema()));
applyCatalogue(catalogue);
const presets = Object.fromEntries(catalogue.methods.map((m) => [m.name, JSON.parse(wasm.presetConfig(m.name))]));


test("generated links never throw, keep only in-range values and round-trip", () => {
  const pick = rng(7);
  const keys = [...Object.keys(FIELDS), ...Object.keys(CHOICES), "embed", "controls", "grassEnds", "compare", "bogus", "",
    ...PROTOTYPE_NAMES];
  const values = ["", "0", "1", "-1", "abc", "NaN", "Infinity", "1e308", "2.5", "99999999999999999999", "0x10",
    "%E2%88%9E", "true", "false", "laps", "sensor", "td3", "max", "chase", " 7 ", "1,2", "laps:1,sensor:2", "laps:-1,cnn:3",
    "sensor:1:2", "constructor:1", ...PROTOTYPE_NAMES];
  for (let i = 0; i < 3000; i++) {
    const n = Math.floor(pick() * 6);
    const parts = [];
    for (let k = 0; k < n; k++) {
      const key = keys[Math.floor(pick() * keys.length)];
      const value = pick() < 0.3 ? String(Math.floor(pick() * 2e6) - 1e6) : values[Math.floor(pick() * values.length)];
      parts.push(`${key}=${value}`);
    }
    const hash = "#" + parts.join("&");
    const state = stateFromHash(hash, presets);
    hashProblems(hash);
    for (const key of Object.keys(FIELDS)) {
      const checked = checkField(key, state[key], state);
      // The stage switch is checked against the episode count only on the page's own edits.
      if (key !== "stageSwitch") assert.ok(checked.ok, `${hash}: ${key} = ${state[key]}: ${checked.hint}`);
    }
    for (const [key, spec] of Object.entries(CHOICES)) {
      assert.ok(spec.options.includes(state[key]), `${hash}: ${key} = ${state[key]}`);
    }
    // The comparison keeps only runs of a known method and an in-range training seed.
    for (const { method, seed } of compareRuns(state.compare).runs) {
      assert.ok(Object.hasOwn(presets, method) && checkField("trainSeed", seed, state).ok, `${hash}: compare ${state.compare}`);
    }
    const again = stateFromHash(hashFromState(state, presets), presets);
    assert.deepEqual(again, state, hash);
  }
});

test("a link's comparison keeps its valid runs in order and names each one it drops", () => {
  const hash = "#compare=sensor:3,nope:1,laps:-1,laps,laps:2";
  assert.equal(stateFromHash(hash, presets).compare, "sensor:3,laps:2");
  assert.deepEqual(hashProblems(hash), [['compare: not a method:seed "nope:1"',
    `compare: ${checkField("trainSeed", -1, null).hint}`, 'compare: not a method:seed "laps"'].join("; ")]);
  assert.equal(hashFromState({ ...defaultState(presets), compare: "sensor:3,laps:2" }, presets), "#seed=0&compare=sensor%3A3%2Claps%3A2");
});

test("the page's fields take their ranges from the library's schema, which the library enforces", () => {
  const schema = JSON.parse(wasm.configSchema());
  assert.equal(FIELDS.batch.max, schema.find((f) => f.key === "batch").max);
  assert.deepEqual(FIELDS.speedCap.path, ["stages", "speed_cap"]);
  // Just past the page's range is refused by the library too, naming the same field.
  const cfg = JSON.parse(wasm.presetConfig("bootstrap"));
  cfg.stages.speed_cap = FIELDS.speedCap.max + 1;
  assert.throws(() => new wasm.WasmTrainer(JSON.stringify(cfg)), /stages\.speed_cap must be from 0 \(exclusive\) to 100 m\/s/);
  assert.equal(checkField("speedCap", FIELDS.speedCap.max + 1, null).ok, false);
  assert.throws(() => applySchema(schema.concat([{ key: "newThing" }])), /no field for the schema's newThing/);
});

test("prototype names in a link are unknown keys and options, never lookups that stop the page", () => {
  const defaults = defaultState(presets);
  for (const name of PROTOTYPE_NAMES) {
    assert.deepEqual(stateFromHash(`#${name}=1`, presets), defaults, name);
    assert.deepEqual(hashProblems(`#${name}=1`), [`unknown key ${JSON.stringify(name)}`], name);
    assert.deepEqual(stateFromHash(`#method=${name}&backbone=${name}`, presets), defaults, name);
    assert.deepEqual(hashProblems(`#method=${name}`), [`method: no option ${JSON.stringify(name)}`], name);
  }
  assert.throws(() => checkField("constructor", "1", null), /the page has no field constructor/);
});

test("the page opened at #constructor=1&__proto__=1&toString=1 becomes ready and reports the three keys", async () => {
  const page = await openPlayground(ctx, "#constructor=1&__proto__=1&toString=1&seed=2");
  await page.waitForSelector(".er-error:not([hidden])");
  assert.equal(await page.textContent(".er-error"),
    'Ignored in the link: unknown key "constructor"; unknown key "__proto__"; unknown key "toString"');
  await page.close();
  const method = await openPlayground(ctx, "#method=constructor&seed=2");
  await method.waitForSelector(".er-error:not([hidden])");
  assert.equal(await method.textContent(".er-error"), 'Ignored in the link: method: no option "constructor"');
  assert.equal(await method.inputValue("select[data-key=method]"), CHOICES.method.def);
  await method.close();
  assert.deepEqual(ctx.browser.errors, []);
});
