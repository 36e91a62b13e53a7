// Compare mode in headless Chromium: the runs start together, one worker each, and their curves
// overlay on one chart per metric (the data each panel drew and the pixels of each run's colour);
// their agents join the agent menu, Race and the page's Table V; the link reproduces the
// comparison; a compared run trains the pinned reference run's bits, as a run alone does; a
// worker that fails ends its own run only; a comparison past the memory budget is refused
// before any worker starts, with the number of runs that fit.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { test } from "node:test";
import { AxeBuilder } from "@axe-core/playwright";
import { COMPARE_STYLES } from "../../www/charts.js";
import { SCREENSHOTS, countColours, forgetSavedRuns, inFacadePage, loadFacade, screenshot, useServerAndBrowser } from "./harness.mjs";

const ctx = useServerAndBrowser();
const wasm = await loadFacade();
const TRAIN_TIMEOUT = 240_000;
const rgb = (hex) => [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16));

/** axe-core's serious or critical violations on `page`, as readable lines. */
async function seriousViolations(page) {
  const { violations } = await new AxeBuilder({ page }).analyze();
  return violations.filter((v) => ["serious", "critical"].includes(v.impact))
    .map((v) => `${v.impact} ${v.id}: ${v.help} (${v.nodes.slice(0, 3).map((n) => n.target.join(" ")).join(", ")})`);
}

/**
 * Opens the playground at `hash` with test hooks: `cores` replaces navigator.hardwareConcurrency;
 * every Worker started is counted (`window.workersStarted`); a compared run's TRAIN command
 * (`resume: false`) is recorded, its config replaced by `configs[method]` when given, and made
 * invalid (0 episodes) for the run of training seed `failSeed`.
 */
async function open(hash, { cores, configs, failSeed, viewport = { width: 1366, height: 768 } } = {}) {
  await forgetSavedRuns(ctx);
  const page = await ctx.browser.newPage();
  await page.setViewportSize(viewport);
  await page.addInitScript(({ cores, configs, failSeed }) => {
    if (cores) Object.defineProperty(Navigator.prototype, "hardwareConcurrency", { get: () => cores, configurable: true });
    window.workersStarted = 0;
    window.compareTrains = [];
    const Original = window.Worker;
    const post = Original.prototype.postMessage;
    window.Worker = class extends Original {
      constructor(...args) {
        super(...args);
        window.workersStarted++;
      }
    };
    Original.prototype.postMessage = function (msg, ...rest) {
      if (msg?.type === "train" && msg.resume === false) {
        window.compareTrains.push(msg.config);
        if (configs) msg = { ...msg, config: configs[msg.config.method] };
        if (msg.config.seed === failSeed) msg = { ...msg, config: { ...msg.config, episodes: 0 } };
      }
      return post.call(this, msg, ...rest);
    };
  }, { cores, configs, failSeed });
  await page.goto(`${ctx.server.url}${hash}`);
  await page.waitForSelector(".er-root[data-ready=track]", { timeout: 20_000 });
  return page;
}

/** Each compared run's line: { run, tag, status, episodes, fingerprint, text }. */
const runs = (page) => page.$$eval(".er-compare-run", (lines) => lines.map((l) => ({ ...l.dataset, text: l.textContent })));
const episodesOf = async (page, id) => Number((await runs(page)).find((r) => r.run === String(id))?.episodes);
const waitFor = (page, fn, arg, timeout = TRAIN_TIMEOUT) => page.waitForFunction(fn, arg, { timeout });
/** Waits until run `id` has trained more than `n` episodes. */
const grows = (page, id, n) => waitFor(page, ({ id, n }) =>
  Number(document.querySelector(`.er-compare-run[data-run="${id}"]`)?.dataset.episodes) > n, { id, n });

test("the runs start together, their curves overlay, their agents join the menu, Race and Table V, and the link reproduces them", async () => {
  const page = await open("#method=sensor&episodes=12&grassEnds=1&compare=sensor:1,sensor:2", { cores: 2 });
  assert.equal(await page.$eval(".er-compare details", (d) => d.open), true, "a link with runs opens the section");
  assert.deepEqual(await page.$$eval("[data-compare=seed]", (fields) => fields.map((f) => f.value)), ["1", "2"]);
  assert.equal(await page.evaluate(() => window.workersStarted), 1);
  await page.waitForSelector(".er-root[data-running=watch]"); // the autoplayed pretrained agent
  await page.click("[data-action=compare-start]");
  // Two workers on one press, and the page says they share the one core it does not keep; its
  // watch stops so that they train faster, and it says so.
  await page.waitForSelector(".er-compare-run[data-run='2']");
  assert.equal(await page.evaluate(() => window.workersStarted), 3);
  await page.waitForSelector(".er-root[data-running=idle]");
  assert.match(await page.textContent("[data-out=compare-cores]"),
    /^2 runs share 1 core \(one is kept for the page\): .* Watching stopped so that they train faster; Watch starts it again\.$/);
  // Both train at once: each has episodes while neither has finished.
  await waitFor(page, () => [...document.querySelectorAll(".er-compare-run")].every((l) => Number(l.dataset.episodes) >= 1));
  assert.ok((await runs(page)).every((r) => r.status === "training"), JSON.stringify(await runs(page)));
  await screenshot(page, "compare-training");
  assert.deepEqual(await seriousViolations(page), [], "axe, while the compared runs train");
  await waitFor(page, () => document.querySelectorAll(".er-compare-run[data-status=finished]").length === 2);
  const lines = await runs(page);
  assert.deepEqual(lines.map((r) => [r.tag, r.episodes]), [["1", "12"], ["2", "12"]]);
  assert.match(lines[0].text, /Sensor DDPG · seed 1 · finished · 12 of 12 episodes/);

  // One panel per metric, each with both runs' curves, as many points as episodes.
  await page.waitForFunction(() => JSON.parse(document.querySelector(".er-compare-curves").dataset.drawn ?? "[]")
    .every((p) => p.series.every((s) => s.points === 12)));
  const drawn = JSON.parse(await page.$eval(".er-compare-curves", (c) => c.dataset.drawn));
  assert.deepEqual(drawn.map((p) => p.key), ["gym_score", "laps", "tiles", "length", "mean_speed", "stage_reward"]);
  for (const p of drawn) assert.deepEqual(p.series.map((s) => [s.tag, s.points]), [["1", 12], ["2", 12]], p.key);
  const score = drawn[0].series.map((s) => s.last);
  assert.ok(score.every(Number.isFinite) && score[0] !== score[1], `two seeds, two curves: ${score}`);
  // Each run's colour is on the canvas, and the legend tells them apart by dash pattern too.
  const { counts } = await countColours(page, ".er-compare-curves", { one: rgb(COMPARE_STYLES[0].colour), two: rgb(COMPARE_STYLES[1].colour) }, 12);
  assert.ok(counts.one > 40 && counts.two > 40, JSON.stringify(counts));
  const dashes = await page.$$eval(".er-compare-run line", (ls) => ls.map((l) => l.getAttribute("stroke-dasharray")));
  assert.equal(new Set(dashes).size, 2, `dash patterns: ${dashes}`);

  // The agents: in the menu and the race list, raced, and evaluated into the page's Table V.
  const options = await page.$$eval("select[data-key=agent] option", (os) => os.map((o) => [o.value, o.textContent]));
  // Each joins when it finishes, in the runs' order whichever finished first.
  assert.deepEqual(options.filter(([v]) => v.startsWith("compared-")), [
    ["compared-1", "compared 1: Sensor DDPG · seed 1, 12 episodes (compared here)"],
    ["compared-2", "compared 2: Sensor DDPG · seed 2, 12 episodes (compared here)"]]);
  for (const box of await page.$$("[data-race] input[type=checkbox]:checked")) await box.uncheck();
  await page.check("[data-race] input[value=compared-1]");
  await page.check("[data-race] input[value=compared-2]");
  await page.click("[data-action=race]");
  // Both cars on the track, under their menu names (in the menu's order).
  await page.waitForFunction(() => document.querySelector("[data-out=car-legend]").dataset.names.split("|").sort().join("|") ===
    "compared 1: Sensor DDPG · seed 1, 12 episodes|compared 2: Sensor DDPG · seed 2, 12 episodes", null, { timeout: 20_000 });
  await page.click("[data-action=stop]");
  await page.selectOption("select[data-key=agent]", "compared-2");
  await page.click("[data-action=evaluate]");
  await page.waitForSelector("[data-out=table5] tr[data-row=eval]", { timeout: 120_000 });
  const row = await page.$eval("[data-out=table5] tr[data-row=eval]", (tr) => [...tr.cells].map((td) => td.textContent));
  assert.equal(row[1], "compared 2: Sensor DDPG · seed 2, 12 episodes");
  assert.equal(row[2], "Sensor DDPG");

  // The link holds the comparison; opened elsewhere it lists the same runs.
  const hash = new URL(page.url()).hash;
  assert.match(hash, /compare=sensor%3A1%2Csensor%3A2/);
  const again = await open(hash);
  assert.deepEqual(await again.$$eval(".er-compare-row", (rows) => rows.map((r) =>
    [r.querySelector("select").value, r.querySelector("input").value])), [["sensor", "1"], ["sensor", "2"]]);
  await again.close();
  await page.$eval(".er-compare", (s) => s.scrollIntoView());
  await screenshot(page, "compare-finished");
  await page.setViewportSize({ width: 390, height: 844 });
  await page.waitForTimeout(300);
  assert.deepEqual(await seriousViolations(page), [], "axe at phone width");
  await page.locator(".er-compare").screenshot({ path: `${SCREENSHOTS}/compare-phone.png` });
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("a compared run trains the pinned reference run's bits, as the same run alone does", async () => {
  const names = ["sensor", "laps"];
  const configs = Object.fromEntries(names.map((n) => [n, JSON.parse(wasm.referenceConfig(n))]));
  const source = readFileSync(new URL("../../src/train/fingerprint.rs", import.meta.url), "utf8");
  const pinned = Object.fromEntries([...source.matchAll(/\("([a-z0-9-]+)", 0x([0-9a-f_]{19})\)/g)]
    .map(([, name, hex]) => [name, hex.replaceAll("_", "")]));
  // Alone: one trainer of the same configuration in this browser.
  const alone = await inFacadePage(ctx.browser, ctx.server, (w, names) => names.map((name) => {
    const t = new w.WasmTrainer(w.referenceConfig(name));
    while (!t.finished) t.run(1000);
    const fingerprint = t.fingerprint();
    t.free();
    return fingerprint;
  }), names);
  assert.deepEqual(alone, names.map((n) => pinned[n]));

  const page = await open("#compare=sensor:0,laps:0", { cores: 2, configs });
  await page.click("[data-action=compare-start]");
  await waitFor(page, () => document.querySelectorAll(".er-compare-run[data-status=finished]").length === 2);
  const lines = await runs(page);
  assert.deepEqual(await page.evaluate(() => window.compareTrains.map((c) => c.method).sort()), ["laps", "sensor"]);
  assert.deepEqual(lines.map((r) => [r.episodes, r.fingerprint]),
    names.map((n) => [String(configs[n].episodes), pinned[n]]));
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("a worker that fails ends its own run with its message; stopping or removing one run leaves the others training", async () => {
  const page = await open("#method=sensor&episodes=60&compare=sensor:1,sensor:2,sensor:3", { cores: 8, failSeed: 2 });
  await page.waitForSelector(".er-root[data-running=watch]");
  await page.click("[data-action=compare-start]");
  await page.waitForSelector(".er-compare-run[data-run='2'][data-status=failed]", { timeout: 30_000 });
  assert.match((await runs(page))[1].text, /failed: .*episodes must be a whole number from 1/);
  assert.equal(await page.textContent("[data-out=compare-cores]"), "", "two runs on seven free cores share none");
  assert.equal(await page.$eval(".er-root", (r) => r.dataset.running), "watch", "runs that share no core leave the watch on");
  // The other two train on.
  const [one, three] = [await episodesOf(page, 1), await episodesOf(page, 3)];
  await grows(page, 1, one);
  await grows(page, 3, three);

  // Stop run 1: it pauses and its agent joins the menu; run 3 goes on.
  await page.click(".er-compare-run[data-run='1'] [data-action=compare-stop]");
  await page.waitForSelector(".er-compare-run[data-run='1'][data-status=paused]");
  await page.waitForSelector("select[data-key=agent] option[value=compared-1]", { state: "attached" });
  const stopped = await episodesOf(page, 1);
  await grows(page, 3, await episodesOf(page, 3));
  await grows(page, 3, await episodesOf(page, 3));
  assert.equal(await episodesOf(page, 1), stopped, "a stopped run trains no further");
  assert.equal((await runs(page))[2].status, "training");

  // Remove run 3: it leaves the list and the charts; run 1 goes on when continued.
  await page.click(".er-compare-run[data-run='3'] [data-action=compare-remove]");
  assert.deepEqual((await runs(page)).map((r) => [r.run, r.status]), [["1", "paused"], ["2", "failed"]]);
  await page.waitForFunction(() => JSON.parse(document.querySelector(".er-compare-curves").dataset.drawn)[0].series
    .map((s) => s.tag).join() === "1");
  await page.click(".er-compare-run[data-run='1'] [data-action=compare-resume]");
  await grows(page, 1, stopped);
  await page.click(".er-compare-run[data-run='1'] [data-action=compare-remove]");
  // Runs started next take new numbers: their agents' names cannot repeat an earlier run's.
  await page.click(".er-compare-run[data-run='2'] [data-action=compare-remove]");
  await page.click("[data-action=compare-start]");
  await page.waitForSelector(".er-compare-run[data-run='6']");
  assert.deepEqual(await page.$$eval(".er-compare-run", (ls) => ls.map((l) => [l.dataset.run, l.dataset.tag])),
    [["4", "4"], ["5", "5"], ["6", "6"]]);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("more runs than the memory budget holds together, or than this machine's cores, are refused before any worker starts", async () => {
  const page = await open("#compare=laps:0,laps:1,laps:2,laps:3", { cores: 8 });
  await page.click("[data-action=compare-start]");
  await page.waitForSelector("[data-out=compare-refusal]:not([hidden])");
  assert.match(await page.textContent("[data-out=compare-refusal]"),
    /^Not started: these 4 runs need about 1\.\d\d GiB together, more than the 1\.00 GiB this tab may use for all of them: 3 of them fit\.$/);
  // The facade's own answer for the page's four configurations says the same.
  const configs = await page.evaluate(() => window.compareTrains);
  assert.deepEqual(configs, []);
  const fit = JSON.parse(wasm.compareBudget(JSON.stringify(Array(4).fill(JSON.parse(wasm.presetConfig("laps"))))));
  assert.deepEqual([fit.runs, fit.fits], [4, 3]);
  assert.equal(await page.evaluate(() => window.workersStarted), 1, "no worker but the page's own");
  assert.equal(await page.$$eval(".er-compare-run", (l) => l.length), 0);
  await screenshot(page, "compare-refused");
  await page.close();

  const small = await open("#compare=laps:0,laps:1,laps:2", { cores: 2 });
  assert.equal(await small.getAttribute("[data-action=compare-add]", "aria-disabled"), "true");
  await small.click("[data-action=compare-start]");
  assert.match(await small.textContent("[data-out=compare-refusal]"), /^This machine trains at most 2 compared runs at once \(2 cores, one kept for the page\)\.$/);
  assert.equal(await small.evaluate(() => window.workersStarted), 1);
  assert.deepEqual(ctx.browser.errors, []);
  await small.close();
});

test("the facade's compareBudget and referenceConfig answer bad input with a one-line Error, never a trap", () => {
  const refusal = (fn) => {
    try {
      fn();
      return "ok";
    } catch (err) {
      assert.ok(err instanceof Error && !(err instanceof WebAssembly.RuntimeError), String(err));
      assert.ok(!err.message.includes("\n"), err.message);
      return err.message;
    }
  };
  assert.match(refusal(() => wasm.compareBudget(7)), /the compared runs must be a string/);
  assert.match(refusal(() => wasm.compareBudget("{}")), /must be a JSON array of configurations/);
  assert.match(refusal(() => wasm.compareBudget(JSON.stringify(Array(5).fill({ method: "sensor" })))), /2 to 4 runs, got 5/);
  assert.match(refusal(() => wasm.compareBudget(JSON.stringify([{ method: "sensor" }, { method: "laps", episodes: 0 }]))), /^run 2: .*episodes/);
  assert.match(JSON.parse(wasm.compareBudget(JSON.stringify([{ method: "sensor" }]))).message, /2 to 4 runs, got 1/);
  assert.match(refusal(() => wasm.referenceConfig("nope")), /no reference run "nope"/);
  assert.match(refusal(() => wasm.referenceConfig(null)), /reference run's name must be a string/);
});
