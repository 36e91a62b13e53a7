// The npm package as a teacher installs it: `make package` built pkg/; here it is packed, the
// tarball installed into fresh folders, and every example of its README (pkg-config/README.md)
// run verbatim: a static page with an import map, Vite, webpack, Rollup (each served and loaded
// in Chromium, where the playground, styled by its stylesheet, must train an episode with no
// console error), Node, and a TypeScript check of the types.
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { mkdirSync, mkdtempSync, readFileSync, readdirSync, rmSync, statSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join } from "node:path";
import { gzipSync } from "node:zlib";
import { after, before, test } from "node:test";
import { ROOT, startBrowser, startServer } from "../e2e/harness.mjs";

const BIN = join(ROOT, "node_modules", ".bin");
const work = mkdtempSync(join(tmpdir(), "racer-package-"));
let tarball;
let browser;

/** The README's examples: per `### ` section, its files (`file: …` on a block's first line) and
 *  its shell lines. */
function examples() {
  const text = readFileSync(join(ROOT, "pkg-config", "README.md"), "utf8");
  const sections = {};
  for (const part of text.split(/^### /m).slice(1)) {
    const title = part.slice(0, part.indexOf("\n")).trim();
    const files = {};
    const shell = [];
    for (const [, lang, body] of part.matchAll(/```(\w+)\n([\s\S]*?)```/g)) {
      const name = /^(?:\/\/|<!--) file: (\S+)/.exec(body)?.[1];
      if (name) files[name] = body.slice(body.indexOf("\n") + 1);
      else if (lang === "sh") shell.push(...body.trim().split("\n"));
    }
    sections[title] = { files, shell };
  }
  return sections;
}

/** A fresh project folder with the tarball installed and the section's files written; runs the
 *  section's shell lines (its `npm install ensemble-racer` is the tarball's install). */
function project(name, section) {
  const dir = join(work, name);
  mkdirSync(dir, { recursive: true });
  writeFileSync(join(dir, "package.json"), JSON.stringify({ name: `try-${name}`, private: true, type: "module" }));
  for (const [file, body] of Object.entries(section.files)) {
    mkdirSync(dirname(join(dir, file)), { recursive: true });
    writeFileSync(join(dir, file), body);
  }
  const env = { ...process.env, PATH: `${BIN}:${process.env.PATH}` };
  for (const line of section.shell) {
    // The package from its tarball; the tools from npm's cache (the repository installed them).
    const command = line
      .replace(/^npm install /, "npm install --no-audit --no-fund --prefer-offline ")
      .replace(/ ensemble-racer$/, ` ${tarball}`);
    execFileSync("bash", ["-euc", command], { cwd: dir, env, stdio: ["ignore", "pipe", "inherit"] });
  }
  return dir;
}

/** Serves `dir`, opens it in Chromium, presses Train and waits for one finished episode. */
async function trainsAnEpisodeIn(dir, label) {
  const server = await startServer(dir);
  const page = await browser.newPage();
  try {
    await page.goto(server.url);
    await page.waitForSelector("[data-action=play]", { timeout: 30_000 });
    // The playground's stylesheet reached the page, however the example brought it in.
    const styled = await page.evaluate(() => [...document.styleSheets]
      .some((sheet) => [...sheet.cssRules].some((rule) => rule.selectorText?.startsWith(".er-root"))));
    assert.ok(styled, `${label}: no rule of style.css on the page`);
    await page.waitForFunction(() => window.racer?.store, null, { timeout: 30_000 });
    await page.evaluate(() => window.racer.store.set({ sim: "max", episodes: 2 }));
    await page.click("[data-action=play]");
    await page.waitForFunction(() =>
      Number(document.querySelector("[data-out=episodes]")?.dataset.episodes) >= 1, null, { timeout: 60_000 });
    // The pretrained laps agent came from the agents folder the example set up.
    const options = await page.$$eval("select[data-key=agent] option", (os) => os.map((o) => o.value));
    assert.ok(options.includes("pretrained-laps"), `${label}: ${options}`);
    assert.deepEqual(browser.errors.filter((e) => !e.includes("/favicon.ico")), [], label);
  } finally {
    await page.close();
    server.close();
    browser.errors.length = 0;
  }
}

before(async () => {
  const out = execFileSync("npm", ["pack", join(ROOT, "pkg"), "--pack-destination", work, "--json"], { encoding: "utf8" });
  const [info] = JSON.parse(out);
  tarball = join(work, info.filename);
  const wasm = readFileSync(join(ROOT, "pkg", "pkg", "ensemble_racer_bg.wasm"));
  console.log(`package: ${info.filename}, ${(statSync(tarball).size / 1024).toFixed(0)} KB packed, ` +
    `${(info.unpackedSize / 1024).toFixed(0)} KB unpacked, ${info.entryCount} files; ` +
    `.wasm ${(wasm.length / 1024).toFixed(0)} KB, ${(gzipSync(wasm, { level: 9 }).length / 1024).toFixed(0)} KB gzipped`);
  browser = await startBrowser();
});

after(async () => {
  await browser?.close();
  rmSync(work, { recursive: true, force: true });
});

test("the package holds what its exports and README name, and its metadata is complete", () => {
  const pkg = JSON.parse(readFileSync(join(ROOT, "pkg", "package.json"), "utf8"));
  assert.equal(pkg.license, "MIT");
  assert.ok(pkg.engines?.node, "engines");
  assert.ok(!JSON.stringify(pkg).includes("example.invalid"), "no placeholder");
  assert.ok(pkg.sideEffects.includes("./style.css"), "style.css is a side effect");
  const targets = (v) => (typeof v === "string" ? [v] : Object.values(v).flatMap(targets));
  for (const target of targets(pkg.exports).filter((t) => !t.includes("*"))) {
    statSync(join(ROOT, "pkg", target));
  }
  for (const file of pkg.files) statSync(join(ROOT, "pkg", file));
  for (const file of ["LICENSE", "README.md", "playground.d.ts", "worker.js", "agents/index.json"]) {
    assert.ok(pkg.files.includes(file), file);
  }
  // Every module the playground imports is in the package.
  const shipped = new Set(readdirSync(join(ROOT, "pkg")));
  for (const file of pkg.files.filter((f) => f.endsWith(".js") && !f.includes("/"))) {
    const source = readFileSync(join(ROOT, "pkg", file), "utf8");
    for (const [, dep] of source.matchAll(/from "\.\/([\w.-]+\.js)"/g)) assert.ok(shipped.has(dep), `${file} imports ${dep}`);
  }
});

test("a static page with an import map, as the README writes it", async () => {
  const dir = project("static", examples()["A static page with an import map"]);
  await trainsAnEpisodeIn(dir, "import map");
});

test("a Vite build, as the README writes it, emits the worker and the wasm and trains", async () => {
  const dir = project("vite", examples()["Vite"]);
  const assets = readdirSync(join(dir, "dist", "assets"));
  assert.ok(assets.some((f) => f.endsWith(".wasm")), `no .wasm in ${assets}`);
  assert.ok(assets.some((f) => /worker.*\.js$/.test(f)), `no worker in ${assets}`);
  await trainsAnEpisodeIn(join(dir, "dist"), "vite");
});

test("a webpack 5 build, as the README writes it, emits the worker and the wasm and trains", async () => {
  const dir = project("webpack", examples()["webpack 5"]);
  const emitted = readdirSync(join(dir, "dist"));
  assert.ok(emitted.some((f) => f.endsWith(".wasm")), `no .wasm in ${emitted}`);
  await trainsAnEpisodeIn(join(dir, "dist"), "webpack");
});

test("a Rollup 4 build, as the README writes it, bundles the worker with its wasm glue and trains", async () => {
  const dir = project("rollup", examples()["Rollup 4"]);
  const emitted = readdirSync(join(dir, "dist"));
  const worker = emitted.find((f) => /^worker.*\.js$/.test(f));
  assert.ok(worker, `no worker chunk in ${emitted}`);
  // Bundled, not copied: the chunk holds the glue instead of importing the package's pkg/.
  const source = readFileSync(join(dir, "dist", worker), "utf8");
  assert.ok(!source.includes("./pkg/ensemble_racer.js"), "the worker chunk imports the package's glue");
  assert.match(source, /new URL\(["']ensemble_racer_bg\.wasm["'], import\.meta\.url\)/, "the glue's .wasm URL");
  assert.ok(emitted.includes("ensemble_racer_bg.wasm"), `no .wasm beside the worker chunk in ${emitted}`);
  assert.ok(readFileSync(join(dir, "dist", "main.js"), "utf8").includes(`"${worker}"`), "main.js starts the worker chunk");
  await trainsAnEpisodeIn(join(dir, "dist"), "rollup");
});

test("the facade in Node, as the README writes it, trains an episode", () => {
  const section = examples()["Node"];
  const dir = project("node", { ...section, shell: section.shell.filter((l) => !l.startsWith("node ")) });
  const out = execFileSync("node", ["episode.mjs"], { cwd: dir, encoding: "utf8" });
  const result = JSON.parse(out.trim());
  assert.equal(result.episodes, 1);
  assert.ok(result.steps > 0);
});

test("TypeScript finds the types of mountPlayground, its options and the facade's JSON", () => {
  const dir = project("ts", { files: {}, shell: ["npm install ensemble-racer"] });
  writeFileSync(join(dir, "main.ts"), `
import { mountPlayground, type MountOptions, type TrainConfig } from "ensemble-racer";
import { WasmTrainer } from "ensemble-racer/facade";
const options: MountOptions = { state: "#seed=3", agents: null, autoplay: false };
const racer = mountPlayground(document.body, options);
racer.store?.set({ speedCap: 35 });
const config: Partial<TrainConfig> = { method: "laps", episodes: 1 };
const trainer: WasmTrainer = new WasmTrainer(JSON.stringify(config));
const done: number = trainer.episodesDone;
racer.destroy();
console.log(done);
`);
  writeFileSync(join(dir, "bad.ts"), `
import { mountPlayground } from "ensemble-racer";
mountPlayground(document.body, { autoplay: "yes" });
`);
  const tsc = (file, resolution) => execFileSync(join(BIN, "tsc"), ["--noEmit", "--strict", "--target", "es2022",
    "--module", resolution === "bundler" ? "esnext" : "node16", "--moduleResolution", resolution, "--lib", "esnext,dom", file],
  { cwd: dir, encoding: "utf8" });
  for (const resolution of ["bundler", "node16"]) tsc("main.ts", resolution);
  // A wrong option type is an error: the options are typed, not `any`.
  assert.throws(() => tsc("bad.ts", "bundler"), (err) => /TS2322/.test(err.stdout) && /boolean/.test(err.stdout));
});

test("what the package ships is what the page serves (no stale copy)", () => {
  const same = (a, b) => assert.deepEqual(readFileSync(join(ROOT, "pkg", a)), readFileSync(join(ROOT, "www", b)), a);
  same("pkg/ensemble_racer_bg.wasm", "pkg/ensemble_racer_bg.wasm");
  same("playground.js", "playground.js");
  same("agents/laps.json", "agents/laps.json");
});
