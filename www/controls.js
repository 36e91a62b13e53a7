// Keyboard driving, as in gym's car_racing.py play loop: arrows or WASD; left/right steer fully,
// up is full gas, down brakes at 0.8 (below the 0.9 at which the wheels lock).

const BRAKE = 0.8;
const KEYS = {
  ArrowLeft: "left", KeyA: "left",
  ArrowRight: "right", KeyD: "right",
  ArrowUp: "gas", KeyW: "gas",
  ArrowDown: "brake", KeyS: "brake",
};

/**
 * Listens on `target` for driving keys; returns { action(), active() } where action() is the
 * current [steer, gas, brake] and active() says whether any driving key has been pressed yet.
 */
export function keyboardDriver(target) {
  const held = new Set();
  let touched = false;
  function onKey(event, down) {
    const control = KEYS[event.code];
    // Arrow keys in the seed field edit the seed, not the car.
    if (!control || event.target instanceof HTMLInputElement) return;
    event.preventDefault();
    touched = true;
    if (down) held.add(control);
    else held.delete(control);
  }
  target.addEventListener("keydown", (e) => onKey(e, true));
  target.addEventListener("keyup", (e) => onKey(e, false));
  // Keys released while the tab was in the background never send keyup.
  target.addEventListener("blur", () => held.clear());
  return {
    action: () => [
      (held.has("right") ? 1 : 0) - (held.has("left") ? 1 : 0),
      held.has("gas") ? 1 : 0,
      held.has("brake") ? BRAKE : 0,
    ],
    active: () => touched,
  };
}
