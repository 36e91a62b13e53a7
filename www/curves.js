// The learning-curves section: the run's curves with its stage and setting marks, and earlier
// runs kept as labelled ghost lines (their 20-episode means), which survive a reload through
// localStorage and can be hidden or forgotten.
import { drawCurves, ghostColour, logMarks, summarise } from "./charts.js";
import { button, el } from "./controls.js";
import { METHODS } from "./state.js";

const STORAGE_GHOSTS = "ensemble-racer:runs";
const MAX_GHOSTS = 6;
const GHOST_MIN_EPISODES = 5;

/** The ghosts kept in localStorage (none when they cannot be read). */
function loadGhosts() {
  try {
    const stored = JSON.parse(localStorage.getItem(STORAGE_GHOSTS) ?? "[]");
    return Array.isArray(stored) ? stored.filter((g) => g?.label && g.summary?.xs).slice(-MAX_GHOSTS) : [];
  } catch {
    return [];
  }
}

/**
 * The curves canvas and the ghosts' legend of `root`, drawn from `run` (`logs`, `settingMarks`,
 * `ghosts`); with `storage` the ghosts persist. Returns { draw() (redraws if anything changed),
 * load() (the stored ghosts), keep(config, logs) (a run that ends, as a ghost) }.
 */
export function curvesView(root, run, storage) {
  const canvas = root.querySelector(".er-curves");
  const box = root.querySelector("[data-slot=ghosts]");
  let dirty = true;
  let listed = null; // the labels the legend lists

  function setGhosts(ghosts) {
    run.set({ ghosts });
    if (!storage) return;
    try {
      localStorage.setItem(STORAGE_GHOSTS, JSON.stringify(ghosts));
    } catch {
      // Quota exceeded: the ghosts stay for this page load.
    }
  }

  /** Rebuilds the legend when the ghosts listed change; otherwise ticks its boxes. */
  function showLegend(ghosts) {
    const labels = JSON.stringify(ghosts.map((g) => g.label));
    if (labels === listed) {
      ghosts.forEach((g, k) => (box.querySelector(`[data-ghost="${k}"]`).checked = !g.hidden));
      return;
    }
    listed = labels;
    box.replaceChildren();
    if (!ghosts.length) return;
    box.append(el("span", { class: "muted", text: "Earlier runs (mean of 20 episodes):" }));
    ghosts.forEach((g, k) => {
      const cb = el("input", { type: "checkbox", id: `er-ghost-${k}`, "data-ghost": String(k) });
      cb.checked = !g.hidden;
      cb.addEventListener("change", () =>
        setGhosts(run.get().ghosts.map((h, j) => (j === k ? { ...h, hidden: !cb.checked } : h))));
      const swatch = el("span", { class: "swatch line" });
      swatch.style.background = ghostColour(k);
      box.append(el("span", { class: "field inline" }, cb, el("label", { for: cb.id }, swatch, g.label)));
    });
    box.append(button("clear-runs", "Forget earlier runs", "Remove the earlier runs' curves from the charts.",
      () => setGhosts([])).node);
  }

  run.subscribe((state, changed) => {
    if (changed.some((k) => k === "logs" || k === "settingMarks" || k === "ghosts")) dirty = true;
    if (changed.includes("ghosts")) showLegend(state.ghosts);
  });

  return {
    draw() {
      if (!dirty) return;
      const { logs, settingMarks, ghosts } = run.get();
      drawCurves(canvas, logs, { marks: logMarks(logs).concat(settingMarks), ghosts: ghosts.filter((g) => !g.hidden) });
      dirty = false;
    },
    load() {
      if (storage) run.set({ ghosts: loadGhosts() });
    },
    keep(config, logs) {
      if (!config || logs.length < GHOST_MIN_EPISODES) return;
      const label = `${METHODS[config.method]?.label ?? config.method} · seed ${config.seed} · ${logs.length} episodes`;
      setGhosts(run.get().ghosts.concat([{ label, summary: summarise(logs), hidden: false }]).slice(-MAX_GHOSTS));
    },
  };
}
