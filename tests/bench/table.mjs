// `make bench-table`: the README's performance table in one run. Natively (`racer bench`), in
// wasm on node (the nodejs build of `make bench-wasm`) and in headless Chromium (the page's
// build), `rounds` times in turn, so that a drift in the machine's speed touches every column
// alike; prints each round's raw numbers as JSON lines, then the median table in Markdown with
// the wasm / native ratios of the medians. Every row is a rate, so a ratio above 1 always means
// faster than native. With an output file, the rounds, the machine and the table go there as one
// JSON object (`make bench-table` keeps it in docs/bench/, where the README's table comes from).
// Usage: node tests/bench/table.mjs <racer binary> <nodejs pkg dir> [seconds] [rounds] [output file]
import { execFileSync } from "node:child_process";
import { readFileSync, writeFileSync } from "node:fs";
import { gzipSync } from "node:zlib";
import { createRequire } from "node:module";
import path from "node:path";
import { inFacadePage, startBrowser, startServer } from "../e2e/harness.mjs";
import { machine } from "./machine.mjs";
import { median } from "./median.mjs";

const [racer, pkgDir, secondsArg, roundsArg, output] = process.argv.slice(2);
if (!racer || !pkgDir) {
  console.error("usage: node tests/bench/table.mjs <racer binary> <nodejs pkg dir> [seconds] [rounds] [output file]");
  process.exit(2);
}
const seconds = Number(secondsArg ?? 3);
const rounds = Number(roundsArg ?? 3);
const wasm = createRequire(import.meta.url)(path.resolve(pkgDir, "ensemble_racer.js"));

const ROWS = [
  ["env steps/s, sensors only", "env_sensor_steps_per_s", 0],
  ["env steps/s, 96×96 observation", "env_pixel_steps_per_s", 0],
  ["resets/s", "resets_per_s", 0],
  ["DDPG updates/s, batch 64", "ddpg_updates_per_s", 0],
  ["5-member ensemble updates/s", "ensemble5_updates_per_s", 0],
  ["laps TD3 updates/s, batch 128", "laps_td3_updates_per_s", 0],
  ["CNN updates/s, batch 64", "cnn_updates_per_s", 2],
];

// The benches time a reset in ms; the table shows its rate, like every other row.
const withRates = (r) => ({ ...r, resets_per_s: 1000 / r.reset_ms });
const native = () => withRates({
  ...JSON.parse(execFileSync(racer, ["bench", "env", "--json", "--seconds", String(seconds)], { encoding: "utf8" })),
  ...JSON.parse(execFileSync(racer, ["bench", "learn", "--json", "--seconds", String(seconds)], { encoding: "utf8" })),
});
const node = () => withRates({ ...JSON.parse(wasm.benchEnv(seconds)), ...JSON.parse(wasm.benchLearn(seconds)) });

const server = await startServer();
const browser = await startBrowser();
const runs = { native: [], node: [], chromium: [] };
try {
  const chromium = async () => withRates(await inFacadePage(browser, server, (w, s) => ({
    ...JSON.parse(w.benchEnv(s)), ...JSON.parse(w.benchLearn(s)), browser: navigator.userAgent.match(/Chrome\/[\d.]+/)?.[0] ?? "?",
  }), seconds));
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

const fmt = (x, digits) => x.toLocaleString("en-US", { minimumFractionDigits: digits, maximumFractionDigits: digits });
const table = [`| metric | native | node | Chromium | node / native | Chromium / native |`, `| --- | --- | --- | --- | --- | --- |`];
const medians = {};
for (const [label, key, digits] of ROWS) {
  const [n, w, c] = ["native", "node", "chromium"].map((where) => median(runs[where].map((r) => r[key])));
  medians[key] = { native: n, node: w, chromium: c };
  table.push(`| ${label} | ${fmt(n, digits)} | ${fmt(w, digits)} | ${fmt(c, digits)} | ${(w / n).toFixed(2)} | ${(c / n).toFixed(2)} |`);
}
const caption = `medians of ${rounds} rounds of ${seconds} s per measurement`;
console.log(`\n${table.join("\n")}\n\n${caption}`);
// What the page loads beside these speeds: its .wasm and the pretrained actor it watches first,
// as built and as gzip (level 6, as a static server compresses) sends them (`make bench-load`
// measures the whole first load).
const SIZED = [["the page's .wasm", "www/pkg/ensemble_racer_bg.wasm"], ["the laps actor file", "www/agents/laps.actor.json"]];
const sizes = SIZED.map(([label, file]) => {
  const body = readFileSync(new URL(`../../${file}`, import.meta.url));
  return { label, file, bytes: body.length, gzip: gzipSync(body, { level: 6 }).length };
});
for (const s of sizes) console.log(`${s.label} (${s.file}): ${fmt(s.bytes, 0)} bytes, ${fmt(s.gzip, 0)} gzipped`);
if (output) {
  const rows = ROWS.map(([label, key, digits]) => ({ label, key, digits }));
  writeFileSync(output, `${JSON.stringify({ machine: { ...machine(), browser: runs.chromium[0]?.browser }, seconds, rounds, rows, runs, medians, table, sizes }, null, 1)}\n`);
}
