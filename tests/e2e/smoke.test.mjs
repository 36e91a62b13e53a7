// The page in headless Chromium: it loads without a single console or page error, draws the track
// in gym's colours, turns a bad seed into a message on the page rather than a crash, and the
// keyboard drives the car in "Drive yourself"; the pinned reference training run gives native's
// fingerprint, and the benchmarks `make bench-browser` runs work in a page.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { test } from "node:test";
import { countColours, inFacadePage, screenshot, useServerAndBrowser } from "./harness.mjs";

const COLOURS = {
  road: [103, 103, 103], // gym road_color (102) plus its 0..5 tint per tile
  grass: [102, 204, 102],
  grassLight: [102, 230, 102],
  kerbRed: [255, 0, 0],
};
const TOLERANCE = 6;

const ctx = useServerAndBrowser();

test("the server sends wasm and modules with the MIME types browsers require", async () => {
  const wasm = await fetch(new URL("pkg/ensemble_racer_bg.wasm", ctx.server.url));
  assert.equal(wasm.status, 200);
  assert.equal(wasm.headers.get("content-type"), "application/wasm");
  const js = await fetch(new URL("main.js", ctx.server.url));
  assert.match(js.headers.get("content-type"), /^(text|application)\/javascript/);
});

test("the track is drawn: road, grass and kerbs cover the canvas, no errors", async () => {
  const page = await ctx.browser.newPage();
  await page.goto(`${ctx.server.url}#seed=7`);
  await page.waitForSelector(".er-root[data-ready=track]", { timeout: 15_000 });
  const path = await screenshot(page, "track-seed-7");
  const { counts, total } = await countColours(page, ".er-track", COLOURS, TOLERANCE);
  console.log(`seed 7: ${JSON.stringify(counts)} of ${total} pixels; screenshot ${path}`);
  assert.ok(counts.road > 0.03 * total, `road covers too little: ${counts.road} of ${total}`);
  assert.ok(counts.grass + counts.grassLight > 0.3 * total, `grass covers too little: ${JSON.stringify(counts)}`);
  assert.ok(counts.kerbRed > 50, `no red kerbs drawn: ${counts.kerbRed}`);
  assert.match(await page.textContent("[data-out=track-info]"), /^\d+ tiles · \d+ m · \d+ attempts?$/);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("another seed draws another track", async () => {
  const page = await ctx.browser.newPage();
  await page.goto(`${ctx.server.url}#seed=7`);
  await page.waitForSelector("canvas[data-seed='7']");
  const first = await page.evaluate(() => document.querySelector(".er-track").toDataURL());
  await page.fill("input[data-key=seed]", "8");
  await page.dispatchEvent("input[data-key=seed]", "change");
  await page.waitForSelector("canvas[data-seed='8']");
  const second = await page.evaluate(() => document.querySelector(".er-track").toDataURL());
  assert.notEqual(first, second);
  assert.equal(new URL(page.url()).hash, "#seed=8");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("a bad seed is reported on the page, not thrown", async () => {
  const page = await ctx.browser.newPage();
  await page.goto(`${ctx.server.url}#seed=-1`);
  await page.waitForSelector(".er-error:not([hidden])");
  assert.match(await page.textContent(".er-error"), /^Ignored in the link: Track seed: -1 is out of range/);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("arrow keys drive the car: gas moves it forward, left turns it", async () => {
  const page = await ctx.browser.newPage();
  await page.goto(`${ctx.server.url}#seed=7`);
  await page.waitForSelector(".er-root[data-ready=track]");
  await page.click("[data-action=drive]");
  await page.waitForSelector("[data-out=telemetry][data-mode=drive][data-steps='0']");
  const read = async () => page.$eval("[data-out=telemetry]", (el) => ({
    x: Number(el.dataset.x), y: Number(el.dataset.y), angle: Number(el.dataset.angle),
    speed: Number(el.dataset.speed), steps: Number(el.dataset.steps),
  }));
  const start = await read();
  await page.keyboard.down("ArrowUp");
  await page.waitForFunction(() => Number(document.querySelector("[data-out=telemetry]").dataset.steps) >= 50);
  await page.keyboard.up("ArrowUp");
  const straight = await read();
  const moved = Math.hypot(straight.x - start.x, straight.y - start.y);
  assert.ok(moved > 2, `1 s of full gas moved the car only ${moved.toFixed(2)} m`);
  assert.ok(straight.speed > 2, `speed after 1 s of gas: ${straight.speed}`);
  assert.ok(Math.abs(straight.angle - start.angle) < 0.05, "gas alone must not turn the car");

  await page.keyboard.down("ArrowLeft");
  await page.waitForFunction((s) =>
    Number(document.querySelector("[data-out=telemetry]").dataset.steps) >= s + 50, straight.steps);
  await page.keyboard.up("ArrowLeft");
  const turned = await read();
  assert.ok(turned.angle - straight.angle > 0.05,
    `steering left must turn the car counter-clockwise: ${straight.angle} → ${turned.angle}`);
  await screenshot(page, "driving-seed-7");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("Chromium trains bit for bit what native code trains (every pinned reference run)", async () => {
  const runs = JSON.parse(await inFacadePage(ctx.browser, ctx.server, (wasm) => wasm.referenceRuns()));
  // The pinned values as the Rust source declares them (`REFERENCE_RUNS`), read from the file:
  // the module under test must carry exactly those, and Chromium must train to each of them.
  const source = readFileSync(new URL("../../src/train/fingerprint.rs", import.meta.url), "utf8");
  const pinned = [...source.matchAll(/\("([a-z0-9-]+)", 0x([0-9a-f_]{19})\)/g)]
    .map(([, name, hex]) => ({ name, expected: hex.replaceAll("_", "") }));
  assert.ok(pinned.length >= 9, `${pinned.length} pinned runs in the source`);
  assert.deepEqual(runs.map(({ name, expected }) => ({ name, expected })), pinned);
  for (const run of runs) assert.equal(run.fingerprint, run.expected, run.name);
  assert.deepEqual(ctx.browser.errors, []);
});

test("the benchmarks behind make bench-browser run in the page and report every rate", async () => {
  const out = await inFacadePage(ctx.browser, ctx.server, (wasm) => {
    let refused = "";
    try {
      wasm.benchLearn(0);
    } catch (err) {
      refused = String(err.message ?? err);
    }
    return { env: JSON.parse(wasm.benchEnv(0.2)), learn: JSON.parse(wasm.benchLearn(0.3)), refused };
  });
  for (const key of ["env_sensor_steps_per_s", "env_pixel_steps_per_s", "reset_ms"]) {
    assert.ok(Number.isFinite(out.env[key]) && out.env[key] > 0, `${key}: ${out.env[key]}`);
  }
  for (const key of ["ddpg_updates_per_s", "ensemble5_updates_per_s", "cnn_updates_per_s"]) {
    assert.ok(Number.isFinite(out.learn[key]) && out.learn[key] > 0, `${key}: ${out.learn[key]}`);
  }
  assert.match(out.refused, /seconds must be > 0/);
  assert.deepEqual(ctx.browser.errors, []);
});
