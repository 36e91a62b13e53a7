// The track view, drawn once per animation frame from the run store: the latest frame on its track
// (cars, visited tiles, each member's proposal, the CNN's picture) with its badge and telemetry,
// or, while training runs flat out and no live frame comes, the replay of the latest finished
// episode with the line it drove.
import { el } from "./controls.js";
import { ENDINGS } from "./layout.js";
import { showCarLegend } from "./race-table.js";
import { MEMBER_COLOURS, carsFromViews, drawFrame, drawScene, overviewView, trackLayer } from "./render.js";

// The latest finished episode is replayed at this many times real time, and held this many ticks
// at its end, whenever no live frame has come for LIVE_FRESH_MS.
const REPLAY_SPEED = 4;
const REPLAY_HOLD_TICKS = 40;
const LIVE_FRESH_MS = 400;
// On a narrower track view the members' arrows would be unreadably small: a table goes below.
const NARROW_TRACK_PX = 600;
const MEMBER_TABLE_MS = 200;

/** A track event as drawn: its view of the canvas and its layer (drawn once). */
function sceneOf(canvas, geometry) {
  const view = overviewView(canvas, geometry.tiles);
  return { key: geometry.key, geometry, view, layer: trackLayer(canvas, view, geometry) };
}

/** " · trained with speed cap 45 m/s" (or " · no speed cap") while the watched car is `watching`'s. */
function trainedCap(live, watching) {
  if (live.mode !== "watch" || watching?.name !== live.seats[0]) return "";
  return watching.speedCap === null ? " · no speed cap" : ` · trained with speed cap ${watching.speedCap} m/s`;
}

/** Each member's proposal (and the mean the car executes) as a table. */
function memberTable(car) {
  const f = (v) => (v >= 0 ? "+" : "−") + Math.abs(v).toFixed(2);
  const rows = car.members.map((m, k) => [`member ${k + 1}`, m, MEMBER_COLOURS[k % MEMBER_COLOURS.length]])
    .concat([["mean (executed)", car.mean, "#1d232a"]]);
  const table = el("table", { class: "er-members" });
  table.append(el("tr", {}, el("th", { text: "" }), el("th", { text: "steer" }), el("th", { text: "gas / brake" })));
  for (const [name, [steer, axis], colour] of rows) {
    const label = el("td", {}, el("span", { class: "swatch" }), name);
    label.firstChild.style.background = colour;
    table.append(el("tr", {}, label, el("td", { text: f(steer) }), el("td", { text: f(axis) })));
  }
  return table;
}

/**
 * The badge over live frame `live` while the page runs `running`: { kind, text }. `watching`: the
 * latest watch (for its speed cap); `watchOnly`: the watch-only mode, which has no cap to name.
 */
function frameBadge(live, running, watching, watchOnly) {
  const pretrained = live.mode !== "train" && live.seats[0]?.startsWith("pretrained");
  // The worker's last frame may predate a pause: the page's own state says whether it trains.
  const training = live.mode === "train" && running === "train";
  // A watch, race or drive the person stopped (or that ended) says so, not who is driving.
  const over = live.mode !== "train" && running !== live.mode;
  const kind = over ? "paused" : live.mode === "train" ? (training ? "live" : "paused") : pretrained ? "pretrained" : "";
  const who = live.seats?.length > 1 ? `race · ${live.seats.length} cars` : live.seats?.[0];
  const text = live.mode === "train"
    ? `${training ? "training live" : "training paused"} · episode ${live.episode} · stage ${live.stage}`
    : over ? `${who} · ${live.termination === "Running" ? "stopped" : "ended"}` : who +
      // Watch-only has no speed cap to set: naming one there would point at nothing.
      (watchOnly ? "" : trainedCap(live, watching));
  return { kind, text };
}

/** The track view of `root`, reading `run` and the settings store; returns { draw(now) }. */
export function trackView(root, run, settings) {
  const canvas = root.querySelector(".er-track");
  const sceneFigure = root.querySelector(".er-scene");
  const legend = root.querySelector(".er-legend");
  const out = (name) => root.querySelector(`[data-out=${name}]`);
  const [badge, telemetry, visited, members, carLegend] = ["badge", "telemetry", "visited", "members", "car-legend"].map(out);
  let scene = null; // the run's track, as drawn
  let replayScene = null; // the replayed episode's track, as drawn
  let memberTableAt = 0;

  run.subscribe((state, changed) => {
    if (changed.includes("track")) {
      scene = sceneOf(canvas, state.track);
      // Keys are "seed-<seed>", "race-<seed>-<serial>" or "train-<episode>".
      const [kind, seed] = state.track.key.split("-");
      canvas.dataset.seed = kind === "train" ? "" : seed;
    }
    if (changed.includes("replay") && state.replay) replayScene = sceneOf(canvas, state.replay.geometry);
    if (changed.includes("raceOver") && state.raceOver) telemetry.dataset.termination = state.raceOver.termination;
  });

  function draw(now) {
    const state = run.get();
    const shape = state.library?.shape;
    const replaying = state.replay && shape && state.running === "train" && settings.get().sim === "max" &&
      now - state.liveFrameAt > LIVE_FRESH_MS;
    if (replaying) drawReplay(now, state);
    else if (scene && shape) {
      const live = state.frame && state.frame.key === scene.key ? state.frame : null;
      const cars = live ? carsFromViews(live.views, state.library.fields) : [];
      const narrow = canvas.clientWidth < NARROW_TRACK_PX;
      drawFrame(canvas, scene, shape, cars, { camera: settings.get().camera, touched: live?.touched, memberBars: !narrow });
      showMemberTable(narrow ? cars.find((c) => c.members.length) : null);
      showFrame(live, cars, state);
      if (live?.scene) drawScene(sceneFigure.querySelector("canvas"), live.scene);
      root.dataset.ready = "track";
    }
  }

  /** Each member's proposal as text under the track (narrow screens). */
  function showMemberTable(car) {
    if (!car) {
      if (members.childElementCount) members.replaceChildren();
      return;
    }
    const now = performance.now();
    if (now - memberTableAt < MEMBER_TABLE_MS) return;
    memberTableAt = now;
    members.replaceChildren(memberTable(car));
  }

  /** The latest finished episode, replayed with the line it drove, while training runs flat out. */
  function drawReplay(now, state) {
    let replay = state.replay;
    const ticksPerS = state.library.catalogue.constants.ticksPerS;
    let tick = Math.floor(((now - replay.startedAt) / 1000) * ticksPerS * REPLAY_SPEED);
    if (tick > replay.path.length / 3 + REPLAY_HOLD_TICKS && state.nextReplay) {
      run.set({ replay: { ...state.nextReplay, startedAt: performance.now() }, nextReplay: null });
      replay = run.get().replay;
      tick = 0;
    }
    const p = replay.path;
    const ticks = p.length / 3;
    const i = Math.max(0, Math.min(tick, ticks - 1));
    const car = { x: p[3 * i], y: p[3 * i + 1], angle: p[3 * i + 2], steer: 0, id: 0, members: [], mean: [0, 0] };
    drawFrame(canvas, replayScene, state.library.shape, ticks ? [car] : [],
      { camera: settings.get().camera, path: { points: p, upTo: i } });
    showCarLegend(carLegend, state.library.shape, null);
    legend.hidden = true;
    sceneFigure.hidden = true;
    badge.dataset.kind = "live";
    badge.dataset.replay = String(replay.episode);
    badge.textContent = `training live · episode ${state.logs.length + 1} · replaying episode ${replay.episode} at ${REPLAY_SPEED}×`;
    const log = state.logs.find((l) => l.episode + 1 === replay.episode);
    telemetry.textContent = log ? `replay of episode ${replay.episode}: ${log.length} ticks, gym ${log.gym_score.toFixed(0)}, ` +
      `${Math.round(100 * log.tiles_fraction)} % of the tiles, ended: ${ENDINGS[log.termination] ?? log.termination}` : "";
    telemetry.dataset.mode = "replay";
    visited.textContent = "";
    root.dataset.ready = "track";
  }

  /** The badge, legends and telemetry of the live frame (null: none on this track yet). */
  function showFrame(live, cars, state) {
    delete badge.dataset.replay;
    showCarLegend(carLegend, state.library.shape, cars.length ? live : null);
    const running = state.running;
    if (!state.frame) {
      // No frame at all (a reset run's, or one that training replaced): nothing to report.
      for (const o of [visited, telemetry]) if (o.textContent) o.textContent = "";
    }
    if (!live || !cars.length) {
      badge.textContent = running === "train" ? "training live · drawing every Nth episode" : "";
      badge.dataset.kind = running === "train" ? "live" : "";
      legend.hidden = true;
      return;
    }
    const car = cars[0];
    const { kind, text } = frameBadge(live, running, state.watching, root.classList.contains("er-watch-only"));
    badge.dataset.kind = kind;
    badge.textContent = text;
    legend.hidden = !cars.some((c) => c.members.length);
    sceneFigure.hidden = !(live.scene);
    const tiles = scene.geometry.tileCount;
    visited.textContent = `visited ${car.visited} / ${tiles} tiles`;
    visited.dataset.visited = String(car.visited);
    visited.dataset.tiles = String(tiles);
    telemetry.textContent = `${car.speed.toFixed(1)} m/s · step ${live.steps}` +
      (live.termination !== "Running" ? ` · ended: ${ENDINGS[live.termination] ?? live.termination}` : "") +
      (live.mode === "drive" && running === "drive" && live.steps === 0 ? " · arrows or WASD to drive, R restarts" : "");
    Object.assign(telemetry.dataset, {
      x: car.x.toFixed(3), y: car.y.toFixed(3), angle: car.angle.toFixed(4),
      speed: car.speed.toFixed(3), steps: String(live.steps), mode: live.mode,
    });
  }

  return { draw };
}
