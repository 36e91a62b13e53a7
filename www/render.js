// Draws the track overview in gym CarRacing's colours (spec §6.2): field and grass patches, road
// tiles, red/white kerbs and the cars. Everything is drawn in world metres (x right, y up) through one transform.

const OUTSIDE = "rgb(0, 0, 0)";
const FIELD = "rgb(102, 204, 102)";
const GRASS_PATCH = "rgb(102, 230, 102)";
const KERB_RED = "rgb(255, 0, 0)";
const KERB_WHITE = "rgb(255, 255, 255)";
const WHEEL = "rgb(0, 0, 0)";
const FLOATS_PER_QUAD = 8;
// Spec §6.2: patches of side PLAYFIELD / 20 at every other cell in x and in y.
const GRASS_CELLS_PER_HALF = 20;
// Margin around the track's bounding box, metres.
const VIEW_MARGIN_M = 12;
// At overview scale a 4.4 m car is a few pixels; draw it this much larger so it can be seen.
const CAR_OVERVIEW_ZOOM = 3;

/** gym tints every third tile slightly lighter: road_color + 0.01 * (i % 3) * 255. */
function roadColour(i) {
  const c = 102 + Math.round(2.55 * (i % 3));
  return `rgb(${c}, ${c}, ${c})`;
}

function quadPath(ctx, flat, q) {
  const o = q * FLOATS_PER_QUAD;
  ctx.beginPath();
  ctx.moveTo(flat[o], flat[o + 1]);
  ctx.lineTo(flat[o + 2], flat[o + 3]);
  ctx.lineTo(flat[o + 4], flat[o + 5]);
  ctx.lineTo(flat[o + 6], flat[o + 7]);
  ctx.closePath();
}

/** Bounding box of all tile corners, metres. */
function bounds(tiles) {
  let [minX, minY, maxX, maxY] = [Infinity, Infinity, -Infinity, -Infinity];
  for (let i = 0; i < tiles.length; i += 2) {
    minX = Math.min(minX, tiles[i]);
    maxX = Math.max(maxX, tiles[i]);
    minY = Math.min(minY, tiles[i + 1]);
    maxY = Math.max(maxY, tiles[i + 1]);
  }
  return { minX, minY, maxX, maxY };
}

/**
 * A view that fits the whole track in the canvas: { scale (px per m), cx, cy (world centre) }.
 * Computed once per track so the car can be redrawn every frame without refitting.
 */
export function overviewView(canvas, tiles) {
  const b = bounds(tiles);
  const w = b.maxX - b.minX + 2 * VIEW_MARGIN_M;
  const h = b.maxY - b.minY + 2 * VIEW_MARGIN_M;
  return {
    scale: Math.min(canvas.width / w, canvas.height / h),
    cx: (b.minX + b.maxX) / 2,
    cy: (b.minY + b.maxY) / 2,
  };
}

function toWorld(ctx, canvas, view) {
  ctx.setTransform(view.scale, 0, 0, -view.scale,
    canvas.width / 2 - view.scale * view.cx, canvas.height / 2 + view.scale * view.cy);
}

function drawGrass(ctx, playfield) {
  const k = playfield / GRASS_CELLS_PER_HALF;
  ctx.fillStyle = OUTSIDE;
  ctx.fillRect(-4 * playfield, -4 * playfield, 8 * playfield, 8 * playfield);
  ctx.fillStyle = FIELD;
  ctx.fillRect(-playfield, -playfield, 2 * playfield, 2 * playfield);
  ctx.fillStyle = GRASS_PATCH;
  for (let x = -GRASS_CELLS_PER_HALF; x < GRASS_CELLS_PER_HALF; x += 2) {
    for (let y = -GRASS_CELLS_PER_HALF; y < GRASS_CELLS_PER_HALF; y += 2) {
      ctx.fillRect(k * x, k * y, k, k);
    }
  }
}

function drawRoad(ctx, geometry) {
  const { tiles, kerbs, kerbRed } = geometry;
  for (let q = 0; q < tiles.length / FLOATS_PER_QUAD; q++) {
    quadPath(ctx, tiles, q);
    ctx.fillStyle = roadColour(q);
    ctx.fill();
    // Hairline of the same colour hides the anti-aliasing seams between neighbouring tiles.
    ctx.strokeStyle = ctx.fillStyle;
    ctx.lineWidth = 0.3;
    ctx.stroke();
  }
  for (let k = 0; k < kerbRed.length; k++) {
    quadPath(ctx, kerbs, k);
    ctx.fillStyle = kerbRed[k] ? KERB_RED : KERB_WHITE;
    ctx.fill();
  }
}

function polygonPath(ctx, points) {
  ctx.beginPath();
  ctx.moveTo(points[0][0], points[0][1]);
  for (const [x, y] of points.slice(1)) ctx.lineTo(x, y);
  ctx.closePath();
}

function rgb([r, g, b]) {
  return `rgb(${Math.round(255 * r)}, ${Math.round(255 * g)}, ${Math.round(255 * b)})`;
}

/**
 * Draws one car at pose { x, y, angle, steer, id } (metres, radians, hull frame forward = +y)
 * with the wheels and hull of `shape` (the facade's carShape()); the front wheels turn by steer.
 */
function drawCar(ctx, shape, pose) {
  ctx.save();
  ctx.translate(pose.x, pose.y);
  ctx.rotate(pose.angle);
  ctx.scale(CAR_OVERVIEW_ZOOM, CAR_OVERVIEW_ZOOM);
  ctx.fillStyle = WHEEL;
  shape.wheels.forEach((wheel, i) => {
    const front = i < 2;
    const cx = wheel.reduce((sum, p) => sum + p[0], 0) / wheel.length;
    const cy = wheel.reduce((sum, p) => sum + p[1], 0) / wheel.length;
    ctx.save();
    ctx.translate(cx, cy);
    if (front) ctx.rotate(pose.steer ?? 0);
    polygonPath(ctx, wheel.map(([x, y]) => [x - cx, y - cy]));
    ctx.fill();
    ctx.restore();
  });
  ctx.fillStyle = rgb(shape.colors[(pose.id ?? 0) % shape.colors.length]);
  for (const polygon of shape.hull) {
    polygonPath(ctx, polygon);
    ctx.fill();
  }
  ctx.restore();
}

/**
 * Draws grass, road and kerbs once into an offscreen canvas the size of `canvas`, so a frame
 * only has to copy it and add the cars.
 */
export function trackLayer(canvas, view, geometry) {
  const layer = document.createElement("canvas");
  layer.width = canvas.width;
  layer.height = canvas.height;
  const ctx = layer.getContext("2d");
  toWorld(ctx, layer, view);
  drawGrass(ctx, geometry.playfieldM);
  drawRoad(ctx, geometry);
  return layer;
}

/** Draws one frame: the track layer, then each car pose in `cars` with `shape`. */
export function drawFrame(canvas, view, layer, shape, cars) {
  const ctx = canvas.getContext("2d");
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.drawImage(layer, 0, 0);
  toWorld(ctx, canvas, view);
  for (const pose of cars) drawCar(ctx, shape, pose);
  ctx.setTransform(1, 0, 0, 1, 0, 0);
}
