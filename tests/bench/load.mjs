// `make bench-load`: what the page's first load transfers. Opens the playground in headless
// Chromium with a fresh profile, waits until it watches its pretrained agent and the network has
// been quiet for 2 s, and records every response (the page's, its modules', the worker's): its
// bytes as served and gzipped at level 6, as a static server with compression would send it.
// Prints one line per request and the totals; with an output path, writes them there as JSON
// with the machine. Usage: node tests/bench/load.mjs [out.json|-] [site folder, default www/]
import { writeFileSync } from "node:fs";
import { gzipSync } from "node:zlib";
import { startBrowser, startServer } from "../e2e/harness.mjs";
import { machine } from "./machine.mjs";

const out = process.argv[2] === "-" ? undefined : process.argv[2];
const QUIET_MS = 2000;

const server = await startServer(...(process.argv[3] ? [process.argv[3]] : []));
const browser = await startBrowser();
try {
  const page = await browser.newPage();
  const pending = [];
  let last = Date.now();
  page.context().on("response", (response) => {
    last = Date.now();
    pending.push((async () => {
      const body = await response.body().catch(() => Buffer.alloc(0));
      return {
        path: new URL(response.url()).pathname,
        status: response.status(),
        bytes: body.length,
        gzip: gzipSync(body, { level: 6 }).length,
      };
    })());
  });
  await page.goto(server.url);
  // Watching: the worker has loaded the facade and the pretrained agent drives.
  await page.waitForSelector(".er-badge[data-kind=pretrained]", { timeout: 60_000 });
  while (Date.now() - last < QUIET_MS) await new Promise((r) => setTimeout(r, 200));
  const requests = (await Promise.all(pending)).sort((a, b) => b.gzip - a.gzip);
  const total = requests.reduce((t, r) => ({ requests: t.requests + 1, bytes: t.bytes + r.bytes, gzip: t.gzip + r.gzip }),
    { requests: 0, bytes: 0, gzip: 0 });
  const kib = (n) => (n / 1024).toFixed(1).padStart(8);
  for (const r of requests) console.log(`${kib(r.bytes)} KiB ${kib(r.gzip)} KiB gzipped  ${r.status} ${r.path}`);
  console.log(`${kib(total.bytes)} KiB ${kib(total.gzip)} KiB gzipped  ${total.requests} requests`);
  if (browser.errors.length) throw new Error(browser.errors.join("\n"));
  if (out) writeFileSync(out, JSON.stringify({ machine: machine(), total, requests }, null, 2) + "\n");
} finally {
  await browser.close();
  server.close();
}
