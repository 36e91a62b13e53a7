// Every stage reward the catalogue lists can be edited while an agent trains: the new weight
// reaches the running trainer (the page's STAGES command carries it at the schema's path), and
// the learning curves get a "reward edited" mark (kept with the run, as the saved run shows).
import assert from "node:assert/strict";
import { test } from "node:test";
import { forgetSavedRuns, loadFacade, useServerAndBrowser } from "./harness.mjs";

const ctx = useServerAndBrowser();
const wasm = await loadFacade();
const catalogue = JSON.parse(wasm.catalogue());
const schema = new Map(JSON.parse(wasm.configSchema()).map((f) => [f.key, f]));

/** The setting marks of the saved runs of `method` in the page's IndexedDB. */
const savedMarks = (page, method) => page.evaluate((method) => new Promise((resolve, reject) => {
  const req = indexedDB.open("ensemble-racer");
  req.onerror = () => reject(req.error);
  req.onsuccess = () => {
    const db = req.result;
    if (!db.objectStoreNames.contains("runs")) return resolve([]);
    const all = db.transaction("runs").objectStore("runs").getAll();
    all.onsuccess = () => {
      db.close();
      resolve(all.result.filter((r) => r.method === method).flatMap((r) => r.settingMarks ?? []).map((m) => m.label));
    };
  };
}), method);

for (const reward of catalogue.stageRewards) {
  test(`a ${reward.label} weight edited while training reaches the trainer and marks the curves`, async () => {
    // The method whose reward editor shows this reward's weights (the laps recipe pays progress,
    // the paper's methods f1 and f2).
    const method = reward.name === "Progress" ? "laps" : "sensor";
    const key = reward.keys[0];
    const path = schema.get(key).path;
    assert.equal(path[0], "stages");
    await forgetSavedRuns(ctx);
    const page = await ctx.browser.newPage();
    await page.addInitScript(() => {
      // Every STAGES command the page sends the worker.
      window.stagesSent = [];
      const post = Worker.prototype.postMessage;
      Worker.prototype.postMessage = function (msg, ...rest) {
        if (msg?.type === "stages") window.stagesSent.push(msg.stages);
        return post.call(this, msg, ...rest);
      };
    });
    await page.goto(`${ctx.server.url}#method=${method}&seed=3&sim=max`);
    await page.waitForSelector(".er-root[data-ready=track]", { timeout: 20_000 });
    await page.click("[data-action=play]");
    await page.waitForFunction(() =>
      Number(document.querySelector("[data-out=episodes]").dataset.episodes) >= 1, null, { timeout: 20_000 });

    const before = Number(await page.inputValue(`input[data-key=${key}]`));
    const edited = before + 1;
    await page.fill(`input[data-key=${key}]`, String(edited));
    await page.dispatchEvent(`input[data-key=${key}]`, "change");
    // One STAGES command for the edit, with the edited weight where the schema puts it.
    await page.waitForFunction(({ path, edited }) =>
      window.stagesSent.some((stages) => path.slice(1).reduce((o, k) => o?.[k], stages) === edited),
    { path, edited }, { timeout: 10_000 });
    assert.equal(await page.evaluate(() => window.stagesSent.length), 1, "one command for one edit");
    await page.click("[data-action=play]");
    await page.waitForSelector(".er-root[data-running=idle]");
    let marks = [];
    for (let i = 0; i < 50 && !marks.includes("reward edited"); i++) {
      marks = await savedMarks(page, method);
      await page.waitForTimeout(100);
    }
    assert.ok(marks.includes("reward edited"), `marks kept with the run: ${JSON.stringify(marks)}`);
    assert.match(new URL(page.url()).hash, new RegExp(`${key}=${edited}`));
    assert.deepEqual(ctx.browser.errors, []);
    await page.close();
  });
}
