// The evaluation section: Evaluate's progress bar and time left, the page's Table V (one row per
// Evaluate, beside the paper's rows) and the Fig. 4 panels of one evaluated agent, optionally with
// a second one overlaid. Drawn from the run store's `evalProgress`, `evaluating`, `evaluations`,
// `fig4` and the paper's rows the worker's ready event brought (`library.paperRows`).
import { INSIGHT, INSIGHT_COLOURS, drawInsight } from "./charts.js";
import { el } from "./controls.js";
import { ENDINGS, duration, grassRule } from "./layout.js";
import { METHODS } from "./state.js";

const tracksOf = ({ seedStart, episodes }) => `${seedStart}–${seedStart + episodes - 1}`;
const NONE = "—";
/** A row's grass rule in a word; the caption and the cell's title say it in full (layout.js's grassRule). */
const shortRule = (grassEnds) => (grassEnds ? "paper's" : "gym's");
const HEADINGS = ["#", "agent", "method", "grass rule", "tracks", "length (ticks)", "speed (m/s)", "gym score", "laps",
  "f1 sum (the paper's reward)", "remove"];

/** The f1 sum of a report, if the method is paid f1 (its preset's stage-1 reward); else null. */
function f1Of(row, presets) {
  return presets[row.method]?.stages.stage1_reward === "F1" ? row.report.avg_reward : null;
}

/** "a, b and c" */
function list(items) {
  return items.length < 2 ? items.join("") : `${items.slice(0, -1).join(", ")} and ${items[items.length - 1]}`;
}

/** A row of the page's Table V for evaluation `e`; its Remove button calls `remove`. */
function evalRow(e, presets, remove) {
  const r = e.report;
  const f1 = f1Of(e, presets);
  const tr = el("tr", { "data-row": "eval", "data-id": String(e.id), "data-method": e.method ?? "",
    "data-rule": e.grassEnds ? "grass-ends" : "gym", "data-tracks": tracksOf(e) });
  if (f1 !== null) tr.dataset.f1 = String(f1);
  const button = el("button", { type: "button", "data-remove": String(e.id), text: "Remove",
    "aria-label": `Remove row ${e.id} (${e.name})` });
  button.addEventListener("click", remove);
  const cells = [String(e.id), e.name, METHODS[e.method]?.label ?? e.method ?? "?", shortRule(e.grassEnds), tracksOf(e),
    r.avg_length.toFixed(1), r.avg_speed.toFixed(1), r.avg_gym_score.toFixed(1),
    `${(100 * r.laps_completed).toFixed(0)} %`, f1 === null ? NONE : f1.toFixed(0)];
  for (const c of cells) tr.append(el("td", { text: c }));
  tr.append(el("td", {}, button));
  tr.children[3].title = grassRule(e.grassEnds);
  if (f1 === null) tr.children[9].title = "This method is not paid f1: its f1 sum would say nothing about it.";
  return tr;
}

/** A row of the paper's own Table V (`paperTable()`). */
function paperRow(p) {
  const tr = el("tr", { "data-row": "paper", "data-key": p.key, "data-method": p.method,
    "data-reward": String(p.reward), "data-length": String(p.length), "data-speed": String(p.speed), class: "er-paper-row" });
  for (const c of ["", "the paper", p.label, shortRule(true), "the paper's", String(p.length), String(p.speed), NONE, NONE,
    String(p.reward), ""]) tr.append(el("td", { text: c }));
  tr.children[3].title = grassRule(true);
  return tr;
}

/**
 * Fig. 4: the canvas the layout placed, moved into a figure with its caption and the two agent
 * menus, which write the run store's `fig4`.
 */
function fig4Figure(root, run) {
  const insight = root.querySelector(".er-insight");
  const shownPick = el("select", { id: "er-fig4-shown", "data-key": "fig4-shown" });
  const comparePick = el("select", { id: "er-fig4-compare", "data-key": "fig4-compare" });
  const fig4Caption = el("figcaption", { "data-out": "fig4-caption" });
  const figure = el("figure", { class: "er-fig4", hidden: "" },
    el("div", { class: "er-fig4-picks" },
      el("div", { class: "field inline" }, el("label", { for: shownPick.id, text: "Fig. 4 of" }), shownPick),
      el("div", { class: "field inline" }, el("label", { for: comparePick.id, text: "compare with" }), comparePick)));
  insight.replaceWith(figure);
  figure.append(insight, fig4Caption);
  insight.hidden = false;
  shownPick.addEventListener("change", () => run.set({ fig4: { ...run.get().fig4, shown: Number(shownPick.value) } }));
  comparePick.addEventListener("change", () =>
    run.set({ fig4: { ...run.get().fig4, compare: comparePick.value ? Number(comparePick.value) : null } }));
  return { figure, insight, shownPick, comparePick, fig4Caption };
}

/** Fills the evaluation slot of `root` and keeps it in step with `run`. */
export function evaluationView(root, run) {
  // Shown only while an evaluation runs: an empty bar before any would promise one.
  const bar = el("progress", { max: "1", value: "0", "aria-label": "Evaluation progress", hidden: "" });
  const latest = el("div", { "data-out": "report", class: "report" });
  const table = el("table", { class: "er-table5", "data-out": "table5" });
  const caption = el("caption");
  const body = el("tbody");
  const head = el("tr");
  for (const h of HEADINGS) head.append(el("th", { scope: "col", text: h }));
  table.append(caption, el("thead", {}, head), body);
  const note = el("p", { class: "muted", text:
    "The paper's rows are its own numbers on its own tracks: it reports no gym score or laps, and its speeds " +
    "are as it prints them. f1 is shown only for the methods paid f1 (the laps recipe is paid for progress)." });
  const slot = root.querySelector("[data-slot=eval]");
  slot.append(bar, el("output", { "data-out": "eval-eta" }), latest, el("div", { class: "er-table5-box", tabindex: "0", role: "region",
    "aria-label": "Table V on this page (scrolls sideways)" }, table, note));
  const summary = root.querySelector("[data-out=eval-summary]");

  const { figure, insight, shownPick, comparePick, fig4Caption } = fig4Figure(root, run);

  function showProgress(progress, started) {
    bar.value = progress;
    bar.textContent = `${Math.round(100 * progress)}%`;
    const elapsed = (performance.now() - started) / 1000;
    const left = progress > 0.02 ? (elapsed * (1 - progress)) / progress : NaN;
    summary.textContent = `evaluating ${Math.round(100 * progress)} %` +
      (Number.isFinite(left) ? ` · about ${duration(left)} left` : "");
  }

  /** The newest evaluation kept (`row`, or null) in one line with its endings; `announce`: in the status line too. */
  function showLatest(row, announce) {
    if (!row) {
      latest.replaceChildren();
      for (const k of ["avgLength", "laps", "gymScore", "grassEnds"]) delete latest.dataset[k];
      return;
    }
    const r = row.report;
    const terms = Object.entries(r.terminations).map(([k, v]) => `${ENDINGS[k] ?? k} ${v}`).join(", ");
    const laps = `laps completed ${(100 * r.laps_completed).toFixed(0)} % · gym score ${r.avg_gym_score.toFixed(1)}`;
    latest.replaceChildren(el("p", { class: "muted", text:
      `${row.label}: ${r.episodes} episodes on tracks ${tracksOf(row)}, ${grassRule(row.grassEnds)} · ${laps} · endings: ${terms}` }));
    latest.dataset.avgLength = String(r.avg_length);
    latest.dataset.laps = String(r.laps_completed);
    latest.dataset.gymScore = String(r.avg_gym_score);
    latest.dataset.grassEnds = String(row.grassEnds);
    if (announce) summary.textContent = `evaluated ${row.name}: ${laps} · row ${row.id} of Table V on this page`;
  }

  /** The page's Table V: the evaluations, newest last, then the paper's rows. */
  function showTable({ evaluations, library }) {
    const presets = library.presets;
    const rules = [...new Set(evaluations.map((e) => grassRule(e.grassEnds)))];
    const tracks = [...new Set(evaluations.map(tracksOf))];
    caption.textContent = "Table V on this page: one row per Evaluate" +
      (evaluations.length ? `, on tracks ${list(tracks)}; ${list(rules)}.` : " (none yet: press Evaluate).") +
      ` Then the paper's rows, on its own tracks; ${grassRule(true)}.`;
    const rows = evaluations.map((e) => evalRow(e, presets, () => removeRow(e.id)));
    for (const p of library.paperRows ?? []) rows.push(paperRow(p));
    body.replaceChildren(...rows);
  }

  function removeRow(id) {
    const { evaluations, fig4 } = run.get();
    const left = evaluations.filter((e) => e.id !== id);
    const shown = fig4.shown === id ? (left[left.length - 1]?.id ?? null) : fig4.shown;
    const compare = fig4.compare === id || fig4.compare === shown ? null : fig4.compare;
    run.set({ evaluations: left, fig4: { shown, compare } });
  }

  /** The two menus, the panels and their caption, for the evaluations `fig4` names. */
  function showFig4({ evaluations, fig4 }) {
    const byId = new Map(evaluations.map((e) => [e.id, e]));
    const shown = byId.get(fig4.shown) ?? null;
    const compare = byId.get(fig4.compare) ?? null;
    figure.hidden = !shown;
    const option = (e) => el("option", { value: String(e.id), text: `row ${e.id}: ${e.name}` });
    shownPick.replaceChildren(...evaluations.map(option));
    comparePick.replaceChildren(el("option", { value: "", text: "nothing" }),
      ...evaluations.filter((e) => e !== shown).map(option));
    comparePick.disabled = evaluations.length < 2;
    if (!shown) return;
    shownPick.value = String(shown.id);
    comparePick.value = compare ? String(compare.id) : "";
    const who = (e) => `row ${e.id}, ${e.name} (tracks ${tracksOf(e)}, ${grassRule(e.grassEnds)})`;
    const panels = INSIGHT.map((p) => p.title).join("; ");
    fig4Caption.replaceChildren(
      el("span", { class: "swatch line", style: `background:${INSIGHT_COLOURS.shown}` }),
      `Fig. 4 of ${who(shown)}`,
      ...(compare ? [" and, overlaid, ", el("span", { class: "swatch line", style: `background:${INSIGHT_COLOURS.compare}` }),
        who(compare)] : []),
      `: each agent's mean action in every bin of one state over every tick of the evaluation. Panels: ${panels}` +
      " (gas +1, brake −1; steer +1 = right).");
    drawInsight(insight, shown.report.insight, compare?.report.insight ?? null);
  }

  let newestId = 0; // the newest evaluation the status line has announced
  run.subscribe((state, changed) => {
    if (changed.includes("evaluating")) bar.hidden = !state.evaluating;
    if (changed.includes("evalProgress") && state.evalProgress && state.evaluating) {
      showProgress(state.evalProgress.progress, state.evaluating.started);
    }
    if (changed.includes("evaluations")) {
      const newest = state.evaluations[state.evaluations.length - 1];
      showLatest(newest ?? null, newest && newest.id > newestId);
      newestId = Math.max(newestId, newest?.id ?? 0);
      showTable(state);
    }
    if (changed.includes("evaluations") || changed.includes("fig4")) showFig4(state);
  });
  showTable(run.get());
}
