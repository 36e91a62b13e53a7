// Entry point: loads the wasm module, keeps the URL hash and the seed control in step with the
// state, draws the track for the current seed, and drives car 0 from the keyboard at the env's
// own rate (50 steps per simulated second) once a driving key is pressed.
import init, { WasmEnv, carShape } from "./pkg/ensemble_racer.js";
import { keyboardDriver } from "./controls.js";
import { drawFrame, overviewView, trackLayer } from "./render.js";
import { hashFromState, randomSeed, stateFromHash } from "./state.js";

// gym's FPS: one env step is 20 ms of simulated time.
const STEP_MS = 20;
// After a stall (background tab, debugger) simulate at most this much at once.
const MAX_CATCH_UP_MS = 250;
// Manual driving is not cut at gym's 1000-step TimeLimit: an hour of simulated time.
const PLAY_MAX_STEPS = 50 * 3600;

const canvas = document.getElementById("track");
const seedInput = document.getElementById("seed");
const info = document.getElementById("track-info");
const telemetry = document.getElementById("telemetry");
const errorBox = document.getElementById("error");

const wasm = await init();
const shape = carShape();
const field = Object.fromEntries(WasmEnv.carStateFields().map((name, i) => [name, i]));
const env = new WasmEnv({ max_steps: PLAY_MAX_STEPS });
const driver = keyboardDriver(window);
let scene = null;
// A new WasmEnv starts on seed 0.
let seed = 0;
let done = false;

function showError(message) {
  errorBox.textContent = message;
  errorBox.hidden = false;
}

/** Draws the env's current track into the cached layer and shows its summary. */
function loadScene() {
  const geometry = env.geometry();
  const snapshot = {
    tiles: geometry.tiles,
    kerbs: geometry.kerbs,
    kerbRed: geometry.kerbRed,
    playfieldM: geometry.playfieldM,
  };
  const view = overviewView(canvas, snapshot.tiles);
  scene = { view, layer: trackLayer(canvas, view, snapshot) };
  info.textContent = `${geometry.tileCount} tiles · ${geometry.lengthM.toFixed(0)} m · ` +
    `${geometry.attempts} attempt${geometry.attempts === 1 ? "" : "s"}`;
  geometry.free();
  canvas.dataset.seed = String(seed);
}

/** Resets the env on the track of `newSeed`; a seed the facade rejects leaves the old episode. */
function startEpisode(newSeed) {
  try {
    env.reset(newSeed);
  } catch (err) {
    showError(err.message);
    return;
  }
  errorBox.hidden = true;
  seed = newSeed;
  done = false;
  loadScene();
}

/** Car poses from the env's state buffer, read in place through a view of wasm memory. */
function carPoses() {
  const state = new Float64Array(wasm.memory.buffer, env.statePtr(), env.stateLen());
  const stride = state.length / env.numCars;
  return Array.from({ length: env.numCars }, (_, id) => {
    const s = state.subarray(id * stride, (id + 1) * stride);
    return {
      id,
      x: s[field.x_m],
      y: s[field.y_m],
      angle: s[field.angle_rad],
      speed: s[field.speed_m_per_s],
      steer: s[field.steer_angle_rad],
    };
  });
}

function showTelemetry(car) {
  const hint = done
    ? `episode over (${env.termination}) · R restarts`
    : driver.active() ? "" : "arrows or WASD to drive";
  telemetry.textContent = [`${car.speed.toFixed(1)} m/s`, `step ${env.steps}`,
    `return ${env.totalReward(0).toFixed(1)}`, hint].filter(Boolean).join(" · ");
  // Read by the browser tests.
  Object.assign(telemetry.dataset, {
    x: car.x.toFixed(3), y: car.y.toFixed(3), angle: car.angle.toFixed(4),
    speed: car.speed.toFixed(3), steps: String(env.steps),
  });
}

let last = performance.now();
let pending = 0;
function frame(now) {
  pending = driver.active() && !done ? pending + Math.min(now - last, MAX_CATCH_UP_MS) : 0;
  last = now;
  try {
    for (; pending >= STEP_MS && !done; pending -= STEP_MS) {
      done = env.step(Float32Array.from(driver.action()));
    }
  } catch (err) {
    showError(err.message);
    done = true;
  }
  const cars = carPoses();
  drawFrame(canvas, scene.view, scene.layer, shape, cars);
  showTelemetry(cars[0]);
  document.documentElement.dataset.ready = "track";
  requestAnimationFrame(frame);
}

function applyHash() {
  const state = stateFromHash(location.hash);
  seedInput.value = String(state.seed);
  startEpisode(state.seed);
}

seedInput.addEventListener("change", () => {
  location.hash = hashFromState({ seed: Number(seedInput.value) });
});
document.getElementById("new-track").addEventListener("click", () => {
  location.hash = hashFromState({ seed: randomSeed() });
});
window.addEventListener("keydown", (event) => {
  if (event.code === "KeyR" && event.target === document.body) startEpisode(seed);
});
window.addEventListener("hashchange", applyHash);
loadScene();
applyHash();
requestAnimationFrame(frame);
