// Draws the track overview in gym CarRacing's colours: grass checkerboard, road tiles, red/white
// kerbs and the car. Everything is drawn in world metres (x right, y up) through one transform.

const GRASS = "rgb(102, 204, 102)";
const GRASS_LIGHT = "rgb(102, 230, 102)";
const KERB_RED = "rgb(255, 0, 0)";
const KERB_WHITE = "rgb(255, 255, 255)";
const CAR = "rgb(204, 0, 0)";
const FLOATS_PER_QUAD = 8;
// gym: GRASS_DIM = PLAYFIELD / 20, squares in a checkerboard.
const GRASS_SQUARES_PER_HALF = 20;
// Margin around the track's bounding box, metres.
const VIEW_MARGIN_M = 12;
// gym car hull: 4.4 m long (body y from -1.8 to 2.6), about 2.4 m wide.
const CAR_HALF_WIDTH_M = 1.2;
const CAR_REAR_M = -1.8;
const CAR_FRONT_M = 2.6;
// At overview scale the car is a few pixels; draw it this much larger so it can be seen.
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
  const dim = playfield / GRASS_SQUARES_PER_HALF;
  // Beyond the playfield too, so the canvas never shows a blank edge.
  const reach = 2 * playfield;
  ctx.fillStyle = GRASS;
  ctx.fillRect(-reach, -reach, 2 * reach, 2 * reach);
  ctx.fillStyle = GRASS_LIGHT;
  for (let i = -2 * GRASS_SQUARES_PER_HALF; i < 2 * GRASS_SQUARES_PER_HALF; i++) {
    for (let j = -2 * GRASS_SQUARES_PER_HALF; j < 2 * GRASS_SQUARES_PER_HALF; j++) {
      if ((i + j) % 2 === 0) ctx.fillRect(i * dim, j * dim, dim, dim);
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

/** Draws one car at pose { x, y, angle } (metres, radians; body forward is +y as in Box2D). */
export function drawCar(ctx, pose) {
  ctx.save();
  ctx.translate(pose.x, pose.y);
  ctx.rotate(pose.angle);
  ctx.scale(CAR_OVERVIEW_ZOOM, CAR_OVERVIEW_ZOOM);
  ctx.fillStyle = CAR;
  ctx.strokeStyle = "rgb(40, 0, 0)";
  ctx.lineWidth = 0.25;
  ctx.beginPath();
  ctx.rect(-CAR_HALF_WIDTH_M, CAR_REAR_M, 2 * CAR_HALF_WIDTH_M, CAR_FRONT_M - CAR_REAR_M);
  ctx.fill();
  ctx.stroke();
  // Windscreen, so the heading reads at a glance.
  ctx.fillStyle = "rgb(30, 30, 30)";
  ctx.fillRect(-0.8 * CAR_HALF_WIDTH_M, 0.9, 1.6 * CAR_HALF_WIDTH_M, 0.8);
  ctx.restore();
}

/** Draws the whole scene: grass, road, kerbs, then each car pose in `cars`. */
export function drawScene(canvas, view, geometry, cars) {
  const ctx = canvas.getContext("2d");
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  toWorld(ctx, canvas, view);
  drawGrass(ctx, geometry.playfieldM);
  drawRoad(ctx, geometry);
  for (const pose of cars) drawCar(ctx, pose);
  ctx.setTransform(1, 0, 0, 1, 0, 0);
}
