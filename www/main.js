// Entry point: loads the wasm module, keeps the URL hash and the seed control in step with the
// state, and draws the track for the current seed.
import init, { carShape, trackGeometry } from "./pkg/ensemble_racer.js";
import { drawScene, overviewView } from "./render.js";
import { hashFromState, randomSeed, stateFromHash } from "./state.js";

const canvas = document.getElementById("track");
const seedInput = document.getElementById("seed");
const info = document.getElementById("track-info");
const errorBox = document.getElementById("error");

function showError(message) {
  errorBox.textContent = message;
  errorBox.hidden = false;
}

function showTrack(seed) {
  let geometry;
  try {
    geometry = trackGeometry(seed);
  } catch (err) {
    showError(err.message);
    return;
  }
  errorBox.hidden = true;
  const [x, y, angle] = geometry.start;
  const snapshot = {
    tiles: geometry.tiles,
    kerbs: geometry.kerbs,
    kerbRed: geometry.kerbRed,
    playfieldM: geometry.playfieldM,
  };
  drawScene(canvas, overviewView(canvas, snapshot.tiles), snapshot, shape, [{ x, y, angle, id: 0 }]);
  info.textContent = `${geometry.tileCount} tiles · ${geometry.lengthM.toFixed(0)} m · ` +
    `${geometry.attempts} attempt${geometry.attempts === 1 ? "" : "s"}`;
  geometry.free();
  // Lets the browser tests wait for a drawn frame rather than a fixed delay.
  canvas.dataset.seed = String(seed);
  document.documentElement.dataset.ready = "track";
}

function applyHash() {
  const state = stateFromHash(location.hash);
  seedInput.value = String(state.seed);
  showTrack(state.seed);
}

function setSeed(seed) {
  location.hash = hashFromState({ seed });
}

await init();
const shape = carShape();
seedInput.addEventListener("change", () => setSeed(Number(seedInput.value)));
document.getElementById("new-track").addEventListener("click", () => setSeed(randomSeed()));
window.addEventListener("hashchange", applyHash);
applyHash();
