// The playground's skeleton, the slots and outputs the views fill, and the page's plain words:
// the glossary of its jargon, how episodes and runs end, durations.
import { el } from "./controls.js";

/** Plain words for the page's jargon: shown as the title of each term and in the glossary. */
export const GLOSSARY = {
  tick: "One simulation step: 1/50 of a second. An episode lasts at most 1000 ticks (20 s).",
  "gym score": "CarRacing's own score: +1000 spread over the track's tiles (a full lap pays 1000), −0.1 per tick. A lap in 800 ticks scores 920.",
  "stage reward": "What the agent is paid while it learns (the paper's f1 or f2, or the laps recipe's progress reward); not the gym score.",
  ψ: "ψ (psi): the car's heading angle, in radians.",
  "length": "Episode length: ticks until the car left the road or the 1000-tick limit.",
  DDPG: "Deep Deterministic Policy Gradient: an actor net picks the action, a critic net scores it, both learn from replayed experience.",
  TD3: "Twin Delayed DDPG: DDPG with two critics (the lower estimate counts) and a slower actor; steadier learning.",
  MADDPG: "Multi-agent DDPG: each actor's critic sees every actor's action. The paper uses it to train an ensemble of actors driving one car.",
  "Table V": "The paper's results table: episode length, reward and speed of each method on unseen tracks.",
  "Fig. 4": "The paper's plots of what the agent does in each state: speed → gas, angle to the road → steer, off-centre → steer.",
  "speed cap": "While the car is faster than the cap the gas is cut. The paper's training aid; a cap below about 55 m/s cannot finish a lap in 1000 ticks.",
  episode: "One drive from the start line until the car leaves the road, finishes its lap, or 1000 ticks pass.",
};

/** How episodes and runs end (the library's termination names), in plain words. */
export const ENDINGS = {
  Lap: "lap finished", AllTilesVisited: "lap finished", Grass: "left the road", TimeLimit: "time limit (1000 ticks)",
  OutOfBounds: "off the playfield", Stalled: "stalled", AllDone: "every car's run has ended", Running: "still going",
};

/** The grass rule in force, as every result's caption names it. */
export function grassRule(grassEnds) {
  return grassEnds ? "grass ends a run (the paper's rule)" : "grass does not end a run (gym's rule)";
}

/** Seconds as "40 s", "3 min", "1 h 20 min". */
export function duration(seconds) {
  if (seconds < 90) return `${Math.max(1, Math.round(seconds))} s`;
  if (seconds < 5400) return `${Math.round(seconds / 60)} min`;
  return `${Math.floor(seconds / 3600)} h ${Math.round((seconds % 3600) / 60)} min`;
}

/**
 * The playground's element tree, before any control is built: the track view, the slots
 * (`[data-slot=…]`) the panel fills and the outputs (`[data-out=…]`) the views write.
 */
export function layout() {
  const out = (name, text = "") => el("output", { "data-out": name, "aria-live": "polite", text });
  const root = el("div", { class: "er-root" });
  const term = (word, text = word) => `<abbr class="term" title="${GLOSSARY[word]}">${text}</abbr>`;
  // In the order a person needs them (and Tab visits them): the track and its actions and status,
  // the learning curves, the settings, then the evaluation and the glossary. style.css puts the
  // curves beside the track on wide screens, so that training and learning share one screen.
  root.innerHTML = `
    <section class="er-stage" aria-label="Track">
      <div class="er-view">
        <canvas class="er-track" width="1200" height="680" aria-label="Track"></canvas>
        <p class="er-badge" data-out="badge"></p>
        <figure class="er-scene" hidden>
          <canvas width="96" height="84" aria-label="What the CNN agent sees"></canvas>
          <figcaption>agent's view, 84 × 96</figcaption>
        </figure>
        <p class="er-legend" hidden>arrows: each member's proposed action · white: the executed mean · dashed: braking</p>
      </div>
      <div class="er-actions" data-slot="actions" role="group" aria-label="Main actions"></div>
      <div class="er-touch-slot" data-slot="touch" hidden></div>
      <div class="er-cars" data-out="car-legend" role="group" aria-label="Which car is which"></div>
      <div data-out="members" role="group" aria-label="Each ensemble member's proposed action"></div>
      <div class="er-status" data-slot="status"></div>
      <p class="er-error" role="alert" hidden></p>
      <div class="er-race" data-out="race-result" aria-live="polite"></div>
      <p class="er-key muted">Blue tiles: visited by a car · black edge: outside the playfield (a car there ends
        its episode) · ${term("tick", "ticks")}: 1/50 s</p>
    </section>
    <div class="er-side">
      <section class="er-learning" aria-label="Learning curves">
        <h2>Learning curves <small>dots: each training episode · red: mean of the last 20 · dashed: stage or setting changed</small></h2>
        <canvas class="er-curves" aria-label="Learning curves"></canvas>
        <p class="muted er-curves-key">Per training episode: the ${term("gym score")}; whether it finished a lap
          (every tile visited), so that the red line is the share of laps; the share of the track's tiles it
          visited; its ${term("length")} in ${term("tick", "ticks")}; its mean speed; and the
          ${term("stage reward")} the agent is paid.</p>
        <div class="er-ghosts" data-slot="ghosts"></div>
      </section>
      <aside class="er-panel" aria-label="Settings" data-slot="panel"></aside>
    </div>
    <section class="er-compare" aria-label="Compare runs" data-slot="compare">
      <details><summary>Compare runs<small></small></summary>
        <p class="muted">Train two to four runs at once, one worker each: methods, or training seeds of one method.
          A run of the method in the settings takes the settings, another method its preset; all train the settings'
          episode count. Each run's agent joins the agent menu when it stops or finishes.</p>
        <div class="er-compare-body"></div>
      </details>
    </section>
    <section class="er-results" aria-label="Evaluation">
      <h2>Evaluation <small>(${term("Table V")} metrics on the development <span data-out="test-tracks">tracks</span>, which no agent was trained or picked on, and ${term("Fig. 4")})</small></h2>
      <div class="er-eval" data-slot="eval"></div>
      <canvas class="er-insight" aria-label="State to action plots (Fig. 4)" hidden></canvas>
      <details class="er-glossary"><summary>What the words on this page mean</summary><dl></dl></details>
    </section>`;
  const dl = root.querySelector(".er-glossary dl");
  for (const [word, text] of Object.entries(GLOSSARY)) dl.append(el("dt", { text: word }), el("dd", { text }));
  const status = root.querySelector("[data-slot=status]");
  status.append(out("episodes", "no training yet"), out("persist"), out("eta"), out("visited"), out("cap"), out("rate"), out("telemetry"),
    out("track-info"), out("eval-summary"));
  return root;
}
