// What a class meets in the first minutes: one screen that shows the track, the play control, the
// status and the learning; one grass rule behind every number (agent labels, Watch, Race,
// Evaluate); the method and the agent kept together; and a view that tells the truth after Stop,
// Reset and a full race list.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { test } from "node:test";
import { ROOT, openPlayground, screenshot, useServerAndBrowser } from "./harness.mjs";

const ctx = useServerAndBrowser();
const open = (hash, viewport) => openPlayground(ctx, hash, viewport);
const box = (page, selector) => page.$eval(selector, (el) => {
  const r = el.getBoundingClientRect();
  return { top: r.top, bottom: r.bottom, left: r.left, right: r.right, height: r.height };
});
const manifest = JSON.parse(readFileSync(join(ROOT, "www", "agents", "index.json"), "utf8"));
/** The manifest's metrics of agent `key` under the grass rule `grassEnds`. */
const metricsOf = (key, grassEnds) => manifest.agents.find((a) => (a.key ?? a.method) === key)
  .evaluations.find((e) => e.grass_terminates === grassEnds).metrics;
const optionText = (page, value) => page.$eval(`select[data-key=agent] option[value="${value}"]`, (o) => o.textContent);

for (const viewport of [{ width: 1366, height: 768 }, { width: 1920, height: 1080 }]) {
  test(`after Train at ${viewport.width} × ${viewport.height} the track, play control, status and curves share the screen`, async () => {
    const page = await open("#method=sensor&seed=3", viewport);
    await page.click("[data-action=play]");
    await page.waitForFunction(() => Number(document.querySelector("[data-out=episodes]").dataset.episodes) >= 3,
      null, { timeout: 15_000 });
    await page.evaluate(() => window.scrollTo(0, 0));
    for (const selector of [".er-track", "[data-action=play]", "[data-out=episodes]", ".er-curves"]) {
      const b = await box(page, selector);
      assert.ok(b.top >= 0 && b.bottom <= viewport.height && b.left >= 0 && b.right <= viewport.width,
        `${selector} at ${JSON.stringify(b)}`);
    }
    const track = await box(page, ".er-track");
    const share = track.height / viewport.height;
    assert.ok(share >= 0.4 && share <= 0.6, `the track takes ${(100 * share).toFixed(0)} % of the height`);
    await screenshot(page, `one-screen-${viewport.width}x${viewport.height}`);
    assert.deepEqual(ctx.browser.errors, []);
    await page.close();
  });
}

test("on a phone the track comes first, then the actions, the status, the curves and the settings", async () => {
  const page = await open("#method=sensor&seed=3", { width: 390, height: 844 });
  const tops = [];
  for (const selector of [".er-track", "[data-action=play]", "[data-out=episodes]", ".er-curves", ".er-panel"]) {
    tops.push([selector, (await box(page, selector)).top]);
  }
  for (let i = 1; i < tops.length; i++) assert.ok(tops[i][1] > tops[i - 1][1], JSON.stringify(tops));
  await screenshot(page, "phone-390x844");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("one grass rule: the agent's label and Evaluate give the same numbers under each rule, and say which", async () => {
  const page = await open("#seed=0&sim=realtime");
  assert.equal(await page.isChecked("#er-grass"), false, "gym's rule by default");
  assert.equal(await page.isVisible(".er-eval progress"), false, "no progress bar before an evaluation");
  for (const grassEnds of [false, true]) {
    if (grassEnds) await page.check("#er-grass");
    const m = metricsOf("laps", grassEnds);
    const label = await optionText(page, "pretrained-laps");
    assert.ok(label.includes(`${Math.round(m.avg_length)} ticks, gym score ${Math.round(m.avg_gym_score)}, ` +
      `${Math.round(100 * m.laps_completed)} % laps`), label);
    await page.click("[data-action=evaluate]");
    await page.waitForSelector(`[data-out=report][data-grass-ends="${grassEnds}"]`, { timeout: 60_000 });
    const report = await page.$eval("[data-out=report]", (el) => ({ ...el.dataset, text: el.textContent }));
    assert.equal(Number(report.gymScore), m.avg_gym_score);
    assert.equal(Number(report.laps), m.laps_completed);
    assert.ok(report.text.includes("tracks 0–99"), report.text);
    assert.ok(report.text.includes(grassEnds ? "grass ends a run" : "grass does not end a run"), report.text);
    assert.equal(await page.isVisible(".er-eval progress"), false, "no progress bar once it is done");
  }
  assert.match(page.url(), /grassEnds=1/);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("a race's caption names its track and rule; the race list stops at the cars a race takes", async () => {
  const page = await open("#seed=2&sim=4x");
  const limit = await page.$$eval(".race-list input", (boxes) => boxes.length);
  assert.ok(limit > 4, "more agents than a race takes");
  // Three pretrained agents are ticked; one more fills the race, and then the rest are disabled.
  const unticked = await page.$$eval(".race-list input:not(:checked)", (boxes) => boxes.map((b) => b.value));
  await page.check(`.race-list input[value="${unticked[0]}"]`);
  assert.equal(await page.$$eval(".race-list input:checked", (b) => b.length), 4);
  assert.equal(await page.$$eval(".race-list input:not(:checked):disabled", (b) => b.length), limit - 4);
  await page.uncheck(`.race-list input[value="${unticked[0]}"]`);
  assert.equal(await page.$$eval(".race-list input:disabled", (b) => b.length), 0);
  await page.click("[data-action=race]");
  await page.waitForSelector(".er-ranking caption", { timeout: 60_000 });
  assert.match(await page.textContent(".er-ranking caption"), /on track 2, grass does not end a run \(gym's rule\)$/);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("choosing a method watches its own agent; links carry agent= and unknown keys are reported", async () => {
  const page = await open("#method=bootstrap&seed=1");
  assert.equal(await page.inputValue("select[data-key=agent]"), "pretrained-bootstrap");
  await page.waitForSelector(".er-badge:has-text('Bootstrapped')", { timeout: 10_000 });
  // The ensemble's options mean nothing for one actor.
  assert.equal(await page.isVisible("input[data-key=members]"), false);
  await page.selectOption("select[data-key=method]", "ensemble");
  assert.equal(await page.inputValue("select[data-key=agent]"), "pretrained-ensemble");
  await page.waitForSelector(".er-badge:has-text('Ensemble')", { timeout: 10_000 });
  await page.click(".er-panel summary:has-text('Method options')");
  assert.equal(await page.isVisible("input[data-key=members]"), true);
  await page.selectOption("select[data-key=agent]", "pretrained-gym-best");
  await page.waitForFunction(() => location.hash.includes("agent=gym-best"));
  await page.close();

  const linked = await open("#method=ensemble&agent=gym-best&bogus=1&seed=1");
  assert.equal(await linked.inputValue("select[data-key=agent]"), "pretrained-gym-best");
  await linked.waitForSelector(".er-error:not([hidden])");
  assert.equal(await linked.textContent(".er-error"), 'Ignored in the link: unknown key "bogus"');
  await linked.close();

  const unknown = await open("#agent=nobody&seed=1");
  await unknown.waitForSelector(".er-error:not([hidden])");
  assert.equal(await unknown.textContent(".er-error"), 'Ignored in the link: agent: no pretrained agent "nobody"');
  assert.equal(await unknown.inputValue("select[data-key=agent]"), "pretrained-laps");
  assert.deepEqual(ctx.browser.errors, []);
  await unknown.close();
});

test("the view tells the truth after Stop, Reset and Drive", async () => {
  const page = await open("#method=sensor&seed=4", { width: 390, height: 844 });
  const green = () => page.$eval("[data-action=watch]", (b) => getComputedStyle(b).backgroundColor);
  await page.waitForSelector(".er-badge[data-kind=pretrained]");
  assert.equal(await green(), "rgb(46, 125, 50)", "Watch is green while watching");
  // Drive brings the track into view (the page was scrolled to the settings).
  await page.evaluate(() => window.scrollTo(0, document.body.scrollHeight));
  await page.click("[data-action=drive]");
  await page.waitForFunction(() => {
    const r = document.querySelector(".er-track").getBoundingClientRect();
    return r.top >= 0 && r.bottom <= innerHeight;
  }, null, { timeout: 5_000 });
  assert.notEqual(await green(), "rgb(46, 125, 50)", "Watch is not green while driving");
  await page.waitForSelector("[data-out=telemetry]:has-text('arrows or WASD')");
  await page.click("[data-action=stop]");
  await page.waitForFunction(() => document.querySelector(".er-badge").textContent === "you · stopped");
  assert.doesNotMatch(await page.textContent("[data-out=telemetry]"), /arrows or WASD/);
  // Train, then Reset: the track on screen is the seed field's again, not the last training track.
  await page.click("[data-action=play]");
  await page.waitForFunction(() => document.querySelector(".er-track").dataset.seed === "", null, { timeout: 10_000 });
  await page.click("[data-action=reset]");
  await page.waitForFunction(() => document.querySelector(".er-track").dataset.seed === "4", null, { timeout: 5_000 });
  // On a phone the overview still draws the car at least 16 CSS pixels long.
  const carPx = await page.evaluate(async () => {
    const { overviewZoom } = await import("/render.js");
    const canvas = document.querySelector(".er-track");
    const view = { scale: 1200 / 600 };
    return overviewZoom(canvas, view) * 4.4 * view.scale * (canvas.clientWidth / canvas.width);
  });
  assert.ok(carPx >= 16 - 1e-9, `the car is ${carPx.toFixed(1)} CSS px long`);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});
