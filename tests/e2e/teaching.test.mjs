// The playground as a teacher uses it: the track, the primary actions and the speed cap fit a
// 1366 × 768 screen; phone-sized tap targets; races in which a car that leaves the road ends only
// its own run, ranked by laps and tiles; touch controls that drive; Restore defaults; the seed
// field following Watch; "train N more episodes"; the time left; earlier runs kept as ghost
// curves; plain words for the jargon.
import assert from "node:assert/strict";
import { test } from "node:test";
import { logMarks, summarise } from "../../www/charts.js";
import { openPlayground, screenshot, useServerAndBrowser } from "./harness.mjs";

const ctx = useServerAndBrowser();

const open = (hash, viewport) => openPlayground(ctx, hash, viewport);

const box = (page, selector) => page.$eval(selector, (el) => {
  const r = el.getBoundingClientRect();
  return { top: r.top, bottom: r.bottom, left: r.left, right: r.right, height: r.height };
});

test("at 1366 × 768 the track, the primary actions and the speed cap are on screen together", async () => {
  const page = await open("#seed=0", { width: 1366, height: 768 });
  for (const selector of [".er-track", "[data-action=play]", "[data-action=watch]",
    "[data-action=race]", "[data-action=drive]", "[data-action=evaluate]", "[data-switch=speedCap]",
    "select[data-key=agent]"]) {
    const b = await box(page, selector);
    assert.ok(b.top >= 0 && b.bottom <= 768 && b.left >= 0 && b.right <= 1366, `${selector} at ${JSON.stringify(b)}`);
  }
  // The panel scrolls with the page, never inside itself (it cut a formula in half).
  const panel = await page.$eval(".er-panel", (el) => ({ scroll: el.scrollHeight, client: el.clientHeight,
    overflow: getComputedStyle(el).overflowY }));
  assert.ok(panel.overflow === "visible" && panel.scroll <= panel.client + 1, JSON.stringify(panel));
  // The charts are at most one screen further down.
  const charts = await box(page, ".er-curves");
  assert.ok(charts.top < 2 * 768, `charts start at ${charts.top}`);
  await screenshot(page, "laptop-1366x768");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("at phone width buttons, selects and checkbox rows are at least 44 px tall", async () => {
  const page = await open("#seed=0", { width: 390, height: 844 });
  const small = await page.$$eval(".er-root button, .er-root select, .er-root .field.inline, .er-root input[type=number]",
    (els) => els.filter((el) => el.offsetParent !== null)
      .map((el) => ({ what: el.dataset.action ?? el.dataset.key ?? el.className, h: el.getBoundingClientRect().height }))
      .filter((e) => e.h < 44));
  assert.deepEqual(small, []);
  // The primary actions come right after the track, before the settings.
  const train = await box(page, "[data-action=play]");
  const method = await box(page, "select[data-key=method]");
  assert.ok(train.bottom < method.top, "Train above the method menu");
  await screenshot(page, "phone-390x844");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("in a race a car that leaves the road ends its own run; the others race on and are ranked", async () => {
  // The paper's rule: a car on the grass ends its run.
  const page = await open("#seed=0&grassEnds=1");
  // Only the laps agent and you: untick the rest.
  for (const cb of await page.$$("[data-race] input:checked")) await cb.uncheck();
  await page.check("#er-race-pretrained-laps");
  await page.check("#er-race-you");
  await page.click("[data-action=race]");
  await page.waitForSelector(".er-cars .er-car:nth-child(2)");
  assert.match(await page.textContent(".er-cars"), /pretrained Laps recipe.*you/);
  // You steer hard left at full gas, away from the agent: off the road within a couple of seconds.
  await page.focus(".er-track");
  await page.keyboard.down("ArrowUp");
  await page.keyboard.down("ArrowLeft");
  await page.waitForTimeout(3_000);
  await page.keyboard.up("ArrowLeft");
  await page.keyboard.up("ArrowUp");
  // The race goes on: the laps agent still drives 3 s after you left the road.
  const steps = async () => Number((await page.$eval("[data-out=telemetry]", (el) => el.dataset.steps)) ?? 0);
  const before = await steps();
  await page.waitForTimeout(3_000);
  assert.ok(await steps() > before + 100, "ticks went on after a car left the road");
  await page.waitForSelector(".er-ranking", { timeout: 40_000 });
  const rows = await page.$$eval(".er-ranking tr[data-place]", (trs) => trs.map((tr) => ({
    place: Number(tr.dataset.place), ending: tr.dataset.ending, ticks: Number(tr.dataset.ticks), text: tr.textContent })));
  assert.equal(rows.length, 2);
  const you = rows.find((r) => /you/.test(r.text));
  const agent = rows.find((r) => /Laps/.test(r.text));
  assert.equal(you.ending, "Grass");
  assert.equal(you.place, 2, "fewer tiles than the agent: second");
  assert.equal(agent.place, 1);
  assert.ok(agent.ticks > you.ticks + 100, `the agent drove on: ${agent.ticks} vs ${you.ticks} ticks`);
  await screenshot(page, "race-ranking");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("the on-screen pad drives the car: hold Gas and it speeds up, release and it stops accelerating", async () => {
  const page = await open("#seed=0", { width: 390, height: 844 });
  assert.equal(await page.isVisible("[data-drive=gas]"), false, "no pad until you drive");
  await page.click("[data-action=drive]");
  await page.waitForSelector("[data-drive=gas]", { state: "visible" });
  const gas = await box(page, "[data-drive=gas]");
  assert.ok(gas.height >= 44);
  const speed = async () => Number(await page.$eval("[data-out=telemetry]", (el) => el.dataset.speed ?? "0"));
  assert.ok(await speed() < 0.1, "standing at the start");
  await page.mouse.move(gas.left + 10, gas.top + 10);
  await page.mouse.down();
  await page.waitForTimeout(2_000);
  const held = await speed();
  await page.mouse.up();
  assert.ok(held > 5, `speed after holding gas: ${held} m/s`);
  assert.match(await page.getAttribute("[data-drive=gas]", "class") ?? "", /^$/);
  await screenshot(page, "phone-driving");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("Restore defaults puts every setting back and clears the link", async () => {
  const page = await open("#method=sensor&speedCap=45&seed=7&episodes=50");
  assert.equal(await page.inputValue("select[data-key=method]"), "sensor");
  await page.click("[data-action=defaults]");
  assert.equal(await page.inputValue("select[data-key=method]"), "laps");
  assert.equal(await page.isChecked("[data-switch=speedCap]"), false);
  assert.equal(await page.evaluate(() => location.hash), "#seed=0");
  assert.equal(await page.evaluate(() => localStorage.getItem("ensemble-racer:settings")), "#seed=0");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("the seed field follows Watch to the next track", async () => {
  const page = await open("#seed=0&sim=4x");
  await page.waitForSelector(".er-badge[data-kind=pretrained]");
  // Track 0 takes the laps agent 736 ticks, ~4 s at 4×, then Watch moves on to track 1.
  await page.waitForFunction(() => document.querySelector("input[data-key=seed]").value === "1", null, { timeout: 20_000 });
  assert.equal(await page.$eval(".er-track", (c) => c.dataset.seed), "1");
  assert.equal(await page.evaluate(() => location.hash), "#seed=1&sim=4x");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("a finished run offers and trains N more episodes, with the time left shown while it trains", async () => {
  const page = await open("#method=sensor&seed=3&episodes=2&moreEpisodes=1");
  await page.click("[data-action=play]");
  await page.waitForSelector("[data-action=play]:has-text('Train 1 more episode')", { timeout: 15_000 });
  assert.match(await page.textContent("[data-out=episodes]"), /^2 \/ 2 episodes trained.*finished$/);
  await page.click("[data-action=play]");
  await page.waitForSelector("[data-out=episodes][data-episodes='3']", { timeout: 15_000 });
  await page.waitForSelector("[data-action=play]:has-text('Train 1 more episode')", { timeout: 15_000 });
  assert.match(await page.textContent("[data-out=episodes]"), /^3 \/ 3 episodes trained/);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();

  const long = await open("#method=sensor&seed=3&episodes=5000");
  await long.click("[data-action=play]");
  await long.waitForSelector("[data-out=eta]:has-text('left at')", { timeout: 10_000 });
  assert.match(await long.textContent("[data-out=eta]"),
    /^trained for \d+ s · about \d+ (s|min|h \d+ min) left at the current episode length$/);
  // Paused: the time trained stays, the estimate and the rate go.
  await long.click("[data-action=play]");
  await long.waitForFunction(() => !document.querySelector("[data-out=eta]").textContent.includes("left"), null, { timeout: 5_000 });
  assert.match(await long.textContent("[data-out=eta]"), /^trained for \d+ s$/);
  assert.equal(await long.textContent("[data-out=rate]"), "");
  await long.close();
});

test("Reset keeps the run's curves as a labelled ghost that can be hidden, also after a reload", async () => {
  const page = await open("#method=sensor&seed=3");
  await page.click("[data-action=play]");
  await page.waitForFunction(() => Number(document.querySelector("[data-out=episodes]").dataset.episodes) >= 6,
    null, { timeout: 15_000 });
  await page.click("[data-action=reset]");
  await page.waitForSelector("[data-ghost='0']");
  assert.match(await page.textContent(".er-ghosts"), /Sensor DDPG · seed 0 · \d+ episodes/);
  const grey = () => page.$eval(".er-curves", (canvas) => {
    const d = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] === 0x7b && d[i + 1] === 0x87 && d[i + 2] === 0x94) n++;
    return n;
  });
  await page.waitForTimeout(200);
  assert.ok(await grey() > 10, "the ghost line is drawn");
  await page.uncheck("[data-ghost='0']");
  await page.waitForTimeout(200);
  assert.equal(await grey(), 0, "hidden");
  await page.reload();
  await page.waitForSelector("[data-ghost='0']");
  assert.equal(await page.isChecked("[data-ghost='0']"), false);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("the jargon has plain words: terms carry a title and the glossary explains each", async () => {
  const page = await open("#seed=0");
  const titles = await page.$$eval("abbr.term", (els) => els.map((e) => [e.textContent, e.title]));
  for (const word of ["ticks", "gym score", "Table V", "Fig. 4"]) {
    assert.ok(titles.some(([t, title]) => t === word && title.length > 20), `${word} explained`);
  }
  const glossary = await page.$$eval(".er-glossary dt", (els) => els.map((e) => e.textContent));
  for (const word of ["tick", "gym score", "ψ", "TD3", "MADDPG", "Table V", "Fig. 4", "speed cap"]) {
    assert.ok(glossary.includes(word), `${word} in the glossary`);
  }
  assert.match(await page.textContent(".er-key"), /Blue tiles: visited.*black edge: outside the playfield/);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("chart marks come from the logs (stage switch, cap change) and ghost summaries stay small", () => {
  const log = (episode, stage, cap) => ({ episode, stage, speed_cap: cap, stage_reward: episode, gym_score: 1,
    tiles_fraction: 0.5, length: 100, mean_speed: 10 });
  const logs = [log(0, 1, 40), log(1, 1, 40), log(2, 1, 50), log(3, 2, 50), log(4, 2, null)];
  assert.deepEqual(logMarks(logs), [
    { x: 2.5, label: "cap 50" }, { x: 3.5, label: "stage 2" }, { x: 4.5, label: "cap off" }]);
  const many = Array.from({ length: 1000 }, (_, i) => log(i, 1, 40));
  const s = summarise(many);
  assert.equal(s.xs.length, 200);
  assert.equal(s.xs[199], 1000);
  assert.equal(s.tiles[0], 50);
});

test("at maximum speed, between drawn episodes, the latest finished episode is replayed with its path", async () => {
  const page = await open("#method=sensor&seed=3&drawEvery=1000");
  await page.click("[data-action=play]");
  // Only episode 1 is drawn live; from then on the view replays finished episodes.
  await page.waitForSelector(".er-badge[data-kind=live][data-replay]", { timeout: 15_000 });
  const badge = await page.textContent(".er-badge");
  const m = /^training live · episode (\d+) · replaying episode (\d+) at 4×$/.exec(badge);
  assert.ok(m, badge);
  assert.ok(Number(m[2]) < Number(m[1]), "a finished episode");
  // The path grows as the replay runs (a short episode draws a short line): wait for one long
  // enough to be seen.
  await page.waitForFunction(() => {
    const canvas = document.querySelector(".er-track");
    const d = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] > 230 && d[i + 1] > 210 && d[i + 2] < 110) n++;
    return n > 30;
  }, null, { timeout: 15_000, polling: 100 });
  assert.match(await page.textContent("[data-out=telemetry]"), /^replay of episode \d+: \d+ ticks, gym -?\d+, \d+ % of the tiles, ended: /);
  // The replay moves: a moment later the track view shows another picture (the car elsewhere,
  // or a newer replay begun); a replay stuck on one frame fails here.
  await page.evaluate(() => {
    window.trackPicture = () => {
      const c = document.querySelector(".er-track");
      const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
      let h = 2166136261;
      for (let i = 0; i < d.length; i += 7) h = Math.imul(h ^ d[i], 16777619) >>> 0;
      return h;
    };
  });
  const before = await page.evaluate(() => window.trackPicture());
  await page.waitForFunction((h0) => window.trackPicture() !== h0, before, { timeout: 5_000, polling: 100 });
  assert.ok(await page.$eval(".er-badge", (b) => b.dataset.replay), "still replaying");
  await screenshot(page, "replay");
  await page.click("[data-action=play]");
  await page.waitForSelector(".er-badge:not([data-replay])", { timeout: 5_000 });
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});
