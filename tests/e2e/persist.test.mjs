// Nothing lost on reload: a paused run comes back with its agent, curves and episode count and
// trains on from there; leaving while training asks first; a damaged or foreign saved run is
// discarded with one line; storage that fails is one line and training goes on; two tabs keep
// two runs. Each test trains its own method, so the runs they save do not meet.
import assert from "node:assert/strict";
import { test } from "node:test";
import { openPlayground, screenshot, useServerAndBrowser } from "./harness.mjs";

const ctx = useServerAndBrowser();

const episodes = (page) => page.$eval("[data-out=episodes]", (el) => Number(el.dataset.episodes ?? 0));
const persistLine = (page) => page.textContent("[data-out=persist]");

/** Pixels of the charts' moving-average red in the curves canvas. */
function redPixels(page) {
  return page.$eval(".er-curves", (canvas) => {
    const d = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] > 150 && d[i + 1] < 80 && d[i + 2] < 80) n++;
    return n;
  });
}

/** Every run the browser keeps, as { key, method, format, episodes (each log's index) }. */
function savedRuns(page) {
  return page.evaluate(() => new Promise((resolve, reject) => {
    const req = indexedDB.open("ensemble-racer");
    req.onerror = () => reject(req.error);
    req.onsuccess = () => {
      const db = req.result;
      if (!db.objectStoreNames.contains("runs")) return resolve([]);
      const store = db.transaction("runs").objectStore("runs");
      const keys = store.getAllKeys();
      const values = store.getAll();
      store.transaction.oncomplete = () => {
        db.close();
        resolve(keys.result.map((key, k) => {
          const v = values.result[k];
          return { key, method: v?.method, format: v?.format, episodes: v?.logs?.map((l) => l.episode) };
        }));
      };
    };
  }));
}

/** The saved runs of `method`, once `ok(runs)` holds (within 10 s). */
async function runsOnce(page, method, ok) {
  for (let i = 0; i < 200; i++) {
    const runs = (await savedRuns(page)).filter((r) => r.method === method);
    if (await ok(runs)) return runs;
    await page.waitForTimeout(100);
  }
  assert.fail(`the saved ${method} runs never matched: ${JSON.stringify(await savedRuns(page))}`);
}

/** Writes `patch(value)` over every saved run of `method` (as a person's damaged profile would hold it). */
function damage(page, method, patch) {
  return page.evaluate(({ method, patch }) => new Promise((resolve, reject) => {
    const req = indexedDB.open("ensemble-racer");
    req.onerror = () => reject(req.error);
    req.onsuccess = () => {
      const db = req.result;
      const store = db.transaction("runs", "readwrite").objectStore("runs");
      const cursor = store.openCursor();
      cursor.onsuccess = () => {
        const c = cursor.result;
        if (!c) return;
        if (c.value?.method === method) c.update((0, eval)(`(${patch})`)(c.value));
        c.continue();
      };
      store.transaction.oncomplete = () => {
        db.close();
        resolve();
      };
    };
  }), { method, patch: patch.toString() });
}

/** Presses Step one episode and waits until the run has `n` episodes and is idle. */
async function step(page, n) {
  await page.click("[data-action=step]");
  await page.waitForSelector(`.er-root[data-running=idle] [data-out=episodes][data-episodes='${n}']`, { timeout: 15_000 });
}

/** Reloads `page` and waits for its track. */
async function reload(page) {
  await page.reload();
  await page.waitForSelector(".er-root[data-ready=track]", { timeout: 20_000 });
}

test("a paused run comes back after a reload with its curves and count, and Train goes on from there", async () => {
  const page = await openPlayground(ctx, "#method=sensor&seed=3", { width: 1366, height: 768 }, { keepRuns: true });
  assert.equal(await persistLine(page), "", "nothing was restored in a fresh profile");
  await page.click("[data-action=play]");
  await page.waitForFunction(() =>
    Number(document.querySelector("[data-out=episodes]").dataset.episodes) >= 3, null, { timeout: 15_000 });
  await page.click("[data-action=play]");
  await page.waitForSelector(".er-root[data-running=idle]");
  // The save Pause asks for lands a moment later: wait until the kept run is the one on screen.
  const [kept] = await runsOnce(page, "sensor", async (runs) => runs.length === 1 && runs[0].episodes.length === await episodes(page));
  const before = kept.episodes.length;

  await reload(page);
  await page.waitForSelector("[data-out=persist]:has-text('Restored')", { timeout: 10_000 });
  assert.equal(await episodes(page), before);
  assert.match(await page.textContent("[data-out=episodes]"), new RegExp(`^${before} / 400 episodes trained · last: `));
  assert.match(await persistLine(page), new RegExp(`^Restored from this browser: Sensor DDPG, ${before} of 400 ` +
    "episodes, saved \\d\\d:\\d\\d · Train goes on with an empty replay buffer\\.$"));
  assert.equal(await page.inputValue("select[data-key=agent]"), "current", "Watch and Evaluate use the restored agent");
  assert.ok(await redPixels(page) > 20, "the restored curves draw their moving average");
  await screenshot(page, "restored-1366x768");

  await page.click("[data-action=play]");
  await page.waitForFunction((n) =>
    Number(document.querySelector("[data-out=episodes]").dataset.episodes) >= n + 2, before, { timeout: 15_000 });
  await page.click("[data-action=play]");
  await page.waitForSelector(".er-root[data-running=idle]");
  // The worker's own episode numbers go on after the restored ones: a run started from 0 would
  // log episode 0 again.
  const [run] = await runsOnce(page, "sensor", async (runs) => runs[0]?.episodes.length === await episodes(page));
  const after = run.episodes.length;
  assert.ok(after >= before + 2);
  assert.deepEqual(run.episodes, [...Array(after).keys()]);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("leaving the page while training asks first; after Pause it does not", async () => {
  const page = await openPlayground(ctx, "#method=bootstrap&seed=3", undefined, { keepRuns: true });
  const dialogs = [];
  page.on("dialog", (dialog) => {
    dialogs.push(dialog.type());
    dialog.dismiss();
  });
  await page.click("[data-action=play]");
  await page.waitForSelector(".er-root[data-running=train]");
  await page.close({ runBeforeUnload: true });
  await page.waitForTimeout(500);
  assert.deepEqual(dialogs, ["beforeunload"]);
  assert.equal(page.isClosed(), false, "dismissing the question keeps the page");
  await page.click("[data-action=play]");
  await page.waitForSelector(".er-root[data-running=idle]");
  const closed = new Promise((resolve) => page.once("close", resolve));
  await page.close({ runBeforeUnload: true });
  await closed;
  assert.deepEqual(dialogs, ["beforeunload"], "no question once training is paused");
  assert.deepEqual(ctx.browser.errors, []);
});

test("a damaged saved run, or one of another version, is discarded with one line and the page works", async () => {
  const method = "multistage";
  const page = await openPlayground(ctx, `#method=${method}&seed=3`, undefined, { keepRuns: true });
  const cases = [
    [(v) => ({ ...v, agent: "{not an agent" }), /^Discarded the run saved in this browser: agent file: not valid JSON: .+\.$/],
    [(v) => ({ ...v, logs: v.logs.slice(1) }),
      /^Discarded the run saved in this browser: agent file: the saved run's episode logs \(0\) do not match its agent file's episode count \(1\)\.$/],
    [(v) => ({ ...v, format: 99 }),
      /^Discarded the run saved in this browser: it was saved by another version of the playground \(format 99, this page reads 1\)\.$/],
    [() => "garbage", /^Discarded the run saved in this browser: it is not a saved run\.$/],
  ];
  for (const [patch, line] of cases) {
    await step(page, 1);
    await runsOnce(page, method, (runs) => runs.length === 1 && runs[0].episodes?.length === 1);
    await damage(page, method, patch);
    await reload(page);
    await page.waitForSelector("[data-out=persist]:has-text('Discarded')", { timeout: 10_000 });
    assert.match(await persistLine(page), line);
    assert.equal(await page.textContent("[data-out=episodes]"), "no training yet");
    assert.equal(await page.$eval(".er-error", (el) => el.hidden), true, "no error box");
    await runsOnce(page, method, (runs) => runs.length === 0);
  }
  // The page works: it trains, and the next save is kept.
  await step(page, 1);
  await runsOnce(page, method, (runs) => runs.length === 1);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("storage that is full or missing is one line, and training goes on", async () => {
  const full = await ctx.browser.newPage();
  await full.addInitScript(() => {
    IDBObjectStore.prototype.put = () => {
      throw new DOMException("the quota is used up", "QuotaExceededError");
    };
  });
  await full.goto(`${ctx.server.url}#method=ensemble&seed=3`);
  await full.waitForSelector(".er-root[data-ready=track]", { timeout: 20_000 });
  await step(full, 1);
  await full.waitForSelector("[data-out=persist]:has-text('Could not keep')", { timeout: 10_000 });
  assert.equal(await persistLine(full), "Could not keep this run in the browser (QuotaExceededError: the quota is used up): " +
    "training goes on, but a reload will lose it.");
  await step(full, 2);
  await full.close();

  const missing = await ctx.browser.newPage();
  await missing.addInitScript(() => Object.defineProperty(window, "indexedDB", { value: undefined }));
  await missing.goto(`${ctx.server.url}#method=ensemble&seed=3`);
  await missing.waitForSelector(".er-root[data-ready=track]", { timeout: 20_000 });
  assert.equal(await persistLine(missing), "This browser cannot keep the run (no IndexedDB): training goes on, but a reload will lose it.");
  await step(missing, 1);
  assert.deepEqual(ctx.browser.errors, []);
  await missing.close();
});

test("two tabs keep two runs; a new tab takes the most recent run no live tab holds", async () => {
  const method = "ensemble";
  const hash = `#method=${method}&seed=3`;
  const a = await openPlayground(ctx, hash, undefined, { keepRuns: true });
  await step(a, 1);
  await step(a, 2);
  await runsOnce(a, method, (runs) => runs.length === 1 && runs[0].episodes.length === 2);
  const b = await openPlayground(ctx, hash, undefined, { keepRuns: true });
  assert.equal(await persistLine(b), "", "the first tab's run is held: the second restores nothing");
  assert.equal(await b.textContent("[data-out=episodes]"), "no training yet");
  await step(b, 1);
  await runsOnce(b, method, (runs) => runs.length === 2);
  await step(a, 3);
  const runs = await runsOnce(a, method, (runs) => runs.map((r) => r.episodes.length).sort().join() === "1,3");
  await a.close();
  await b.close();
  // The first tab saved last: its run is the most recent; the next tab gets the other.
  const c = await openPlayground(ctx, hash, undefined, { keepRuns: true });
  await c.waitForSelector("[data-out=persist]:has-text('Restored')", { timeout: 10_000 });
  assert.equal(await episodes(c), 3);
  const d = await openPlayground(ctx, hash, undefined, { keepRuns: true });
  await d.waitForSelector("[data-out=persist]:has-text('Restored')", { timeout: 10_000 });
  assert.equal(await episodes(d), 1);
  assert.equal(runs.length, 2);
  assert.deepEqual(ctx.browser.errors, []);
  await c.close();
  await d.close();
});
