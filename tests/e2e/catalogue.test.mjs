// Rust owns every value the page offers: the facade's `catalogue()` lists them. The unions of
// www/playground.d.ts, the page's choices (state.js, once it has read the catalogue) and the hash
// keys the package's README documents must name exactly those values, so a variant added in Rust
// and forgotten here, or one spelled here that Rust lacks, fails this file.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { test } from "node:test";
import { ROOT, loadFacade } from "./harness.mjs";
import { CHOICES, FIELDS, METHODS, applyCatalogue, applySchema } from "../../www/state.js";

const wasm = await loadFacade();
const catalogue = JSON.parse(wasm.catalogue());
const dts = readFileSync(join(ROOT, "www", "playground.d.ts"), "utf8");

/** The d.ts alias of each catalogue list. */
const ALIASES = {
  methods: "Method", backbones: "Backbone", ensembleWeights: "EnsembleWeights", featureSets: "FeatureSet",
  stageRewards: "StageReward",
};
/** The page's choice that offers each catalogue list. */
const CHOICE_OF = { methods: "method", backbones: "backbone", ensembleWeights: "weights", featureSets: "features" };

const names = (list) => list.map((c) => c.name);
/** The catalogue's lists of named values (every array of `{ name }` objects). */
const lists = Object.entries(catalogue).filter(([, v]) => Array.isArray(v) && v.every((e) => typeof e?.name === "string"));

/** The string-literal members of every union in the d.ts: [{ alias or null, members }]. */
function unions(text) {
  const found = [];
  for (const m of text.matchAll(/(?:export type (\w+) = )?((?:"[^"]*"\s*\|\s*)+"[^"]*")/g)) {
    found.push({ alias: m[1] ?? null, members: [...m[2].matchAll(/"([^"]*)"/g)].map((x) => x[1]) });
  }
  return found;
}

/** The field names of `interface name { … }` (or of a nested object field) in the d.ts, at `indent` spaces. */
function fieldsOf(block, indent) {
  return [...block.matchAll(new RegExp(`^ {${indent}}(\\w+)\\??:`, "gm"))].map((m) => m[1]);
}

/** Where `a` and `b` differ, as a message. */
function difference(a, b) {
  const missing = b.filter((x) => !a.includes(x));
  const extra = a.filter((x) => !b.includes(x));
  return `misses ${JSON.stringify(missing)}, names ${JSON.stringify(extra)} that Rust lacks`;
}

test("every catalogue list has its union in playground.d.ts, naming exactly Rust's values in Rust's order", () => {
  assert.deepEqual(lists.map(([k]) => k).sort(), Object.keys(ALIASES).sort(),
    "a catalogue list without a d.ts union (add it to ALIASES and to playground.d.ts)");
  const byAlias = new Map(unions(dts).filter((u) => u.alias).map((u) => [u.alias, u.members]));
  for (const [key, list] of lists) {
    const alias = ALIASES[key];
    const members = byAlias.get(alias);
    assert.ok(members, `playground.d.ts has no union ${alias}`);
    assert.deepEqual(members, names(list), `${alias} ${difference(members, names(list))}`);
  }
});

test("no other union of playground.d.ts spells a catalogue list's values again", () => {
  for (const u of unions(dts).filter((u) => !u.alias || !Object.values(ALIASES).includes(u.alias))) {
    for (const [key, list] of lists) {
      const respelled = u.members.every((m) => names(list).includes(m));
      assert.ok(!respelled, `${JSON.stringify(u.members)} re-spells ${key}: use ${ALIASES[key]}`);
    }
  }
  // The playground's state and the configuration name the aliases.
  for (const field of ["method: Method", "backbone: Backbone", "weights: EnsembleWeights", "features: FeatureSet",
    "ensemble_weights: EnsembleWeights", "stage1_reward: StageReward"]) {
    assert.ok(dts.includes(field), `playground.d.ts lacks ${field}`);
  }
});

test("the d.ts's Catalogue interface has exactly the catalogue's fields and constants", () => {
  const block = /export interface Catalogue \{\n([\s\S]*?)\n\}/.exec(dts)?.[1];
  assert.ok(block, "playground.d.ts has no interface Catalogue");
  assert.deepEqual(fieldsOf(block, 2).sort(), Object.keys(catalogue).sort());
  const constants = /^ {2}constants: \{\n([\s\S]*?)\n {2}\};/m.exec(block)?.[1];
  assert.deepEqual(fieldsOf(constants, 4).sort(), Object.keys(catalogue.constants).sort());
  const method = catalogue.methods[0];
  assert.deepEqual(Object.keys(method).sort(), ["help", "label", "name", "unusedSettings"]);
});

test("the page offers the catalogue's values, labelled as Rust labels them, and fails on a catalogue without a list", () => {
  applySchema(JSON.parse(wasm.configSchema()));
  applyCatalogue(catalogue);
  for (const [key, choice] of Object.entries(CHOICE_OF)) {
    const list = catalogue[key];
    assert.deepEqual(CHOICES[choice].options, names(list), choice);
    for (const c of list) assert.equal(CHOICES[choice].labels[c.name], c.label, `${choice} ${c.name}`);
  }
  assert.deepEqual(Object.keys(METHODS), names(catalogue.methods));
  assert.equal(METHODS.laps.label, "Laps (our recipe)");
  assert.ok(CHOICES.method.options.includes(CHOICES.method.def));
  assert.equal(FIELDS.seed.max, 2 ** 53 - 1);
  assert.match(CHOICES.sim.help, new RegExp(`^Real time \\(${catalogue.constants.ticksPerS} ticks/s\\)`));
  const { featureSets, ...withoutSets } = catalogue;
  assert.ok(featureSets.length > 0);
  assert.throws(() => applyCatalogue(withoutSets), /the catalogue has no list featureSets/);
  applyCatalogue(catalogue);
});

test("the page's own choices and the README's hash keys match the d.ts and the page", () => {
  const byField = (field) => unions(dts.split("\n").find((l) => l.trim().startsWith(`${field}:`)) ?? "")[0]?.members;
  for (const key of ["sim", "camera"]) assert.deepEqual(byField(key), CHOICES[key].options, key);
  const readme = readFileSync(join(ROOT, "pkg-config", "README.md"), "utf8").replace(/\s+/g, " ");
  for (const [key, spec] of Object.entries(CHOICES)) {
    const listed = new RegExp(`\`${key}\` \\(([^)]*)\\)`).exec(readme)?.[1];
    assert.ok(listed, `pkg-config/README.md does not list the values of ${key}`);
    const values = [...listed.matchAll(/`([^`]+)`/g)].map((m) => m[1]);
    assert.deepEqual(values, spec.options, `README's ${key} ${difference(values, spec.options)}`);
  }
  for (const key of Object.keys(FIELDS)) assert.ok(readme.includes(`\`${key}\``), `pkg-config/README.md lacks the hash key ${key}`);
});

test("the catalogue's live fields and reward keys are schema keys, and its constants are what the facade uses", () => {
  const schema = JSON.parse(wasm.configSchema());
  const live = schema.filter((f) => f.live).map((f) => f.key);
  assert.deepEqual(catalogue.liveFields, live);
  for (const r of catalogue.stageRewards) {
    assert.ok(r.keys.length > 0, r.name);
    for (const key of r.keys) assert.ok(live.includes(key), `${r.name}: ${key} is not live`);
  }
  const { floatsPerQuad, sceneLen } = catalogue.constants;
  const geometry = wasm.trackGeometry(3);
  assert.equal(geometry.tiles.length, geometry.tileCount * floatsPerQuad);
  assert.equal(geometry.kerbs.length, geometry.kerbRed.length * floatsPerQuad);
  geometry.free();
  const trainer = new wasm.WasmTrainer(JSON.stringify({ method: "cnn", episodes: 1, pixels: { replay_capacity: 100 } }));
  trainer.run(1);
  const ptr = trainer.scenePtr();
  // initSync returns the instance that loadFacade started; its memory holds the picture.
  const { memory } = wasm.initSync();
  const scene = new Uint8Array(memory.buffer, ptr, sceneLen);
  // The picture fills sceneLen bytes: its last row is road, grass or car, never left black.
  assert.ok(scene.subarray(sceneLen - 96 * 3).some((b) => b !== 0), "the scene's last row is drawn");
  trainer.free();
});
