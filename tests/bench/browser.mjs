// `make bench-browser`: `racer bench learn` inside wasm in headless Chromium (the playground's own
// build in www/pkg, on a page's main thread), as one JSON line per run.
// Usage: node tests/bench/browser.mjs [seconds] [runs]
import { startBrowser, startServer } from "../e2e/harness.mjs";

const seconds = Number(process.argv[2] ?? 4);
const runs = Number(process.argv[3] ?? 1);
if (!(seconds > 0) || !(Number.isInteger(runs) && runs > 0)) {
  console.error("usage: node tests/bench/browser.mjs [seconds > 0] [runs ≥ 1]");
  process.exit(2);
}

const server = await startServer();
const browser = await startBrowser();
try {
  const page = await browser.newPage();
  // Any same-origin page will do; the directory listing loads no script of its own.
  await page.goto(`${server.url}agents/`);
  const version = await page.evaluate(() => navigator.userAgent);
  for (let r = 0; r < runs; r++) {
    const line = await page.evaluate(async (seconds) => {
      const wasm = await import("/pkg/ensemble_racer.js");
      await wasm.default();
      return wasm.benchLearn(seconds);
    }, seconds);
    console.log(JSON.stringify({ ...JSON.parse(line), browser: version.match(/Chrome\/[\d.]+/)?.[0] }));
  }
  // The listing page's favicon request is the browser's own, not the benchmark's.
  const errors = browser.errors.filter((e) => !e.includes("/favicon.ico"));
  if (errors.length) throw new Error(errors.join("\n"));
} finally {
  await browser.close();
  server.close();
}
