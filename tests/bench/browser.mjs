// `make bench-browser`: the `racer bench` numbers inside wasm in headless Chromium (the
// playground's own build in www/pkg, on a page's main thread), one JSON line per run.
// Usage: node tests/bench/browser.mjs [seconds] [runs] [all|env|learn]
import { startBrowser, startServer } from "../e2e/harness.mjs";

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
  const page = await browser.newPage();
  // Any same-origin page will do; the directory listing loads no script of its own.
  await page.goto(`${server.url}agents/`);
  const chrome = (await page.evaluate(() => navigator.userAgent)).match(/Chrome\/[\d.]+/)?.[0];
  for (let r = 0; r < runs; r++) {
    const result = await page.evaluate(async ({ seconds, what }) => {
      const wasm = await import("/pkg/ensemble_racer.js");
      await wasm.default();
      return {
        ...(what === "learn" ? {} : JSON.parse(wasm.benchEnv(seconds))),
        ...(what === "env" ? {} : JSON.parse(wasm.benchLearn(seconds))),
      };
    }, { seconds, what });
    console.log(JSON.stringify({ ...result, browser: chrome }));
  }
  // The listing page's favicon request is the browser's own, not the benchmark's.
  const errors = browser.errors.filter((e) => !e.includes("/favicon.ico"));
  if (errors.length) throw new Error(errors.join("\n"));
} finally {
  await browser.close();
  server.close();
}
