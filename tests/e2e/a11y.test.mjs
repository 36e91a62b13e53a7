// The playground with the keyboard and assistive technology: axe-core finds no serious or
// critical violation at laptop and phone size, idle and while training; the Play/Pause toggle
// keeps its focus and says whether it is pressed; Space plays and pauses unless focus is on a
// control; Tab reaches the settings before the charts and the glossary; reduced motion stops the
// autoplay; the training speed cap's switch and slider reach the worker once per change; chart
// marks closer than 12 px share a label; chart text is at least 4.5:1.
import assert from "node:assert/strict";
import { test } from "node:test";
import { AxeBuilder } from "@axe-core/playwright";
import { COMPARE_STYLES, MARK_GAP_PX, TEXT_COLOURS, markLabels } from "../../www/charts.js";
import { forgetSavedRuns, openPlayground, screenshot, useServerAndBrowser } from "./harness.mjs";

const ctx = useServerAndBrowser();

const SIZES = [{ width: 1366, height: 768 }, { width: 390, height: 844 }];
const SERIOUS = ["serious", "critical"];

/** A playground page that `prepare(page)` has set up before it loads (media, init scripts). */
async function openPrepared(hash, prepare) {
  // An empty run store: a run an earlier test kept would be restored instead of the autoplay.
  await forgetSavedRuns(ctx);
  const page = await ctx.browser.newPage();
  await prepare(page);
  await page.goto(`${ctx.server.url}${hash}`);
  await page.waitForSelector(".er-root[data-ready=track]", { timeout: 20_000 });
  return page;
}

/** axe-core's violations on `page`: all of them, and the serious or critical ones as readable lines. */
async function axe(page) {
  const { violations } = await new AxeBuilder({ page }).analyze();
  const serious = violations.filter((v) => SERIOUS.includes(v.impact))
    .map((v) => `${v.impact} ${v.id}: ${v.help} (${v.nodes.length}×: ${v.nodes.slice(0, 3).map((n) => n.target.join(" ")).join(", ")})`);
  return { violations, serious };
}

const running = (page) => page.$eval(".er-root", (el) => el.dataset.running);
const pressed = (page) => page.getAttribute("[data-action=play]", "aria-pressed");

test("axe-core: no serious or critical violation at 1366 × 768 and 390 × 844, idle and while training", async () => {
  for (const size of SIZES) {
    const page = await openPlayground(ctx, "#seed=0&sim=realtime", size);
    const idle = await axe(page);
    await page.click("[data-action=play]");
    await page.waitForSelector(".er-badge[data-kind=live]", { timeout: 10_000 });
    await page.waitForSelector("[data-out=rate][data-episodes-per-s]", { timeout: 10_000 });
    const training = await axe(page);
    await screenshot(page, `a11y-training-${size.width}x${size.height}`);
    console.log(`axe at ${size.width}×${size.height}: idle ${idle.violations.length} rules violated ` +
      `(${idle.serious.length} serious or critical), training ${training.violations.length} ` +
      `(${training.serious.length}): ${[...new Set([...idle.violations, ...training.violations].map((v) => `${v.id} (${v.impact})`))].join(", ")}`);
    assert.deepEqual(idle.serious, [], `idle at ${size.width}×${size.height}`);
    assert.deepEqual(training.serious, [], `training at ${size.width}×${size.height}`);
    await page.close();
  }
  assert.deepEqual(ctx.browser.errors, []);
});

test("Play/Pause is one toggle that keeps focus and says whether it is pressed", async () => {
  const page = await openPlayground(ctx, "#method=sensor&seed=3&sim=realtime");
  await page.focus("[data-action=play]");
  assert.equal(await pressed(page), "false");
  await page.keyboard.press("Enter");
  await page.waitForSelector("[data-action=play][aria-pressed=true]");
  assert.equal(await running(page), "train");
  await page.waitForSelector(".er-badge[data-kind=live]", { timeout: 10_000 });
  const focused = () => page.evaluate(() => document.activeElement?.dataset.action ?? document.activeElement?.tagName);
  assert.equal(await focused(), "play");
  // Space on the toggle presses it once (the page's own Space shortcut leaves buttons alone).
  await page.keyboard.press("Space");
  await page.waitForSelector("[data-action=play][aria-pressed=false]");
  await page.waitForTimeout(300);
  assert.equal(await pressed(page), "false");
  assert.equal(await running(page), "idle");
  assert.equal(await focused(), "play");
  assert.match(await page.textContent("[data-action=play]"), /Continue training$/);
  // No button of the page is ever disabled (a disabled button loses its focus).
  assert.deepEqual(await page.$$eval(".er-root button[disabled]", (bs) => bs.map((b) => b.dataset.action)), []);
  // Stop cannot act now: it says so and keeps its focus when pressed.
  await page.focus("[data-action=stop]");
  assert.equal(await page.getAttribute("[data-action=stop]", "aria-disabled"), "true");
  await page.keyboard.press("Enter");
  assert.equal(await focused(), "stop");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("Space plays and pauses when focus is on the page, and not while focus is in a field", async () => {
  const page = await openPlayground(ctx, "#method=sensor&seed=3&sim=realtime");
  await page.evaluate(() => document.activeElement?.blur());
  await page.keyboard.press("Space");
  await page.waitForSelector("[data-action=play][aria-pressed=true]");
  assert.equal(await running(page), "train");
  // Space scrolls no page while it is the shortcut.
  assert.equal(await page.evaluate(() => window.scrollY), 0);
  await page.keyboard.press("Space");
  await page.waitForSelector("[data-action=play][aria-pressed=false]");
  assert.equal(await running(page), "idle");

  // In a number field Space is typing; on a check box it ticks the box; neither trains.
  await page.focus("input[data-key=seed]");
  await page.keyboard.press("Space");
  const grass = "[data-key=grassEnds]";
  const ticked = await page.isChecked(grass);
  await page.focus(grass);
  await page.keyboard.press("Space");
  await page.waitForTimeout(500);
  assert.equal(await page.isChecked(grass), !ticked, "Space ticked the box");
  assert.equal(await pressed(page), "false");
  assert.equal(await running(page), "idle");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("Tab goes from the track's actions to the settings, and reaches the Method menu before the glossary", async () => {
  const page = await openPlayground(ctx, "#seed=4");
  const order = [];
  for (let i = 0; i < 120; i++) {
    await page.keyboard.press("Tab");
    order.push(await page.evaluate(() => {
      const el = document.activeElement;
      if (el?.closest(".er-glossary")) return "glossary";
      return el?.dataset.action ?? el?.dataset.key ?? el?.id ?? el?.tagName ?? "";
    }));
    if (order.at(-1) === "glossary") break;
  }
  const at = (name) => order.indexOf(name);
  for (const name of ["play", "evaluate", "agent", "method", "glossary"]) assert.ok(at(name) >= 0, `Tab never reaches ${name}: ${order}`);
  assert.ok(at("play") < at("method"), `the actions before the settings: ${order}`);
  assert.ok(at("agent") < at("method"), `the agent menu (under the track) before the settings: ${order}`);
  assert.ok(at("method") < at("glossary"), `the Method menu before the glossary: ${order}`);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("prefers-reduced-motion: the page opens without driving a car; Watch still drives it", async () => {
  const moving = async (page) => {
    await page.waitForTimeout(1_500);
    return { running: await running(page), steps: await page.$eval("[data-out=telemetry]", (el) => el.dataset.steps ?? "") };
  };
  const normal = await openPrepared("#seed=0&sim=4x", () => {});
  assert.equal((await moving(normal)).running, "watch", "without the preference the page autoplays");
  await normal.close();

  const page = await openPrepared("#seed=0&sim=4x", (p) => p.emulateMedia({ reducedMotion: "reduce" }));
  assert.deepEqual(await moving(page), { running: "idle", steps: "" });
  assert.equal(await page.textContent(".er-badge"), "");
  await page.click("[data-action=watch]");
  await page.waitForFunction(() => Number(document.querySelector("[data-out=telemetry]").dataset.steps) > 20, null, { timeout: 10_000 });
  assert.equal(await running(page), "watch");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("the training speed cap: the switch turns it off in the worker, a drag sends one change", async () => {
  const page = await openPrepared("#method=bootstrap&sim=realtime", (p) => p.addInitScript(() => {
    // Every STAGES command the page sends the worker, counted.
    window.stagesSent = [];
    const post = Worker.prototype.postMessage;
    Worker.prototype.postMessage = function (msg, ...rest) {
      if (msg?.type === "stages") window.stagesSent.push(msg.stages.speed_cap);
      return post.call(this, msg, ...rest);
    };
  }));
  const sent = () => page.evaluate(() => window.stagesSent.slice());
  // In the Training section, named as such.
  assert.equal(await page.$eval("[data-switch=speedCap]", (el) => el.closest("fieldset").querySelector("legend").textContent), "Training");
  assert.match(await page.$eval("[data-switch=speedCap]", (el) => el.labels[0].textContent), /^Training speed cap$/);
  await page.click("[data-action=play]");
  await page.waitForSelector("[data-out=cap][data-cap='60']", { timeout: 10_000 });

  await page.uncheck("[data-switch=speedCap]");
  await page.waitForSelector("[data-out=cap][data-cap=off]", { timeout: 5_000 });
  assert.deepEqual(await sent(), [null]);
  assert.equal(await page.isDisabled("input[data-key=speedCap]"), true);
  assert.equal(await page.textContent(".er-cap .readout"), "off");
  await page.check("[data-switch=speedCap]");
  await page.waitForSelector("[data-out=cap][data-cap='60']", { timeout: 5_000 });
  assert.deepEqual(await sent(), [null, 60]);

  // Drag the slider from 60 % of its width to 20 %, in many small moves.
  const slider = await page.$("input[data-key=speedCap]");
  await slider.scrollIntoViewIfNeeded();
  const b = await slider.boundingBox();
  const y = b.y + b.height / 2;
  await page.mouse.move(b.x + 0.6 * b.width, y);
  await page.mouse.down();
  for (let i = 1; i <= 10; i++) await page.mouse.move(b.x + (0.6 - 0.02 * i) * b.width, y);
  const midway = await page.textContent(".er-cap .readout");
  assert.deepEqual(await sent(), [null, 60], "nothing is sent while the slider is held");
  for (let i = 1; i <= 10; i++) await page.mouse.move(b.x + (0.4 - 0.02 * i) * b.width, y);
  await page.mouse.up();
  const value = Number(await slider.inputValue());
  assert.ok(value < 30, `the slider moved to ${value}`);
  assert.notEqual(midway, "60 m/s", "the readout follows the drag");
  await page.waitForSelector(`[data-out=cap][data-cap='${value}']`, { timeout: 5_000 });
  assert.deepEqual(await sent(), [null, 60, value], "one change for the whole drag");
  assert.equal(await page.textContent(".er-cap .readout"), `${value} m/s`);
  assert.match(new URL(page.url()).hash, new RegExp(`speedCap=${value}`));
  await screenshot(page, "a11y-speed-cap");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("watching an agent names the speed cap it was trained with", async () => {
  const page = await openPlayground(ctx, "#seed=0&sim=realtime");
  await page.waitForSelector(".er-badge[data-kind=pretrained]");
  assert.match(await page.textContent(".er-badge"), /^pretrained Laps recipe.* · no speed cap$/);
  await page.selectOption("select[data-key=agent]", "pretrained-bootstrap");
  await page.click("[data-action=watch]");
  await page.waitForSelector(".er-badge:has-text('Bootstrapped')", { timeout: 10_000 });
  assert.match(await page.textContent(".er-badge"), / · trained with speed cap 60 m\/s$/);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("chart marks closer than 12 px share one label, named after the latest", () => {
  const marks = (...xs) => xs.map((x, i) => ({ x, label: `cap ${10 * (i + 1)}` }));
  const px = (x) => 10 * x;
  assert.equal(MARK_GAP_PX, 12);
  // 10 px apart, one after the other (a drag before the fix): one label.
  assert.deepEqual(markLabels(marks(1, 2, 3, 4), px), [{ px: 40, label: "cap 40 and 3 more" }]);
  // 20 px apart: each its own.
  assert.deepEqual(markLabels(marks(1, 3), px), [{ px: 10, label: "cap 10" }, { px: 30, label: "cap 20" }]);
  // 11.9 px merges, 12 px does not; labels never come closer than 12 px.
  assert.equal(markLabels(marks(0, 1.19), px).length, 1);
  assert.equal(markLabels(marks(0, 1.2), px).length, 2);
  // Ten clusters of five marks 5 px apart, the clusters 22 px apart: ten labels.
  const many = markLabels(marks(...Array.from({ length: 50 }, (_, i) => i * 0.5 + Math.floor(i / 5) * 2)), px);
  assert.equal(many.length, 10);
  for (let i = 1; i < many.length; i++) assert.ok(many[i].px - many[i - 1].px >= 12, JSON.stringify(many));
});

test("the charts' text colours, and the compared runs' (their numbers are written in them), are at least 4.5:1 on their white", () => {
  const luminance = (hex) => {
    const [r, g, b] = [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16) / 255)
      .map((c) => (c <= 0.03928 ? c / 12.92 : ((c + 0.055) / 1.055) ** 2.4));
    return 0.2126 * r + 0.7152 * g + 0.0722 * b;
  };
  const compared = Object.fromEntries(COMPARE_STYLES.map((s, k) => [`compared run ${k + 1}`, s.colour]));
  for (const [name, colour] of Object.entries({ ...TEXT_COLOURS, ...compared })) {
    const ratio = (1.05) / (luminance(colour) + 0.05);
    assert.ok(ratio >= 4.5, `${name} ${colour}: ${ratio.toFixed(2)}:1`);
  }
});
