// `make bench-table`: the README's performance table in one run. Natively (`racer bench`), in
// wasm on node (the nodejs build of `make bench-wasm`) and in headless Chromium (the page's
// build), `rounds` times in turn, so that a drift in the machine's speed touches every column
// alike; prints each round's raw numbers as JSON lines, then the median table in Markdown with
// the wasm / native ratios of the medians.
// Usage: node tests/bench/table.mjs <racer binary> <nodejs pkg dir> [seconds] [rounds]
import { execFileSync } from "node:child_process";
import { createRequire } from "node:module";
import path from "node:path";
import { inFacadePage, startBrowser, startServer } from "../e2e/harness.mjs";

const [racer, pkgDir, secondsArg, roundsArg] = process.argv.slice(2);
if (!racer || !pkgDir) {
  console.error("usage: node tests/bench/table.mjs <racer binary> <nodejs pkg dir> [seconds] [rounds]");
  process.exit(2);
}
const seconds = Number(secondsArg ?? 3);
const rounds = Number(roundsArg ?? 3);
const wasm = createRequire(import.meta.url)(path.resolve(pkgDir, "ensemble_racer.js"));

const ROWS = [
  ["env steps/s, sensors only", "env_sensor_steps_per_s", 0],
  ["env steps/s, 96×96 observation", "env_pixel_steps_per_s", 0],
  ["reset, ms", "reset_ms", 3],
  ["DDPG updates/s, batch 64", "ddpg_updates_per_s", 0],
  ["5-member ensemble updates/s", "ensemble5_updates_per_s", 0],
  ["laps TD3 updates/s, batch 128", "laps_td3_updates_per_s", 0],
  ["CNN updates/s, batch 64", "cnn_updates_per_s", 2],
];

const native = () => ({
  ...JSON.parse(execFileSync(racer, ["bench", "env", "--json", "--seconds", String(seconds)], { encoding: "utf8" })),
  ...JSON.parse(execFileSync(racer, ["bench", "learn", "--json", "--seconds", String(seconds)], { encoding: "utf8" })),
});
const node = () => ({ ...JSON.parse(wasm.benchEnv(seconds)), ...JSON.parse(wasm.benchLearn(seconds)) });

const server = await startServer();
const browser = await startBrowser();
const runs = { native: [], node: [], chromium: [] };
try {
  const chromium = () => inFacadePage(browser, server, (w, s) => ({ ...JSON.parse(w.benchEnv(s)), ...JSON.parse(w.benchLearn(s)) }), seconds);
  for (let r = 0; r < rounds; r++) {
    for (const [name, run] of [["native", native], ["node", node], ["chromium", chromium]]) {
      const result = await run();
      runs[name].push(result);
      console.log(JSON.stringify({ round: r, where: name, ...result }));
    }
  }
  if (browser.errors.length) throw new Error(browser.errors.join("\n"));
} finally {
  await browser.close();
  server.close();
}

const median = (xs) => {
  const s = [...xs].sort((a, b) => a - b);
  return s.length % 2 ? s[(s.length - 1) / 2] : (s[s.length / 2 - 1] + s[s.length / 2]) / 2;
};
const fmt = (x, digits) => x.toLocaleString("en-US", { minimumFractionDigits: digits, maximumFractionDigits: digits });
console.log(`\n| metric | native | node | Chromium | node / native | Chromium / native |`);
console.log(`| --- | --- | --- | --- | --- | --- |`);
for (const [label, key, digits] of ROWS) {
  const [n, w, c] = ["native", "node", "chromium"].map((where) => median(runs[where].map((r) => r[key])));
  // For a time (reset) the ratio is native / wasm, so that above 1 always means wasm is faster.
  const ratio = (x) => (key === "reset_ms" ? n / x : x / n).toFixed(2);
  console.log(`| ${label} | ${fmt(n, digits)} | ${fmt(w, digits)} | ${fmt(c, digits)} | ${ratio(w)} | ${ratio(c)} |`);
}
console.log(`\nmedians of ${rounds} rounds of ${seconds} s per measurement`);
