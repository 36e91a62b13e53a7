// The compare section: the runs to compare (the link's `compare` key, edited row by row), the
// runs training side by side with their state and their Stop, Continue and Remove buttons (the
// charts' legend too: each run's colour, dash pattern and number), and one chart per metric with
// every run's curve overlaid (charts.js `drawCompare`). The comparison itself is compare.js's.
import { COMPARE_STYLES, drawCompare, summarise } from "./charts.js";
import { coreUse } from "./compare.js";
import { button, el } from "./controls.js";
import { COMPARE_KEY, METHODS, compareRuns, compareText } from "./state.js";

const STATUS = {
  starting: "starting", training: "training", paused: "stopped", finished: "finished", failed: "failed",
};

/** A short line in run `style`'s colour and dash pattern, as its curves are drawn. */
function swatch(style) {
  const { colour, dash } = COMPARE_STYLES[style];
  const ns = "http://www.w3.org/2000/svg";
  const svg = document.createElementNS(ns, "svg");
  svg.setAttribute("width", "28");
  svg.setAttribute("height", "8");
  svg.setAttribute("aria-hidden", "true");
  svg.classList.add("er-compare-swatch");
  const line = document.createElementNS(ns, "line");
  for (const [k, v] of Object.entries({ x1: 0, y1: 4, x2: 28, y2: 4, stroke: colour, "stroke-width": 2.5, "stroke-dasharray": dash.join(" ") })) {
    line.setAttribute(k, String(v));
  }
  svg.append(line);
  return svg;
}

/** The plan editor: one row per run to compare (method and training seed), Add run and Compare. */
function planEditor(box, { settings, compare }) {
  const rows = el("div", { class: "er-compare-plan" });
  const add = button("compare-add", "Add run", "Another run to compare: the next training seed of the last run's method.", () => {
    const runs = plan();
    const last = runs[runs.length - 1];
    settings.set({ [COMPARE_KEY]: compareText(runs.concat([{ method: last.method, seed: last.seed + 1 }])) });
  });
  const go = button("compare-start", "Train these runs", "Train every run listed at once, one worker each; each trains the same bits it would alone.",
    () => compare.start(plan()));
  box.append(rows, el("div", { class: "buttons" }, add.node, go.node));

  /** The runs listed: the link's, else two seeds of the method in the settings. */
  function plan() {
    const { runs } = compareRuns(settings.get()[COMPARE_KEY]);
    if (runs.length) return runs;
    const { method, trainSeed } = settings.get();
    return [{ method, seed: trainSeed }, { method, seed: trainSeed + 1 }];
  }
  function set(runs) {
    settings.set({ [COMPARE_KEY]: compareText(runs) });
  }
  function show() {
    const runs = plan();
    rows.replaceChildren(...runs.map((r, i) => planRow(r, i, runs)));
    add.button.setAttribute("aria-disabled", String(runs.length >= compare.limit()));
  }
  function planRow(r, i, runs) {
    const method = el("select", { "data-compare": "method", "aria-label": `Run ${i + 1}: method` });
    for (const [name, m] of Object.entries(METHODS)) method.append(el("option", { value: name, text: m.label }));
    method.value = r.method;
    method.addEventListener("change", () => set(runs.map((q, j) => (j === i ? { ...q, method: method.value } : q))));
    const seed = el("input", { type: "number", min: "0", step: "1", value: String(r.seed), "data-compare": "seed",
      "aria-label": `Run ${i + 1}: training seed`, class: "er-compare-seed" });
    seed.addEventListener("change", () => {
      const next = compareRuns(`${r.method}:${seed.value}`).runs[0];
      if (next) set(runs.map((q, j) => (j === i ? next : q)));
      else seed.value = String(r.seed);
    });
    const drop = button("compare-drop", "Remove", `Take run ${i + 1} off the list.`, () => set(runs.filter((_, j) => j !== i)));
    if (runs.length <= 1) drop.button.setAttribute("aria-disabled", "true");
    return el("div", { class: "er-compare-row", "data-plan": String(i) }, el("span", { class: "muted", text: `${i + 1}.` }),
      method, el("span", { class: "muted", text: "seed" }), seed, drop.node);
  }
  return { show };
}

/** The text of run `r`'s state. */
function stateText(r) {
  const state = r.status === "failed" ? `failed: ${r.message}` : STATUS[r.status];
  return `${state} · ${r.logs.length} of ${r.config.episodes} episodes`;
}

/** One compared run's line: its style, number and name, its state, and its buttons. */
function runLine(r, compare) {
  const line = el("li", { class: "er-compare-run", "data-run": String(r.id), "data-tag": r.tag },
    swatch(r.style), el("strong", { text: r.tag }), el("span", { text: ` ${r.label} · ` }),
    el("span", { "data-out": "compare-state" }));
  const buttons = el("span", { class: "buttons" });
  if (r.status === "training") buttons.append(button("compare-stop", "Stop", `Pause run ${r.tag}; the others go on.`, () => compare.stop(r.id)).node);
  if (r.status === "paused") buttons.append(button("compare-resume", "Continue", `Train run ${r.tag} on.`, () => compare.resume(r.id)).node);
  buttons.append(button("compare-remove", "Remove", `End run ${r.tag} and take it off the charts; the others go on.`, () => compare.remove(r.id)).node);
  line.append(buttons);
  return line;
}

/** Writes run `r`'s changing numbers into its line. */
function fillLine(line, r) {
  Object.assign(line.dataset, { status: r.status, episodes: String(r.logs.length), fingerprint: r.fingerprint });
  line.querySelector("[data-out=compare-state]").textContent = stateText(r);
}

/**
 * The runs' lines in `list`: rebuilt when a run comes, goes or changes state (the focus stays on
 * the button of the same name and run, or its line's first), else only their numbers change.
 */
function listRuns(list, runs, compare, shape) {
  const next = JSON.stringify(runs.map((r) => [r.id, r.status]));
  if (next !== shape) {
    const focused = document.activeElement?.closest?.(".er-compare-run");
    const action = document.activeElement?.dataset?.action;
    list.replaceChildren(...runs.map((r) => runLine(r, compare)));
    if (focused) {
      const line = list.querySelector(`[data-run="${focused.dataset.run}"]`);
      (line?.querySelector(`[data-action="${action}"]`) ?? line?.querySelector("button"))?.focus();
    }
  }
  for (const r of runs) fillLine(list.querySelector(`[data-run="${r.id}"]`), r);
  return next;
}

/**
 * The compare section of `root`, drawn from `compare.store`, the settings' `compare` key and
 * whether the page's own run trains (the run store `run`, for the cores the runs share).
 * Returns { draw() (redraws the charts if a run's logs changed), onSettings(state, changed) }.
 */
export function compareView(root, { settings, compare, run }) {
  const section = root.querySelector("[data-slot=compare]");
  const details = section.querySelector("details");
  const body = section.querySelector(".er-compare-body");
  const planBox = el("div");
  const refusal = el("p", { class: "er-compare-refusal", role: "alert", "data-out": "compare-refusal" });
  const cores = el("p", { class: "muted", "data-out": "compare-cores" });
  const list = el("ol", { class: "er-compare-runs", "aria-label": "Compared runs (the charts' legend)" });
  const canvas = el("canvas", { class: "er-compare-curves", "aria-label": "Compared runs' learning curves" });
  body.append(planBox, refusal, cores, list, canvas);
  const editor = planEditor(planBox, { settings, compare });
  const summaries = new Map(); // id → { n, summary }
  let dirty = true;
  let shape = ""; // the runs and states the list shows
  details.addEventListener("toggle", () => (dirty = true));
  new ResizeObserver(() => (dirty = true)).observe(canvas);

  function showRuns({ runs, refusal: why, checking, cores: n, stoppedWatch }) {
    refusal.textContent = why;
    refusal.hidden = !why;
    const { live, free } = coreUse(runs, n, run.get().running);
    const stopped = stoppedWatch && run.get().running === "idle" ? " Watching stopped so that they train faster; Watch starts it again." : "";
    cores.textContent = checking ? "Checking that the runs fit in memory together…"
      : live > free ? `${live} runs share ${free} core${free === 1 ? "" : "s"} (one is kept for the page): each trains slower than alone, with the same results.${stopped}` : "";
    shape = listRuns(list, runs, compare, shape);
    list.hidden = !runs.length;
    canvas.hidden = !runs.length;
    section.querySelector("summary small").textContent = runs.length ? ` (${runs.length} run${runs.length === 1 ? "" : "s"})` : "";
  }

  compare.store.subscribe((state, changed) => {
    if (changed.includes("runs")) dirty = true;
    showRuns(state);
  });
  run.subscribe(({ running }, changed) => {
    if (!changed.includes("running")) return;
    // The note on a stopped watch holds until the page's worker runs anything again.
    if (running !== "idle" && compare.store.get().stoppedWatch) compare.store.set({ stoppedWatch: false });
    else showRuns(compare.store.get());
  });
  showRuns(compare.store.get());
  editor.show();
  if (settings.get()[COMPARE_KEY]) details.open = true;

  return {
    draw() {
      if (!dirty || canvas.hidden || !details.open) return;
      dirty = false;
      const runs = compare.store.get().runs.map((r) => {
        const kept = summaries.get(r.id);
        const summary = kept?.n === r.logs.length ? kept.summary : summarise(r.logs);
        summaries.set(r.id, { n: r.logs.length, summary });
        return { tag: r.tag, style: r.style, summary };
      });
      canvas.dataset.drawn = JSON.stringify(drawCompare(canvas, runs));
    },
    onSettings(state, changed) {
      if (changed.includes(COMPARE_KEY)) {
        editor.show();
        if (state[COMPARE_KEY]) details.open = true;
      }
    },
  };
}
