// What every browser test needs: the static server `make serve` uses (on a free port) and Debian's
// headless Chromium driven by playwright-core, with every console error and page error recorded.
import { execFileSync, spawn } from "node:child_process";
import { mkdirSync, mkdtempSync, readFileSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";
import { after, before } from "node:test";
import { chromium } from "playwright-core";

export const ROOT = join(dirname(fileURLToPath(import.meta.url)), "..", "..");
export const SCREENSHOTS = join(ROOT, "target", "e2e");
const CHROMIUM = process.env.CHROMIUM ?? "/usr/bin/chromium";
const CHROMIUM_FLAGS = [
  "--headless",
  "--no-sandbox",
  "--disable-gpu",
  "--disable-background-networking",
  "--disable-component-update",
  "--disable-sync",
  "--no-first-run",
  "--disable-quic",
];

/**
 * Serves `directory` (default www/) with python's http.server on a port the OS picks; resolves
 * to { url, close }.
 */
export function startServer(directory = join(ROOT, "www")) {
  const server = spawn("python3", ["-u", "-m", "http.server", "0", "--bind", "127.0.0.1",
    "--directory", directory], { stdio: ["ignore", "pipe", "pipe"] });
  return new Promise((resolve, reject) => {
    let out = "";
    const timer = setTimeout(() => fail(new Error(`http.server did not start: ${out}`)), 10_000);
    function fail(err) {
      clearTimeout(timer);
      server.kill();
      reject(err);
    }
    server.on("error", fail);
    server.on("exit", (code) => fail(new Error(`http.server exited (${code}): ${out}`)));
    server.stdout.on("data", (chunk) => {
      out += chunk;
      const port = /port (\d+)/.exec(out)?.[1];
      if (!port) return;
      clearTimeout(timer);
      server.removeAllListeners("exit");
      resolve({
        url: `http://127.0.0.1:${port}/`,
        close: () => server.kill(),
      });
    });
    server.stderr.on("data", (chunk) => { out += chunk; });
  });
}

/**
 * Launches Chromium with a fresh profile; resolves to { context, newPage, errors, close }.
 * `errors` collects console errors, uncaught page errors and failed requests of every page.
 */
export async function startBrowser() {
  const profile = mkdtempSync(join(tmpdir(), "racer-e2e-"));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    args: CHROMIUM_FLAGS,
    viewport: { width: 1280, height: 800 },
  });
  const errors = [];
  context.on("page", (page) => {
    page.on("console", (msg) => {
      if (msg.type() === "error") errors.push(`console: ${msg.text()} (${msg.location().url})`);
    });
    page.on("pageerror", (err) => errors.push(`page error: ${err.message}`));
    page.on("requestfailed", (req) => errors.push(`request failed: ${req.url()}`));
  });
  return {
    errors,
    newPage: () => context.newPage(),
    close: async () => {
      await context.close();
      rmSync(profile, { recursive: true, force: true });
    },
  };
}

/**
 * Opens a page of the server that runs no script of its own (the agents/ directory listing),
 * loads the wasm facade in it and returns `body(facade, arg)` as evaluated there. `body` must
 * be self-contained: it is sent to the page as source text.
 */
export async function inFacadePage(browser, server, body, arg) {
  const page = await browser.newPage();
  try {
    await page.goto(`${server.url}agents/`);
    return await page.evaluate(async ({ src, arg }) => {
      const wasm = await import("/pkg/ensemble_racer.js");
      await wasm.default();
      return (0, eval)(`(${src})`)(wasm, arg);
    }, { src: body.toString(), arg });
  } finally {
    await page.close();
    // The listing's favicon request (a 404) is the browser's own, not the page's: dropped, so
    // the shared error list stays meaningful for whatever runs next.
    const errors = browser.errors;
    errors.splice(0, errors.length, ...errors.filter((e) => !e.includes("/favicon.ico")));
  }
}

/** Saves a screenshot of `page` as target/e2e/<name>.png and returns its path. */
export async function screenshot(page, name) {
  mkdirSync(SCREENSHOTS, { recursive: true });
  const path = join(SCREENSHOTS, `${name}.png`);
  await page.screenshot({ path, fullPage: true });
  return path;
}

/**
 * Counts canvas pixels near each named RGB colour ({ name: [r, g, b] }), within `tolerance` per
 * channel. Runs in the page, so only the counts cross back.
 */
export function countColours(page, selector, colours, tolerance) {
  return page.evaluate(({ selector, colours, tolerance }) => {
    const canvas = document.querySelector(selector);
    const data = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height).data;
    const counts = Object.fromEntries(Object.keys(colours).map((k) => [k, 0]));
    for (let i = 0; i < data.length; i += 4) {
      for (const [name, [r, g, b]] of Object.entries(colours)) {
        if (Math.abs(data[i] - r) <= tolerance && Math.abs(data[i + 1] - g) <= tolerance &&
            Math.abs(data[i + 2] - b) <= tolerance) counts[name]++;
      }
    }
    return { counts, total: data.length / 4 };
  }, { selector, colours, tolerance });
}

/**
 * Starts the server and the browser before a test file's tests and closes both after them;
 * returns an object whose `server` and `browser` are set once `before` has run.
 */
export function useServerAndBrowser() {
  const ctx = { server: undefined, browser: undefined };
  before(async () => {
    ctx.server = await startServer();
    ctx.browser = await startBrowser();
  });
  after(async () => {
    await ctx.browser?.close();
    ctx.server?.close();
  });
  return ctx;
}

/** Empties the run store of `ctx`'s browser (www/persist.js), so that no page restores a run an earlier test kept. */
export async function forgetSavedRuns(ctx) {
  await inFacadePage(ctx.browser, ctx.server, async () => (await import("/persist.js")).forgetSavedRuns());
}

/**
 * Opens the playground at `hash` (at `viewport` if given) in `ctx`'s browser; resolves once its
 * track is drawn. It starts without a saved run unless `keepRuns` (the tests of www/persist.js).
 */
export async function openPlayground(ctx, hash, viewport, { keepRuns = false } = {}) {
  if (!keepRuns) await forgetSavedRuns(ctx);
  const page = await ctx.browser.newPage();
  if (viewport) await page.setViewportSize(viewport);
  await page.goto(`${ctx.server.url}${hash}`);
  await page.waitForSelector(".er-root[data-ready=track]", { timeout: 20_000 });
  return page;
}

/** The wasm facade of www/pkg, initialised on node from the .wasm file's bytes. */
export async function loadFacade() {
  const wasm = await import(join(ROOT, "www", "pkg", "ensemble_racer.js"));
  wasm.initSync({ module: readFileSync(join(ROOT, "www", "pkg", "ensemble_racer_bg.wasm")) });
  return wasm;
}

/** A small deterministic generator (xorshift) of numbers in [0, 1), so a failure can be replayed. */
export function rng(seed) {
  let s = seed >>> 0 || 1;
  return () => {
    s ^= s << 13;
    s ^= s >>> 17;
    s ^= s << 5;
    return (s >>> 0) / 2 ** 32;
  };
}

/**
 * Runs the native `racer` CLI (the debug build `cargo test` makes; built here if it is missing
 * or stale) with `args` and returns its standard output.
 */
export function nativeRacer(args) {
  execFileSync("cargo", ["build", "--quiet", "--bin", "racer"], { cwd: ROOT, stdio: ["ignore", "ignore", "inherit"] });
  return execFileSync(join(ROOT, "target", "debug", "racer"), args, { cwd: ROOT, encoding: "utf8" });
}
