// The status lines under the track and the error box, written from the run store: the run's
// episodes, what the browser kept of it, the time left, the worker's rates, the speed cap in
// force, the track on screen.
import { duration } from "./layout.js";

/** Keeps `root`'s status outputs and error box in step with `run`. */
export function statusView(root, run) {
  const out = (name) => root.querySelector(`[data-out=${name}]`);
  const [episodes, persist, eta, rate, cap, trackInfo] = ["episodes", "persist", "eta", "rate", "cap", "track-info"].map(out);
  const errorBox = root.querySelector(".er-error");

  /** The run's progress line: episodes, the last one's result, whether the run has finished. */
  function showEpisodes({ logs, trainerConfig, finished, episodesNote }) {
    const last = logs[logs.length - 1];
    episodes.textContent = (last
      ? `${logs.length} / ${trainerConfig?.episodes ?? "?"} episodes trained · last: ${last.length} ticks, ` +
        `gym ${last.gym_score.toFixed(0)}, ${Math.round(100 * last.tiles_fraction)} % of the tiles` +
        (finished ? " · finished" : "")
      : "no training yet") + episodesNote;
    if (last) episodes.dataset.episodes = String(logs.length);
  }

  /** How long the run's remaining episodes take at the worker's measured rate. */
  function showEta({ running, trainerConfig, trainStats, logs }) {
    const total = trainerConfig?.episodes;
    const perS = trainStats?.episodesPerS;
    if (running !== "train" || !total || !(perS > 0)) {
      eta.textContent = "";
      return;
    }
    const left = Math.max(0, total - logs.length);
    eta.textContent = left ? `about ${duration(left / perS)} left at ${perS < 1 ? perS.toFixed(2) : perS.toFixed(1)} episodes/s` : "";
  }

  function showRate(stats) {
    if (!stats) {
      rate.textContent = "";
      return;
    }
    rate.textContent = `worker: ${stats.episodesPerS.toFixed(1)} episodes/s · ${Math.round(stats.stepsPerS)} steps/s`;
    rate.dataset.episodesPerS = stats.episodesPerS.toFixed(2);
    rate.dataset.stepsPerS = stats.stepsPerS.toFixed(0);
    rate.dataset.updatesPerS = stats.updatesPerS.toFixed(0);
    rate.dataset.steps = String(stats.steps);
    rate.dataset.updates = String(stats.updates);
  }

  function showCap(workerCap) {
    if (!workerCap) {
      cap.textContent = "";
      return;
    }
    const c = workerCap.speedCap;
    cap.dataset.cap = Number.isFinite(c) ? String(c) : "off";
    cap.textContent = `speed cap in force (worker): ${Number.isFinite(c) ? `${c} m/s` : "off"}`;
  }

  run.subscribe((state, changed) => {
    const has = (...keys) => keys.some((k) => changed.includes(k));
    if (has("logs", "finished", "trainerConfig", "episodesNote")) showEpisodes(state);
    if (has("running", "trainerConfig", "trainStats", "logs")) showEta(state);
    if (has("trainStats")) showRate(state.trainStats);
    if (has("workerCap")) showCap(state.workerCap);
    if (has("persistNote")) persist.textContent = state.persistNote;
    if (has("track")) {
      const t = state.track;
      trackInfo.textContent = `${t.tileCount} tiles · ${t.lengthM.toFixed(0)} m · ${t.attempts} attempt${t.attempts === 1 ? "" : "s"}`;
    }
    if (has("error")) {
      if (state.error !== null) errorBox.textContent = state.error;
      errorBox.hidden = state.error === null;
    }
  });
}
