// `make bench-laps`: what a person gets from the playground's defaults. Opens the page in
// headless Chromium with every setting at its default (the laps recipe), presses Train, trains
// for `minutes` of wall time, pauses, presses Evaluate on the agent trained here (100 tracks,
// 0–99, as gym evaluates) and prints one JSON line: laps completed, gym score, what was trained
// (episodes, env steps, updates) and the worker's update rate against the in-page `benchLearn`
// rate of the same learner (the laps TD3) measured in the same run, and the machine it ran on.
// With an output file, the line is written there too (`make bench-laps` keeps it in docs/bench/).
// Usage: node tests/bench/laps.mjs [minutes] [training seed] [more hash settings, e.g. drawEvery=1] [output file]
import { writeFileSync } from "node:fs";
import { inFacadePage, startBrowser, startServer } from "../e2e/harness.mjs";
import { machine } from "./machine.mjs";

const minutes = Number(process.argv[2] ?? 5);
const trainSeed = process.argv[3] ?? "0";
const extra = process.argv[4] ?? "";
const output = process.argv[5];
if (!(minutes > 0) || !/^\d+$/.test(trainSeed)) {
  console.error("usage: node tests/bench/laps.mjs [minutes > 0] [training seed ≥ 0] [key=value&…]");
  process.exit(2);
}

const server = await startServer();
const browser = await startBrowser();
try {
  const page = await browser.newPage();
  await page.goto(`${server.url}#trainSeed=${trainSeed}${extra ? `&${extra}` : ""}`);
  await page.waitForSelector(".er-root[data-ready=track]", { timeout: 30_000 });
  const method = await page.inputValue("select[data-key=method]");
  await page.click("[data-action=play]");
  const start = Date.now();
  const rates = [];
  while (Date.now() - start < minutes * 60_000) {
    await page.waitForTimeout(Math.min(10_000, minutes * 60_000 - (Date.now() - start)));
    const rate = await page.$eval("[data-out=rate]", (el) => Number(el.dataset.updatesPerS));
    if (Number.isFinite(rate) && rate > 0) rates.push(rate);
  }
  // Training may have run all its episodes already; otherwise pause it now.
  if (await page.getAttribute("[data-action=play]", "aria-pressed") === "true") await page.click("[data-action=play]");
  const trainedS = (Date.now() - start) / 1000;
  await page.waitForSelector("[data-action=play][aria-pressed=false]");
  const trained = await page.$eval("[data-out=rate]", (el) => ({ steps: Number(el.dataset.steps), updates: Number(el.dataset.updates) }));
  const episodes = await page.$eval("[data-out=episodes]", (el) => Number(el.dataset.episodes));
  const agent = await page.inputValue("select[data-key=agent]");
  await page.click("[data-action=evaluate]");
  await page.waitForSelector("[data-out=report][data-laps]", { timeout: 600_000 });
  const report = await page.$eval("[data-out=report]", (el) => ({ ...el.dataset, line: el.textContent }));
  const chromium = await page.evaluate(() => /Chrome\/([\d.]+)/.exec(navigator.userAgent)?.[1] ?? "?");
  await page.close();

  // The same learner's rate in a page's main thread, without the trainer loop around it.
  const bench = await inFacadePage(browser, server, (wasm) => JSON.parse(wasm.benchLearn(5)));
  // The worker's rate over the run, skipping the first sample (warm-up steps make no updates).
  const steady = rates.slice(1).sort((a, b) => a - b);
  const workerRate = steady.length ? steady[Math.floor(steady.length / 2)] : NaN;
  const line = JSON.stringify({
    method, agent, train_seed: Number(trainSeed), settings: extra || "defaults", minutes_trained: +(trainedS / 60).toFixed(2),
    episodes, env_steps: trained.steps, updates: trained.updates,
    laps_completed: Number(report.laps), gym_score: Number(report.gymScore), avg_length: Number(report.avgLength),
    worker_updates_per_s: Math.round(workerRate), bench_laps_td3_updates_per_s: bench.laps_td3_updates_per_s,
    worker_over_bench: +(workerRate / bench.laps_td3_updates_per_s).toFixed(3),
    machine: { ...machine(), browser: `Chromium ${chromium}` },
  });
  console.log(line);
  if (output) writeFileSync(output, `${line}\n`);
  if (browser.errors.length) throw new Error(browser.errors.join("\n"));
} finally {
  await browser.close();
  server.close();
}
