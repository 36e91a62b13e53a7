// The evaluation section: Evaluate's progress bar and time left, the report's Table V metrics,
// and the Fig. 4 panels, all drawn from the run store's `evalProgress`, `evaluating` and `report`.
import { drawInsight } from "./charts.js";
import { el } from "./controls.js";
import { duration, grassRule } from "./layout.js";

/** Fills the evaluation slot of `root` and keeps it in step with `run`. */
export function evaluationView(root, run) {
  // Shown only while an evaluation runs: an empty bar before any would promise one.
  const bar = el("progress", { max: "1", value: "0", "aria-label": "Evaluation progress", hidden: "" });
  const report = el("div", { "data-out": "report", class: "report" });
  root.querySelector("[data-slot=eval]").append(bar, el("output", { "data-out": "eval-eta" }), report);
  const summary = root.querySelector("[data-out=eval-summary]");
  const insight = root.querySelector(".er-insight");

  function showProgress(progress, started) {
    bar.value = progress;
    bar.textContent = `${Math.round(100 * progress)}%`;
    const elapsed = (performance.now() - started) / 1000;
    const left = progress > 0.02 ? (elapsed * (1 - progress)) / progress : NaN;
    summary.textContent = `evaluating ${Math.round(100 * progress)} %` +
      (Number.isFinite(left) ? ` · about ${duration(left)} left` : "");
  }

  function showReport({ label, report: r, config }) {
    const terms = Object.entries(r.terminations).map(([k, v]) => `${k} ${v}`).join(", ");
    report.innerHTML = "";
    const table = el("table");
    table.innerHTML = `<caption></caption><tr><th>avg reward (f1)</th><th>avg length</th><th>avg speed</th><th>gym score</th><th>laps completed</th></tr>`;
    table.querySelector("caption").textContent = label;
    const row = el("tr");
    for (const v of [r.avg_reward.toFixed(0), r.avg_length.toFixed(1), `${r.avg_speed.toFixed(1)} m/s`,
      r.avg_gym_score.toFixed(1), `${(100 * r.laps_completed).toFixed(0)}%`]) row.append(el("td", { text: v }));
    table.append(row);
    const first = config.seed_start;
    report.append(table, el("p", { class: "muted", text:
      // The tracks and the rule are named: a pretrained agent's label quotes its own evaluation
      // on the same tracks under the same rule.
      `${label}: ${r.episodes} episodes on tracks ${first}–${first + r.episodes - 1}, ${grassRule(config.grass_terminates)} · ` +
      `laps completed ${(100 * r.laps_completed).toFixed(0)} % · gym score ${r.avg_gym_score.toFixed(1)} · endings: ${terms}` }));
    summary.textContent = `evaluated ${label}: laps completed ${(100 * r.laps_completed).toFixed(0)} % · ` +
      `gym score ${r.avg_gym_score.toFixed(1)} (table below)`;
    report.dataset.avgLength = String(r.avg_length);
    report.dataset.laps = String(r.laps_completed);
    report.dataset.gymScore = String(r.avg_gym_score);
    report.dataset.grassEnds = String(config.grass_terminates);
    insight.hidden = false;
    drawInsight(insight, r.insight);
  }

  run.subscribe((state, changed) => {
    if (changed.includes("evaluating")) bar.hidden = !state.evaluating;
    if (changed.includes("evalProgress") && state.evalProgress && state.evaluating) {
      showProgress(state.evalProgress.progress, state.evaluating.started);
    }
    if (changed.includes("report") && state.report) showReport(state.report);
  });
}
