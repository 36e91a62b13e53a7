// `make bench-browser`, second half: how training scales with workers on this machine, in the
// playground as a person uses it (headless Chromium, 1366 × 768). With one worker the page's own
// run trains (the Train button, every setting at its default but the method); with n ≥ 2 the
// compare section trains n runs of the method, one worker each, while the page's own worker
// watches the pretrained agent it autoplays. After a warm-up, every worker's cumulative env steps
// and updates (its STATS events) are read at the start and the end of a timed window, and the
// page's frames per second are the requestAnimationFrame callbacks in that window. The in-page
// learner's rate for the method's learner (`benchLearn` on a page's main thread) is measured in
// the same round, so one worker's updates/s is reported as a ratio of it. Every run is given more
// episodes than the window can train. Three rounds; the medians of their rates and ratios.
// Prints one JSON object (and writes it to the output file when given).
// Usage: node tests/bench/workers.mjs [seconds] [method] [output file]
import { writeFileSync } from "node:fs";
import { cpus } from "node:os";
import { inFacadePage, startBrowser, startServer } from "../e2e/harness.mjs";
import { workerLimit } from "../../www/compare.js";
import { machine } from "./machine.mjs";
import { median } from "./median.mjs";

const seconds = Number(process.argv[2] ?? 20);
const method = process.argv[3] ?? "sensor";
const output = process.argv[4];
if (!(seconds > 0) || !/^[a-z0-9-]+$/.test(method)) {
  console.error("usage: node tests/bench/workers.mjs [seconds > 0] [method] [output file]");
  process.exit(2);
}
const WARM_UP_MS = 8_000; // the replay's warm-up steps and the JIT, before the window opens
const ROUNDS = 3;
const VIEWPORT = { width: 1366, height: 768 };
const EPISODES = 100_000; // more than any window trains, so no run finishes inside it
// The in-page learner of each method's backbone, as `benchLearn` names its rates.
const LEARNER = { sensor: "ddpg_updates_per_s", bootstrap: "ddpg_updates_per_s", multistage: "ddpg_updates_per_s",
  ensemble: "ensemble5_updates_per_s", laps: "laps_td3_updates_per_s", cnn: "cnn_updates_per_s" };
if (!LEARNER[method]) {
  console.error(`no in-page learner rate for method ${method}: one of ${Object.keys(LEARNER).join(", ")}`);
  process.exit(2);
}

/** Records every worker's latest STATS event and counts animation frames (from page load on). */
function hooks() {
  window.benchStats = [];
  const Original = window.Worker;
  window.Worker = class extends Original {
    constructor(...args) {
      super(...args);
      const slot = window.benchStats.push(null) - 1;
      this.addEventListener("message", (event) => {
        if (event.data?.type === "stats") window.benchStats[slot] = { ...event.data, at: performance.now() };
      });
    }
  };
  window.benchFrames = 0;
  const tick = () => {
    window.benchFrames++;
    requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
}

/** What the page's training workers have done so far: [{ steps, updates, at }] and the frame count. */
const reading = (page) => page.evaluate(() => ({
  frames: window.benchFrames, at: performance.now(),
  workers: window.benchStats.map((s) => s && s.training ? { steps: s.steps, updates: s.updates, at: s.at } : null),
}));

/** Trains `n` workers of `method` for the window and returns their rates and the page's frames/s. */
async function scaling(browser, server, n) {
  const page = await browser.newPage();
  try {
    await page.setViewportSize(VIEWPORT);
    await page.addInitScript(hooks);
    const runs = Array.from({ length: n }, (_, i) => `${method}:${i}`).join(",");
    await page.goto(`${server.url}#method=${method}&episodes=${EPISODES}${n >= 2 ? `&compare=${runs}` : ""}`);
    await page.waitForSelector(".er-root[data-ready=track]", { timeout: 30_000 });
    await page.click(n >= 2 ? "[data-action=compare-start]" : "[data-action=play]");
    await page.waitForTimeout(WARM_UP_MS);
    const start = await reading(page);
    await page.waitForTimeout(seconds * 1000);
    const end = await reading(page);
    const rates = end.workers.map((e, i) => {
      const s = start.workers[i];
      if (!e || !s || e.at <= s.at) return null;
      const dt = (e.at - s.at) / 1000;
      return { steps_per_s: (e.steps - s.steps) / dt, updates_per_s: (e.updates - s.updates) / dt };
    }).filter(Boolean);
    if (rates.length !== n) throw new Error(`${n} workers should train, ${rates.length} reported through the window`);
    const sum = (key) => rates.reduce((t, r) => t + r[key], 0);
    return {
      workers: n,
      steps_per_s: Math.round(sum("steps_per_s")),
      updates_per_s: Math.round(sum("updates_per_s")),
      per_worker_updates_per_s: rates.map((r) => Math.round(r.updates_per_s)),
      page_frames_per_s: Math.round((10 * (end.frames - start.frames)) / ((end.at - start.at) / 1000)) / 10,
    };
  } finally {
    await page.close();
  }
}

const round3 = (x) => Math.round(1000 * x) / 1000;

const server = await startServer();
const browser = await startBrowser();
try {
  const learner = LEARNER[method];
  const inPageRate = () => inFacadePage(browser, server, (wasm, { seconds }) => ({
    learn: JSON.parse(wasm.benchLearn(seconds)),
    constants: JSON.parse(wasm.catalogue()).constants,
    chrome: navigator.userAgent.match(/Chrome\/[\d.]+/)?.[0],
  }), { seconds: 4 });
  // Rounds of: the in-page learner, then 1, 2, … workers (up to as many as the compare section
  // trains on this machine, compare.js), so that a drift in the machine's speed touches each alike;
  // every ratio is taken within its round, and the medians over the rounds are reported.
  const first = await inPageRate();
  const most = workerLimit(first.constants, cpus().length);
  const rounds = [];
  for (let r = 0; r < ROUNDS; r++) {
    const inPage = r === 0 ? first : await inPageRate();
    const rows = [];
    for (let n = 1; n <= most; n++) rows.push(await scaling(browser, server, n));
    rounds.push({ in_page_updates_per_s: Math.round(inPage.learn[learner]), rows });
    console.error(JSON.stringify(rounds.at(-1)));
  }
  const rows = Array.from({ length: most }, (_, i) => {
    const of = (key) => rounds.map((r) => r.rows[i][key]);
    return {
      workers: i + 1,
      steps_per_s: median(of("steps_per_s")),
      updates_per_s: median(of("updates_per_s")),
      page_frames_per_s: median(of("page_frames_per_s")),
      steps_vs_one_worker: round3(median(rounds.map((r) => r.rows[i].steps_per_s / r.rows[0].steps_per_s))),
    };
  });
  const result = {
    method,
    window_s: seconds,
    rounds: ROUNDS,
    in_page_learner: { name: learner, updates_per_s: median(rounds.map((r) => r.in_page_updates_per_s)) },
    one_worker_vs_in_page: round3(median(rounds.map((r) => r.rows[0].updates_per_s / r.in_page_updates_per_s))),
    rows,
    runs: rounds,
    machine: { ...machine(), browser: first.chrome },
  };
  const line = JSON.stringify(result, null, 2);
  console.log(line);
  if (output) writeFileSync(output, `${line}\n`);
  if (browser.errors.length) throw new Error(browser.errors.join("\n"));
} finally {
  await browser.close();
  server.close();
}
