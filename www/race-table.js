// Which car is which: the named colours of a race while it runs, and the ranking when it ends
// (laps first, sooner being better, then tiles, then time; the library ranks, the page shows).
import { el } from "./controls.js";
import { ENDINGS, grassRule } from "./layout.js";
import { carColour } from "./render.js";

function swatch(shape, car) {
  const s = el("span", { class: "swatch" });
  s.style.background = carColour(shape, car);
  return s;
}

/** The car colours of a race or watch with several cars in `live` (a frame event, or null), named. */
export function showCarLegend(box, shape, live) {
  const names = live?.mode !== "train" && live?.seats?.length > 1 ? live.seats : [];
  if (box.dataset.names === names.join("|")) return;
  box.dataset.names = names.join("|");
  box.replaceChildren(...names.map((name, i) => el("span", { class: "er-car" }, swatch(shape, i), name)));
}

/**
 * Keeps `root`'s race result in step with the run store's `raceOver`: emptied when a run starts,
 * the ranked table when a race (or a watch of several cars) ends, left as it is otherwise.
 */
export function raceTableView(root, run) {
  const box = root.querySelector("[data-out=race-result]");
  run.subscribe((state, changed) => {
    if (!changed.includes("raceOver")) return;
    const over = state.raceOver;
    if (!over) box.textContent = "";
    else if (over.results?.length > 1 || over.kind === "race") showRanking(over, state.frame?.seats ?? [], state);
  });

  function showRanking(msg, names, { library, raceRule }) {
    const shape = library.shape;
    const seconds = (ticks) => (ticks / library.catalogue.constants.ticksPerS).toFixed(1);
    const rows = [...msg.results].sort((a, b) => a.place - b.place);
    const table = el("table", { class: "er-ranking" });
    table.append(el("caption", { text: `Race over after ${msg.steps} ticks (${seconds(msg.steps)} s) ` +
      `on track ${msg.seed}, ${grassRule(raceRule.grassEnds)}` }));
    const head = el("tr");
    for (const h of ["#", "car", "result", "tiles", "time", "gym score"]) head.append(el("th", { text: h }));
    table.append(head);
    for (const r of rows) {
      const tr = el("tr", { "data-place": String(r.place), "data-ending": r.ending, "data-ticks": String(r.ticks) });
      tr.append(el("td", { text: String(r.place) }), el("td", {}, swatch(shape, r.car), names[r.car] ?? `car ${r.car + 1}`),
        el("td", { text: ENDINGS[r.ending] ?? r.ending }), el("td", { text: `${r.tiles} / ${r.tileCount}` }),
        el("td", { text: `${seconds(r.ticks)} s` }), el("td", { text: r.gymScore.toFixed(0) }));
      table.append(tr);
    }
    box.replaceChildren(table);
  }
}
