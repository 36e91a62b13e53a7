// `make bench-browser`: the `racer bench` numbers inside wasm in headless Chromium (the
// playground's own build in www/pkg, on a page's main thread), one JSON line per run, each
// naming the machine.
// Usage: node tests/bench/browser.mjs [seconds] [runs] [all|env|learn]
import { inFacadePage, startBrowser, startServer } from "../e2e/harness.mjs";
import { machine } from "./machine.mjs";

const seconds = Number(process.argv[2] ?? 4);
const runs = Number(process.argv[3] ?? 1);
const what = process.argv[4] ?? "all";
if (!(seconds > 0) || !(Number.isInteger(runs) && runs > 0) || !["all", "env", "learn"].includes(what)) {
  console.error("usage: node tests/bench/browser.mjs [seconds > 0] [runs ≥ 1] [all|env|learn]");
  process.exit(2);
}

const server = await startServer();
const browser = await startBrowser();
try {
  for (let r = 0; r < runs; r++) {
    const result = await inFacadePage(browser, server, (wasm, { seconds, what }) => ({
      ...(what === "learn" ? {} : JSON.parse(wasm.benchEnv(seconds))),
      ...(what === "env" ? {} : JSON.parse(wasm.benchLearn(seconds))),
      chrome: navigator.userAgent.match(/Chrome\/[\d.]+/)?.[0],
    }), { seconds, what });
    const { chrome, ...rates } = result;
    console.log(JSON.stringify({ ...rates, machine: { ...machine(), browser: chrome } }));
  }
  if (browser.errors.length) throw new Error(browser.errors.join("\n"));
} finally {
  await browser.close();
  server.close();
}
