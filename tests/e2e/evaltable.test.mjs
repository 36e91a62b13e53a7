// The page's Table V: every Evaluate adds a row (agent, method, the rule and tracks its command
// asked for, the metrics; f1 only for a method paid f1), rows can be removed, the paper's rows are
// the facade's `paperTable()` (the rows the Rust report owns), and the Fig. 4 panels say whose
// they are and overlay a second evaluated agent on request.
import assert from "node:assert/strict";
import { test } from "node:test";
import { loadFacade, openPlayground, screenshot, useServerAndBrowser } from "./harness.mjs";

const ctx = useServerAndBrowser();
const wasm = await loadFacade();

/** Records the grassEnds of every EVALUATE command the page sends its worker (undefined: not given). */
function recordEvaluateCommands(page) {
  return page.addInitScript(() => {
    window.evaluateCommands = [];
    const post = Worker.prototype.postMessage;
    Worker.prototype.postMessage = function (msg, ...rest) {
      if (msg?.type === "evaluate") window.evaluateCommands.push({ grassEnds: msg.grassEnds });
      return post.call(this, msg, ...rest);
    };
  });
}

async function open(hash, viewport) {
  const page = await ctx.browser.newPage();
  await recordEvaluateCommands(page);
  await page.setViewportSize(viewport);
  await page.goto(`${ctx.server.url}${hash}`);
  await page.waitForSelector(".er-root[data-ready=track]", { timeout: 20_000 });
  return page;
}

const evalRows = (page) => page.$$eval("[data-out=table5] tr[data-row=eval]", (trs) => trs.map((tr) => ({
  ...tr.dataset, cells: [...tr.cells].map((td) => td.textContent) })));

async function evaluate(page, agent, rows) {
  await page.selectOption("select[data-key=agent]", agent);
  await page.click("[data-action=evaluate]");
  await page.waitForFunction((n) => document.querySelectorAll("[data-out=table5] tr[data-row=eval]").length === n,
    rows, { timeout: 90_000 });
}

/** Pixels of Fig. 4's overlay colour (#1565c0) on its canvas. */
const overlayPixels = (page) => page.$eval(".er-insight", (canvas) => {
  const d = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height).data;
  let n = 0;
  for (let i = 0; i < d.length; i += 4) if (Math.abs(d[i] - 0x15) < 8 && Math.abs(d[i + 1] - 0x65) < 8 && Math.abs(d[i + 2] - 0xc0) < 8) n++;
  return n;
});

const RULES = { true: ["grass-ends", "paper's"], false: ["gym", "gym's"] };

test("two Evaluates give two rows beside the paper's; a row can be removed; Fig. 4 is captioned and overlays a second agent", async () => {
  const page = await open("#seed=6&sim=realtime", { width: 1366, height: 768 });
  await page.waitForSelector("[data-out=table5] tr[data-row=paper]", { state: "attached" });

  // The paper's rows are the facade's, number for number, with the paper's rule.
  const paper = JSON.parse(wasm.paperTable());
  assert.equal(paper.length, 5);
  const shown = await page.$$eval("[data-out=table5] tr[data-row=paper]", (trs) => trs.map((tr) => ({
    key: tr.dataset.key, method: tr.dataset.method, reward: Number(tr.dataset.reward), length: Number(tr.dataset.length),
    speed: Number(tr.dataset.speed), cells: [...tr.cells].map((td) => td.textContent) })));
  assert.deepEqual(shown.map(({ cells, ...row }) => row),
    paper.map((p) => ({ key: p.key, method: p.method, reward: p.reward, length: p.length, speed: p.speed })));
  shown.forEach((row, i) => {
    assert.equal(row.cells[2], paper[i].label);
    assert.equal(row.cells[3], RULES.true[1]);
    assert.equal(row.cells[5], String(paper[i].length));
    assert.equal(row.cells[9], String(paper[i].reward));
  });
  assert.match(await page.textContent("[data-out=table5] caption"), /none yet/);
  assert.equal(await page.isVisible(".er-fig4"), false, "no Fig. 4 before an evaluation");

  await evaluate(page, "pretrained-laps", 1);
  await evaluate(page, "pretrained-sensor", 2);
  const sent = await page.evaluate(() => window.evaluateCommands);
  assert.equal(sent.length, 2);
  const rows = await evalRows(page);
  assert.deepEqual(rows.map((r) => r.cells[1]), ["pretrained Laps recipe (ours)", "pretrained Sensor DDPG"]);
  assert.deepEqual(rows.map((r) => r.method), ["laps", "sensor"]);
  assert.deepEqual(rows.map((r) => r.cells[2]), ["Laps (our recipe)", "Sensor DDPG"]);
  rows.forEach((r, i) => {
    // The rule is the one the command asked for (the page's grass checkbox; gym's by default).
    assert.equal(sent[i].grassEnds, false);
    const [rule, words] = RULES[String(sent[i].grassEnds)];
    assert.equal(r.rule, rule);
    assert.equal(r.cells[3], words);
    assert.equal(r.tracks, "0–99");
    assert.equal(r.cells[4], "0–99");
    assert.match(r.cells[5], /^\d+\.\d$/, "length");
    assert.match(r.cells[8], /^\d+ %$/, "laps");
  });
  // The laps recipe is paid for progress, not f1: no f1 in its row. The sensor agent's is its f1 sum
  // (negative when the grass costs more than the speed pays).
  assert.equal(rows[0].f1, undefined);
  assert.equal(rows[0].cells[9], "—");
  assert.ok(Number.isFinite(Number(rows[1].f1)), rows[1].f1);
  assert.equal(rows[1].cells[9], Number(rows[1].f1).toFixed(0));
  assert.doesNotMatch(await page.textContent("[data-out=table5] caption"), /none yet/);
  assert.match(await page.textContent("[data-out=table5] caption"), /tracks 0–99; grass does not end a run \(gym's rule\)/);

  // Fig. 4 shows the newest evaluation and says whose it is; overlaid on request.
  await page.waitForSelector(".er-fig4:not([hidden])");
  const caption = () => page.textContent("[data-out=fig4-caption]");
  assert.match(await caption(), /^Fig\. 4 of row 2, pretrained Sensor DDPG \(tracks 0–99, grass does not end a run \(gym's rule\)\): .*speed \(m\/s\) → gas\/brake/);
  assert.doesNotMatch(await caption(), /overlaid/);
  assert.equal(await overlayPixels(page), 0);
  await page.selectOption("select[data-key=fig4-compare]", "1");
  assert.match(await caption(), /^Fig\. 4 of row 2, pretrained Sensor DDPG .* and, overlaid, row 1, pretrained Laps recipe \(ours\)/);
  assert.ok(await overlayPixels(page) > 50, "the second agent is drawn");
  await screenshot(page, "evaltable-1366x768");

  // Removing the laps row leaves the sensor row and ends the overlay.
  await page.click("[data-out=table5] button[data-remove='1']");
  const left = await evalRows(page);
  assert.deepEqual(left.map((r) => r.cells[1]), ["pretrained Sensor DDPG"]);
  assert.equal(await page.$$eval("[data-out=table5] tr[data-row=paper]", (trs) => trs.length), 5);
  assert.doesNotMatch(await caption(), /overlaid/);
  assert.equal(await overlayPixels(page), 0);
  assert.deepEqual(await page.$$eval("select[data-key=fig4-compare] option", (os) => os.map((o) => o.value)), [""]);
  // The last row removed: no Fig. 4 is left to caption.
  await page.click("[data-out=table5] button[data-remove='2']");
  assert.deepEqual(await evalRows(page), []);
  assert.equal(await page.isVisible(".er-fig4"), false);
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});

test("at phone width the table scrolls inside its box, never the page sideways", async () => {
  const page = await open("#seed=6&sim=realtime", { width: 390, height: 844 });
  await evaluate(page, "pretrained-laps", 1);
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 1, `the page scrolls sideways by ${overflow}px`);
  await page.$eval("[data-out=table5]", (t) => t.scrollIntoView());
  await screenshot(page, "evaltable-390x844");
  assert.deepEqual(ctx.browser.errors, []);
  await page.close();
});
