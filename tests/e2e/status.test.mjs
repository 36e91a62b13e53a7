// The time-left estimate on node, fed a simulated learning run whose episodes grow from quick
// crashes to full laps (as the laps recipe's do): after the first minute no update differs from the
// one before by more than 2×, and before any episode there is no estimate.
import assert from "node:assert/strict";
import { test } from "node:test";
import { rng } from "./harness.mjs";
import { timeLeft } from "../../www/status.js";

/** A run of `total` episodes at `stepsPerS` env steps/s whose length grows along a logistic curve. */
function simulatedRun(total, stepsPerS, seed) {
  const noise = rng(seed);
  const logs = [];
  const estimates = []; // [seconds trained, estimate] once a second
  let steps = 0;
  let nextUpdate = 1;
  for (let e = 0; e < total; e++) {
    const grown = 1 / (1 + Math.exp(-(e - total / 3) / (total / 12)));
    // Crashes early, laps of 700–1000 ticks late, and any episode may still end early.
    const length = noise() < 0.1 ? Math.round(30 + 200 * noise()) : Math.round(40 + grown * (660 + 300 * noise()));
    logs.push({ episode: e, length });
    steps += length;
    const trainSeconds = steps / stepsPerS;
    while (trainSeconds >= nextUpdate) {
      estimates.push([nextUpdate, timeLeft({ episodesLeft: total - logs.length, logs, steps, trainSeconds })]);
      nextUpdate++;
    }
  }
  return estimates;
}

test("after the first minute, no time-left update differs from the one before by more than 2×", () => {
  for (const [total, rate, seed] of [[1000, 1536, 1], [400, 800, 2], [5000, 3000, 3]]) {
    const estimates = simulatedRun(total, rate, seed);
    let worst = 1;
    for (let i = 1; i < estimates.length; i++) {
      const [t, now] = estimates[i];
      const before = estimates[i - 1][1];
      // The last few seconds count down to zero: a ratio means nothing below 10 s left.
      if (t < 60 || now < 10 || before < 10) continue;
      worst = Math.max(worst, now / before, before / now);
    }
    assert.ok(worst <= 2, `${total} episodes at ${rate} steps/s: an update moved the estimate ${worst.toFixed(2)}×`);
    assert.ok(estimates.length > 60, "the run lasts over a minute");
  }
});

test("the estimate is the episodes left times the recent mean length over the run's step rate", () => {
  const logs = Array.from({ length: 80 }, (_, i) => ({ episode: i, length: i < 30 ? 100 : 500 }));
  // The last 50 episodes are all 500 ticks long; 10,000 steps in 10 s is 1000 steps/s.
  assert.equal(timeLeft({ episodesLeft: 20, logs, steps: 10_000, trainSeconds: 10 }), 10);
  assert.ok(Number.isNaN(timeLeft({ episodesLeft: 20, logs: [], steps: 0, trainSeconds: 0 })));
  assert.ok(Number.isNaN(timeLeft({ episodesLeft: 20, logs, steps: 0, trainSeconds: 0 })));
});
