// The embed: embed.html mounts the watch-only playground, which fits a 600 × 400 window without
// scrolling, shows the track, the agent menu, Watch and Race, says nothing of what it hides, and
// drives the car; the full mode (and the hash's old controls=0) still mount as they should.
import assert from "node:assert/strict";
import { test } from "node:test";
import { screenshot, useServerAndBrowser } from "./harness.mjs";

const ctx = useServerAndBrowser();

async function openEmbed(viewport) {
  const page = await ctx.browser.newPage();
  await page.setViewportSize(viewport);
  await page.goto(`${ctx.server.url}embed.html`);
  await page.waitForSelector(".er-root[data-ready=track]", { timeout: 20_000 });
  return page;
}

const box = (page, selector) => page.$eval(selector, (el) => {
  const r = el.getBoundingClientRect();
  return { top: r.top, bottom: r.bottom, left: r.left, right: r.right, width: r.width, height: r.height };
});

/** Scrolling the document would need: how far its content passes the window, each way. */
const overflow = (page) => page.evaluate(() => ({
  x: document.documentElement.scrollWidth - window.innerWidth,
  y: document.documentElement.scrollHeight - window.innerHeight,
}));

// Words that point to a part of the playground watch-only does not show.
const POINTERS = [/\bbelow\b/i, /\babove\b/i, /\btable\b/i, /\bpress\b/i, /\bTrain\b/, /\bEvaluate\b/, /\bchart/i,
  /\bcurves?\b/i, /\bpanel\b/i, /\bsettings\b/i, /\bticked\b/i, /training here/i, /speed cap/i];

/** The page's rendered text, and the choices its menus offer (a hidden option is not offered). */
const visibleText = (page) => page.evaluate(() => {
  const parts = [];
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  for (let node = walker.nextNode(); node; node = walker.nextNode()) {
    const parent = node.parentElement;
    if (!parent.closest("select, script, style") && parent.checkVisibility()) parts.push(node.textContent);
  }
  for (const select of document.querySelectorAll("select")) {
    if (select.checkVisibility()) parts.push(...[...select.options].filter((o) => !o.hidden).map((o) => o.textContent));
  }
  return parts.join("\n");
});

function assertNoPointers(text) {
  for (const re of POINTERS) assert.doesNotMatch(text, re, `visible text names a hidden part: ${re}`);
}

test("embed.html at 600 × 400 is watch-only, fits without scrolling and Watch drives the car", async () => {
  const page = await openEmbed({ width: 600, height: 400 });
  assert.equal(await page.getAttribute(".er-root", "data-controls"), "watch");
  for (const selector of [".er-track", "select[data-key=agent]", "[data-action=watch]", "[data-action=race]"]) {
    assert.equal(await page.isVisible(selector), true, `${selector} shown`);
    const b = await box(page, selector);
    assert.ok(b.top >= 0 && b.bottom <= 400 && b.left >= 0 && b.right <= 600, `${selector} inside the window: ${JSON.stringify(b)}`);
  }
  for (const selector of [".er-panel", "[data-action=play]", "[data-action=reset]", "[data-action=evaluate]",
    "[data-action=drive]", ".er-curves", ".er-eval", "input[data-key=speedCap]", "[data-out=episodes]"]) {
    assert.equal(await page.isVisible(selector), false, `${selector} hidden`);
  }
  // The track scaled to what the buttons leave: most of the window, whole.
  const track = await box(page, ".er-track");
  assert.ok(track.height > 200, `track ${track.height}px tall`);
  assert.deepEqual(await overflow(page), { x: 0, y: 0 });
  assertNoPointers(await visibleText(page));

  // Watch (after Stop) drives the chosen agent's car.
  await page.waitForSelector(".er-badge[data-kind=pretrained]");
  await page.click("[data-action=stop]");
  await page.click("[data-action=watch]");
  await page.waitForFunction(() => {
    const t = document.querySelector("[data-out=telemetry]");
    return t.dataset.mode === "watch" && Number(t.dataset.steps) > 50 && Number(t.dataset.speed) > 1;
  }, null, { timeout: 20_000 });
  assert.deepEqual(await overflow(page), { x: 0, y: 0 });
  assertNoPointers(await visibleText(page));
  await screenshot(page, "embed-600x400");

  // Race: several cars, still no scrolling and no pointer to a hidden part, also once the result shows.
  await page.evaluate(() => window.racer.store.set({ sim: "4x" }));
  await page.click("[data-action=race]");
  await page.waitForSelector(".er-cars .er-car:nth-child(2)", { timeout: 20_000 });
  await page.waitForFunction(() => Number(document.querySelector("[data-out=telemetry]").dataset.steps) > 50,
    null, { timeout: 20_000 });
  assert.deepEqual(await overflow(page), { x: 0, y: 0 });
  assertNoPointers(await visibleText(page));
  const racing = await box(page, ".er-track");
  await page.waitForSelector(".er-ranking", { timeout: 30_000 });
  assert.deepEqual(await overflow(page), { x: 0, y: 0 });
  assertNoPointers(await visibleText(page));
  const over = await box(page, ".er-track");
  // The result lies over the track; only the status line's ending may take a line of the track's height.
  assert.ok(over.height >= racing.height - 25, `the result squeezed the track: ${racing.height} → ${over.height}px`);
  await screenshot(page, "embed-600x400-race");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("the watch-only embed at 1366 × 768 and 390 × 844 fits its window too", async () => {
  for (const viewport of [{ width: 1366, height: 768 }, { width: 390, height: 844 }]) {
    const page = await openEmbed(viewport);
    await page.waitForSelector(".er-badge[data-kind=pretrained]");
    assert.deepEqual(await overflow(page), { x: 0, y: 0 }, `${viewport.width}×${viewport.height}`);
    assertNoPointers(await visibleText(page));
    await screenshot(page, `embed-${viewport.width}x${viewport.height}`);
    await page.close();
  }
  assert.deepEqual(ctx.browser.errors, []);
});

test("controls: \"full\" mounts the whole playground, the hash's controls=0 asks for watch-only, other values throw", async () => {
  const page = await openEmbed({ width: 1366, height: 768 });
  const mount = (options) => page.evaluate(async (options) => {
    window.racer?.destroy();
    const { mountPlayground } = await import("./playground.js");
    try {
      window.racer = mountPlayground(document.getElementById("racer"), { storage: false, autoplay: false, ...options });
      return "mounted";
    } catch (err) {
      return err.message;
    }
  }, options);

  assert.equal(await mount({ controls: "full" }), "mounted");
  await page.waitForSelector(".er-root[data-ready=track]", { timeout: 20_000 });
  assert.equal(await page.getAttribute(".er-root", "data-controls"), "full");
  for (const selector of [".er-track", ".er-panel", "[data-action=play]", "[data-action=reset]", "[data-action=watch]",
    "[data-action=race]", "[data-action=drive]", "[data-action=evaluate]", "input[data-key=speedCap]", ".er-curves"]) {
    assert.equal(await page.isVisible(selector), true, `${selector} shown`);
  }
  assert.equal(await page.$eval("select[data-key=agent] option[value=current]", (o) => o.hidden), false,
    "the agent training here is a choice");

  assert.equal(await mount({ state: "#controls=0" }), "mounted");
  await page.waitForSelector(".er-root[data-ready=track]", { timeout: 20_000 });
  assert.equal(await page.getAttribute(".er-root", "data-controls"), "watch");
  assert.equal(await page.isVisible("[data-action=play]"), false);

  assert.equal(await mount({ controls: "none" }), 'mountPlayground: controls must be "full" or "watch", got "none"');
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});
