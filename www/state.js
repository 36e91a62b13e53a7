// The page's UI state and its (de)serialisation to the URL hash, so a link reproduces the view.
// Controls read and write this state; they never talk to each other.

const DEFAULT_SEED = 0;

/**
 * Reads the state from a location hash like "#seed=42"; missing fields get defaults. Values are
 * not range-checked here: the wasm facade rejects a bad seed with a message the page shows.
 */
export function stateFromHash(hash) {
  const params = new URLSearchParams(hash.replace(/^#/, ""));
  return { seed: params.has("seed") ? Number(params.get("seed")) : DEFAULT_SEED };
}

/** The hash that stateFromHash reads back into `state`. */
export function hashFromState(state) {
  return `#seed=${state.seed}`;
}

/** A fresh random seed, short enough to read and type back. */
export function randomSeed() {
  return Math.floor(Math.random() * 2 ** 32);
}
