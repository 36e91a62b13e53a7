// The status lines under the track and the error box, written from the run store: the run's
// episodes and time left, the worker's rates, the speed cap in force, the track on screen.
import { duration } from "./layout.js";

/** How many of the latest episodes the time estimate takes the episode length from. */
const LENGTH_WINDOW = 50;

/**
 * Seconds the run's remaining episodes take: the episodes left × the mean length (env steps) of
 * the last LENGTH_WINDOW episodes ÷ the env steps per second of the whole run so far. Both means
 * move slowly, so the estimate does not jump as a one-second rate does; it assumes episodes stay
 * as long as they are now (a learning agent's grow, so it tends to be low). NaN before any
 * episode or any measured second.
 */
export function timeLeft({ episodesLeft, logs, steps, trainSeconds }) {
  const recent = logs.slice(-LENGTH_WINDOW);
  const stepsPerS = steps / trainSeconds;
  if (!recent.length || !(stepsPerS > 0)) return NaN;
  const length = recent.reduce((sum, l) => sum + l.length, 0) / recent.length;
  return (episodesLeft * length) / stepsPerS;
}

/** Keeps `root`'s status outputs and error box in step with `run`. */
export function statusView(root, run) {
  const out = (name) => root.querySelector(`[data-out=${name}]`);
  const [episodes, eta, rate, cap, trackInfo] = ["episodes", "eta", "rate", "cap", "track-info"].map(out);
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

  /** The time trained and, while training, the time the remaining episodes take (see timeLeft). */
  function showEta({ running, trainerConfig, trainStats, logs }) {
    const total = trainerConfig?.episodes;
    if (!total || !trainStats) {
      eta.textContent = "";
      return;
    }
    const trained = `trained for ${duration(trainStats.trainSeconds)}`;
    const left = timeLeft({ episodesLeft: Math.max(0, total - logs.length), logs, ...trainStats });
    eta.textContent = running === "train" && Number.isFinite(left) && left > 0
      ? `${trained} · about ${duration(left)} left at the current episode length`
      : trained;
    eta.dataset.secondsLeft = Number.isFinite(left) ? left.toFixed(1) : "";
  }

  /** The worker's rates while it trains; nothing while it does not (a paused run has no rate). */
  function showRate(stats, running) {
    if (!stats || !stats.training || running !== "train") {
      rate.textContent = "";
      return;
    }
    const perS = stats.episodesPerS;
    rate.textContent = `worker: ${Math.round(stats.stepsPerS)} steps/s · ${perS < 1 ? perS.toFixed(2) : perS.toFixed(1)} episodes/s`;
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
    if (has("trainStats", "running")) showRate(state.trainStats, state.running);
    if (has("workerCap")) showCap(state.workerCap);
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
