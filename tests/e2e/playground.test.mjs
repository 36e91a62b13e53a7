// The playground in headless Chromium: training in the worker moves the counter and the charts,
// the speed cap reaches the worker, the pretrained agent drives most of a lap, settings survive a
// reload through the hash, drawing keeps ≥ 30 FPS while the worker trains flat out, the embed
// mounts and unmounts without a trace, and bad input (numbers out of range, files that are not
// agents) is refused on the page.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { test } from "node:test";
import { ROOT, nativeRacer, openPlayground, screenshot, useServerAndBrowser } from "./harness.mjs";

const ctx = useServerAndBrowser();

const open = (hash, viewport) => openPlayground(ctx, hash, viewport);

const dataOf = (page, name) => page.$eval(`[data-out=${name}]`, (el) => ({ ...el.dataset, text: el.textContent }));

/** Pixels of the charts' moving-average red in `selector`. */
function redPixels(page, selector) {
  return page.$eval(selector, (canvas) => {
    const d = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] > 150 && d[i + 1] < 80 && d[i + 2] < 80) n++;
    return n;
  });
}

test("Train advances the episode counter and the charts within 10 s", async () => {
  const page = await open("#method=sensor&seed=3");
  assert.equal(await redPixels(page, ".er-curves"), 0);
  await page.click("[data-action=play]");
  await page.waitForFunction(() =>
    Number(document.querySelector("[data-out=episodes]").dataset.episodes) >= 3, null, { timeout: 10_000 });
  assert.ok(await redPixels(page, ".er-curves") > 20, "the moving average is drawn");
  await page.waitForSelector("[data-out=rate][data-episodes-per-s]", { timeout: 5_000 });
  const rate = await dataOf(page, "rate");
  console.log(`worker: ${rate.text}`);
  await screenshot(page, "training");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("the badge tells training from the pretrained agent: at once after Train, paused, gone after Reset", async () => {
  // The page opens watching the pretrained laps agent.
  const page = await open("#seed=0&sim=realtime");
  await page.waitForSelector(".er-badge[data-kind=pretrained]");
  await page.click("[data-action=play]");
  // No frame of the pretrained car may stay under the training badge (it did for ~2.5 s).
  await page.waitForSelector(".er-badge[data-kind=live]", { timeout: 500 });
  assert.match(await page.textContent(".er-badge"), /^training live/);
  await page.waitForSelector(".er-badge[data-kind=live]:has-text('stage')", { timeout: 10_000 });
  await page.click("[data-action=play]");
  await page.waitForSelector(".er-badge[data-kind=paused]", { timeout: 5_000 });
  assert.match(await page.textContent(".er-badge"), /^training paused · episode \d+ · stage 1$/);
  await page.click("[data-action=reset]");
  await page.waitForFunction(() => document.querySelector(".er-badge").textContent === "" &&
    document.querySelector("[data-out=episodes]").textContent === "no training yet", null, { timeout: 5_000 });
  assert.equal(await page.textContent("[data-out=rate]"), "");
  assert.equal(await page.textContent("[data-out=telemetry]"), "");
  // Watching while training pauses training, and the page says so.
  await page.click("[data-action=play]");
  await page.waitForSelector(".er-badge[data-kind=live]");
  await page.click("[data-action=watch]");
  await page.waitForSelector("[data-out=episodes]:has-text('training paused while you watch')", { timeout: 5_000 });
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("Step one episode trains one episode and pauses; Save downloads the agent, kept for Watch", async () => {
  const page = await open("#method=sensor&seed=3&sim=max");
  await page.click("[data-action=step]");
  await page.waitForSelector(".er-root[data-running=idle] [data-out=episodes][data-episodes='1']", { timeout: 10_000 });
  await page.click("[data-action=step]");
  await page.waitForSelector(".er-root[data-running=idle] [data-out=episodes][data-episodes='2']", { timeout: 10_000 });
  const [download] = await Promise.all([page.waitForEvent("download"), page.click("[data-action=save]")]);
  const saved = readFileSync(await download.path(), "utf8");
  assert.match(saved, /"format":"ensemble-racer-agent"/);
  await page.waitForSelector("select[data-key=agent] option[value=last-trained]", { state: "attached" });
  // The agent is kept once, with its run in IndexedDB (persist.test.mjs), not in localStorage too.
  assert.equal(await page.evaluate(() => localStorage.getItem("ensemble-racer:agent")), null);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("the page opens on the laps recipe, with no cap and no cap warning", async () => {
  const page = await open("#seed=2");
  assert.equal(await page.inputValue("select[data-key=method]"), "laps");
  assert.equal(await page.isChecked("[data-switch=speedCap]"), false);
  assert.equal(await page.isDisabled("input[data-key=speedCap]"), true);
  assert.equal(await page.$eval("[data-out=cap-warning]", (el) => el.hidden), true);
  assert.equal(await page.$eval("[data-reward=paper]", (el) => el.hidden), true);
  assert.match(await page.textContent("[data-out=progress]"),
    /^r = 1000·\(share of the lap driven this tick\) \+ 1000·\(share of the tiles first visited\) − 0\.1 per tick; −100 for a crash$/);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("moving the speed cap changes the cap the worker reports", async () => {
  const page = await open("#method=bootstrap&sim=realtime");
  await page.click("[data-action=play]");
  await page.waitForSelector("[data-out=cap][data-cap='60']", { timeout: 10_000 });
  await page.$eval("input[data-key=speedCap]", (el) => {
    el.value = "35";
    el.dispatchEvent(new Event("change", { bubbles: true }));
  });
  await page.waitForSelector("[data-out=cap][data-cap='35']", { timeout: 5_000 });
  assert.match(new URL(page.url()).hash, /speedCap=35/);
  // 35 m/s × 20 s = 700 m is shorter than every track: the page says so beside the slider.
  await page.waitForSelector("[data-out=cap-warning]:not([hidden])", { timeout: 5_000 });
  assert.match(await page.textContent("[data-out=cap-warning]"),
    /^35 m\/s × 20 s = 700 m < this track's \d+ m: no lap can be completed$/);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("the page opens watching the pretrained laps agent drive a full lap", async () => {
  // Track 0, 4× speed: the laps agent finishes it in 736 ticks (docs/results.md).
  const page = await open("#seed=0&sim=4x");
  assert.equal(await page.inputValue("select[data-key=agent]"), "pretrained-laps");
  await page.waitForSelector(".er-badge[data-kind=pretrained]");
  await page.waitForFunction(() => {
    const el = document.querySelector("[data-out=visited]");
    return Number(el.dataset.tiles) > 0 && Number(el.dataset.visited) === Number(el.dataset.tiles);
  }, null, { timeout: 40_000 });
  const visited = await dataOf(page, "visited");
  console.log(`pretrained laps agent: ${visited.text}`);
  await screenshot(page, "watch-pretrained");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("the cap status follows a change while the view is frozen (maximum speed, few episodes drawn)", async () => {
  const page = await open("#method=bootstrap&sim=max&drawEvery=1000");
  await page.click("[data-action=play]");
  await page.waitForSelector("[data-out=cap][data-cap='60']", { timeout: 10_000 });
  await page.waitForTimeout(500);
  await page.$eval("input[data-key=speedCap]", (el) => {
    el.value = "35";
    el.dispatchEvent(new Event("change", { bubbles: true }));
  });
  await page.waitForSelector("[data-out=cap][data-cap='35']", { timeout: 5_000 });
  await page.waitForTimeout(1_000);
  assert.equal((await dataOf(page, "cap")).cap, "35", "a stale frame overwrote the cap");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("the pretrained CNN agent can be watched like every other agent", async () => {
  const page = await open("#seed=1&sim=4x");
  await page.selectOption("select[data-key=agent]", "pretrained-cnn");
  await page.click("[data-action=watch]");
  // The page opened watching the laps agent: wait for the CNN's own frames.
  await page.waitForFunction(() => document.querySelector(".er-badge").textContent.includes("CNN") &&
    Number(document.querySelector("[data-out=telemetry]").dataset.steps) > 50, null, { timeout: 30_000 });
  assert.equal(await page.$eval(".er-error", (el) => el.hidden), true);
  assert.equal(await page.$eval(".er-scene", (el) => el.hidden), false, "the agent's view is drawn");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("Evaluate of the agent training here before any training says to train first", async () => {
  const page = await open("#seed=6&sim=realtime");
  await page.selectOption("select[data-key=agent]", "current");
  await page.click("[data-action=evaluate]");
  await page.waitForSelector(".er-error:not([hidden])");
  assert.match(await page.textContent(".er-error"), /^Could not evaluate: train first: there is no agent training here yet/);
  assert.equal(await page.isEnabled("[data-action=evaluate]"), true);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("Evaluate runs the Table V metrics in the worker and draws the Fig. 4 panels", async () => {
  const page = await open("#seed=6&sim=realtime");
  await page.selectOption("select[data-key=agent]", "pretrained-sensor");
  assert.equal(await redPixels(page, ".er-insight"), 0);
  await page.click("[data-action=evaluate]");
  await page.waitForSelector("[data-out=report][data-avg-length]", { timeout: 60_000 });
  assert.equal(await page.$eval(".er-eval progress", (p) => p.value), 1);
  assert.match(await page.textContent("[data-out=report]"), /pretrained Sensor DDPG.*: 100 episodes on tracks 0–99, grass does not end a run \(gym's rule\) · laps completed \d+ % · gym score -?\d+\.\d · endings:/);
  assert.ok(await redPixels(page, ".er-insight") > 50, "Fig. 4 curves are drawn");
  // The same numbers as native `racer eval` of the same agent file on the same tracks, under gym's rule.
  const native = JSON.parse(nativeRacer(["eval", "--agent", "www/agents/sensor.json", "--episodes", "100", "--seed", "0",
    "--no-grass-termination", "--json"]));
  const report = await dataOf(page, "report");
  assert.equal(Number(report.avgLength), native.avg_length);
  assert.equal(Number(report.gymScore), native.avg_gym_score);
  assert.equal(Number(report.laps), native.laps_completed);
  await screenshot(page, "evaluation");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("a hash changed in an open tab applies every key; an invalid seed is never stored", async () => {
  const page = await open("#seed=1");
  await page.evaluate(() => { location.hash = "#seed=2&method=bootstrap&speedCap=45"; });
  await page.waitForFunction(() => document.querySelector("select[data-key=method]").value === "bootstrap");
  assert.equal(await page.inputValue("input[data-key=speedCap]"), "45");
  assert.equal(await page.inputValue("input[data-key=seed]"), "2");
  await page.evaluate(() => { location.hash = "#seed=abc"; });
  await page.waitForFunction(() => document.querySelector("select[data-key=method]").value === "laps");
  const stored = await page.evaluate(() => localStorage.getItem("ensemble-racer:settings"));
  assert.doesNotMatch(stored, /NaN|abc/);
  assert.match(await page.inputValue("input[data-key=seed]"), /^\d+$/);
  assert.match(await page.textContent(".er-error"), /^Ignored in the link: Track seed: type a number/);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("settings survive a reload through the URL hash; out-of-range values are refused", async () => {
  const page = await open("#method=multistage&seed=5");
  await page.fill("input[data-key=f1Speed]", "7");
  await page.dispatchEvent("input[data-key=f1Speed]", "change");
  await page.click("summary:has-text('Method options')");
  await page.selectOption("select[data-key=backbone]", "td3");
  await page.fill("input[data-key=episodes]", "2000000");
  await page.dispatchEvent("input[data-key=episodes]", "change");
  const hint = await page.$eval("input[data-key=episodes]", (el) => el.parentElement.querySelector(".hint").textContent);
  assert.match(hint, /out of range \(1 to 1000000\)/);
  const hash = new URL(page.url()).hash;
  assert.match(hash, /method=multistage/);
  assert.match(hash, /f1Speed=7/);
  assert.match(hash, /backbone=td3/);
  assert.doesNotMatch(hash, /episodes/);
  await page.reload();
  await page.waitForSelector(".er-root[data-ready=track]");
  assert.equal(await page.inputValue("input[data-key=f1Speed]"), "7");
  assert.equal(await page.inputValue("select[data-key=backbone]"), "td3");
  assert.equal(await page.inputValue("select[data-key=method]"), "multistage");
  assert.equal(await page.inputValue("input[data-key=seed]"), "5");
  assert.match(await page.textContent("[data-out=f1]"), /f1 = 7·v/);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("while training at maximum speed the page still draws 30 frames per second (60% of its idle rate on a host too slowed to draw 50 idle)", async () => {
  const page = await open("#method=ensemble&sim=max&drawEvery=1");
  const measureFps = () => page.evaluate(() => new Promise((resolve) => {
    let frames = 0;
    const start = performance.now();
    const tick = () => {
      frames++;
      if (performance.now() - start < 2000) requestAnimationFrame(tick);
      else resolve(frames / ((performance.now() - start) / 1000));
    };
    requestAnimationFrame(tick);
  }));
  // The same page before training: on a shared host whose CPU is being taken away (steal), even
  // an idle page draws fewer frames, and training must not be blamed for that.
  const idle = await measureFps();
  await page.click("[data-action=play]");
  await page.waitForSelector(".er-badge[data-kind=live]", { timeout: 10_000 });
  const fps = await measureFps();
  console.log(`frames per second: ${idle.toFixed(1)} idle, ${fps.toFixed(1)} while training the ensemble at maximum speed`);
  await screenshot(page, "training-ensemble");
  const floor = Math.min(30, 0.6 * idle);
  assert.ok(fps >= floor, `only ${fps.toFixed(1)} FPS while training (idle: ${idle.toFixed(1)})`);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("the embed page mounts the playground without its controls", async () => {
  const page = await ctx.browser.newPage();
  await page.goto(`${ctx.server.url}embed.html`);
  await page.waitForSelector(".er-root[data-ready=track]", { timeout: 20_000 });
  assert.equal(await page.isVisible(".er-panel"), false);
  assert.equal(await page.isVisible(".er-track"), true);
  await screenshot(page, "embed");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("destroy stops the worker and the drawing and leaves no listener behind", async () => {
  const page = await ctx.browser.newPage();
  await page.goto(`${ctx.server.url}embed.html`);
  await page.waitForSelector(".er-root[data-ready=track]", { timeout: 20_000 });
  const workers = async (n) => {
    for (let i = 0; i < 50 && page.workers().length !== n; i++) await page.waitForTimeout(100);
    return page.workers().length;
  };
  assert.equal(await workers(1), 1);
  // While a person drives, the driving keys are the playground's: their default is prevented.
  await page.evaluate(() => document.querySelector("[data-action=drive]").click());
  await page.waitForSelector("[data-out=telemetry][data-mode=drive]");
  const press = (code) => page.evaluate((code) => {
    const down = new KeyboardEvent("keydown", { code, cancelable: true });
    window.dispatchEvent(down);
    window.dispatchEvent(new KeyboardEvent("keyup", { code, cancelable: true }));
    window.dispatchEvent(new Event("blur"));
    return down.defaultPrevented;
  }, code);
  assert.equal(await press("ArrowUp"), true);

  await page.evaluate(() => window.racer.destroy());
  assert.equal(await workers(0), 0, "the worker is terminated");
  assert.equal(await page.$eval("#racer", (el) => el.childElementCount), 0);
  const frames = await page.evaluate(() => window.racer.frames());
  await page.waitForTimeout(300);
  assert.equal(await page.evaluate(() => window.racer.frames()), frames, "drawing stopped");
  assert.equal(await press("ArrowUp"), false, "no keyboard listener is left");
  assert.equal(await press("KeyR"), false);
  assert.equal(await workers(0), 0, "R did not restart a drive");

  // A playground that follows the hash stops following it.
  await page.evaluate(async () => {
    const { mountPlayground } = await import("./playground.js");
    const box = document.body.appendChild(document.createElement("div"));
    box.id = "second";
    window.second = mountPlayground(box, { hash: true, storage: false, autoplay: false });
  });
  await page.waitForSelector("#second .er-root[data-ready=track]", { timeout: 20_000 });
  await page.evaluate(() => window.second.destroy());
  await page.evaluate(() => { location.hash = "#seed=9&method=sensor"; });
  await page.waitForTimeout(300);
  assert.equal(await page.$eval("#second", (el) => el.childElementCount), 0);
  assert.equal(await workers(0), 0);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("an uploaded file that is not an agent shows a message and changes nothing", async () => {
  const page = await open("#seed=2");
  const before = await page.$$eval("select[data-key=agent] option", (os) => os.map((o) => o.value));
  await page.setInputFiles("[data-action=upload]", {
    name: "notes.json", mimeType: "application/json", buffer: Buffer.from('{"hello": "world"}'),
  });
  await page.waitForSelector(".er-error:not([hidden])");
  assert.match(await page.textContent(".er-error"), /Could not load the agent file: agent file: not an ensemble-racer agent/);
  await screenshot(page, "upload-error");

  const agent = readFileSync(join(ROOT, "www", "agents", "sensor.json"), "utf8").replace('"version":1', '"version":99');
  await page.setInputFiles("[data-action=upload]", {
    name: "future.json", mimeType: "application/json", buffer: Buffer.from(agent),
  });
  await page.waitForFunction(() => /version 99 is not supported/.test(document.querySelector(".er-error").textContent));
  const afterUpload = await page.$$eval("select[data-key=agent] option", (os) => os.map((o) => o.value));
  assert.deepEqual(afterUpload, before);

  // A real agent file is accepted, described and selected.
  await page.setInputFiles("[data-action=upload]", join(ROOT, "www", "agents", "sensor.json"));
  await page.waitForSelector(".er-error", { state: "hidden" });
  assert.equal(await page.inputValue("select[data-key=agent]"), "upload-sensor.json");
  assert.match(await page.textContent("[data-out=agent-info]"), /uploaded: Sensor DDPG, 1 member/);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

// Stop and Save cannot act while nothing runs, but stay focusable (aria-disabled); the cap's slider
// is disabled while its switch is off (the laps recipe has no cap), so Tab reaches the switch.
test("every control can be reached with the keyboard", async () => {
  const page = await open("#seed=4");
  const reached = new Set();
  for (let i = 0; i < 80; i++) {
    await page.keyboard.press("Tab");
    const key = await page.evaluate(() => {
      const el = document.activeElement;
      return el?.dataset.action ?? el?.dataset.key ?? (el?.dataset.switch && `${el.dataset.switch} switch`) ?? el?.id ?? "";
    });
    reached.add(key);
  }
  for (const control of ["method", "play", "step", "reset", "speedCap switch", "sim", "progressLap", "progressCrash",
    "agent", "seed", "camera", "watch", "race", "drive", "upload", "evaluate"]) {
    assert.ok(reached.has(control), `Tab never reaches ${control}: ${[...reached].join(", ")}`);
  }
  await page.close();
});

test("at phone width every control is still reachable and labelled", async () => {
  const page = await open("#seed=4", { width: 390, height: 844 });
  const unlabelled = await page.$$eval(".er-panel input, .er-panel select", (els) =>
    els.filter((el) => !(el.labels?.length || el.getAttribute("aria-label"))).map((el) => el.outerHTML));
  assert.deepEqual(unlabelled, []);
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 1, `the page scrolls sideways by ${overflow}px`);
  await screenshot(page, "phone");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});
