// Draws the track in gym CarRacing's colours (docs/env.md §6.2): field and grass patches, road tiles,
// red/white kerbs, visited tiles, the cars with steered front wheels and, for cars an agent
// drives, each ensemble member's proposed action beside the executed mean. Two cameras: the whole
// track (cached in an offscreen layer) or a chase camera behind the first car. Everything is
// drawn in world metres (x right, y up) through one transform.

const OUTSIDE = "rgb(0, 0, 0)";
const FIELD = "rgb(102, 204, 102)";
const GRASS_PATCH = "rgb(102, 230, 102)";
const KERB_RED = "rgb(255, 0, 0)";
const KERB_WHITE = "rgb(255, 255, 255)";
const VISITED = "rgba(70, 120, 230, 0.35)";
const WHEEL = "rgb(0, 0, 0)";
const PATH = "rgba(255, 235, 59, 0.95)";
export const MEMBER_COLOURS = ["#ffb300", "#00acc1", "#ab47bc", "#7cb342", "#f4511e", "#3949ab", "#d81b60", "#6d4c41"];
// Spec §6.2: patches of side PLAYFIELD / 20 at every other cell in x and in y.
const GRASS_CELLS_PER_HALF = 20;
// Margin around the track's bounding box, metres.
const VIEW_MARGIN_M = 12;
// At overview scale a 4.4 m car is a few pixels; draw it this much larger so it can be seen, and
// on a small screen (a phone) larger still, so that it is at least CAR_MIN_CSS_PX long there.
const CAR_OVERVIEW_ZOOM = 3;
const CAR_LENGTH_M = 4.4;
const CAR_MIN_CSS_PX = 16;
// Chase camera: pixels per metre, and where the car sits (share of the height from the top).
const CHASE_SCALE = 7;
const CHASE_CAR_AT = 0.7;
// Arrow of a proposed action: length at full gas and the angle of full steer, in the car frame.
const ARROW_M = 12;
const ARROW_STEER_RAD = Math.PI / 4;

/** gym tints every third tile slightly lighter: road_color + 0.01 * (i % 3) * 255. */
function roadColour(i) {
  const c = 102 + Math.round(2.55 * (i % 3));
  return `rgb(${c}, ${c}, ${c})`;
}

/** Quad `q` of a track's flat array, `stride` (the track event's `floatsPerQuad`) numbers each. */
function quadPath(ctx, flat, stride, q) {
  const o = q * stride;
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

/** A view that fits the whole track in the canvas: { scale (px per m), cx, cy (world centre) }. */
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

/** Chase camera: the car near the bottom, pointing up the screen. */
function toChase(ctx, canvas, car) {
  ctx.setTransform(1, 0, 0, 1, canvas.width / 2, canvas.height * CHASE_CAR_AT);
  ctx.scale(CHASE_SCALE, -CHASE_SCALE);
  ctx.rotate(-car.angle);
  ctx.translate(-car.x, -car.y);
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
  const { tiles, kerbs, kerbRed, floatsPerQuad } = geometry;
  for (let q = 0; q < tiles.length / floatsPerQuad; q++) {
    quadPath(ctx, tiles, floatsPerQuad, q);
    ctx.fillStyle = roadColour(q);
    ctx.fill();
    // Hairline of the same colour hides the anti-aliasing seams between neighbouring tiles.
    ctx.strokeStyle = ctx.fillStyle;
    ctx.lineWidth = 0.3;
    ctx.stroke();
  }
  for (let k = 0; k < kerbRed.length; k++) {
    quadPath(ctx, kerbs, floatsPerQuad, k);
    ctx.fillStyle = kerbRed[k] ? KERB_RED : KERB_WHITE;
    ctx.fill();
  }
}

function drawVisited(ctx, geometry, touched) {
  if (!touched) return;
  ctx.fillStyle = VISITED;
  for (let q = 0; q < touched.length; q++) {
    if (!touched[q]) continue;
    quadPath(ctx, geometry.tiles, geometry.floatsPerQuad, q);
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

/** The hull colour of car `id` (the legend and ranking use it too). */
export function carColour(shape, id) {
  return rgb(shape.colors[id % shape.colors.length]);
}

/** One proposed action as an arrow from the car's nose, in the hull frame (forward = +y). */
function actionArrow(ctx, steer, axis, colour, width) {
  // Positive steer is to the right, which is clockwise: a negative angle in the hull frame.
  const a = -steer * ARROW_STEER_RAD;
  const len = ARROW_M * (0.35 + 0.65 * Math.abs(axis));
  const [dx, dy] = [-Math.sin(a) * len, Math.cos(a) * len];
  const [x0, y0] = [0, 2.8];
  ctx.strokeStyle = colour;
  ctx.fillStyle = colour;
  ctx.lineWidth = width;
  ctx.setLineDash(axis < 0 ? [0.8, 0.6] : []); // dashed: braking
  ctx.beginPath();
  ctx.moveTo(x0, y0);
  ctx.lineTo(x0 + dx, y0 + dy);
  ctx.stroke();
  ctx.setLineDash([]);
  const ux = dx / len;
  const uy = dy / len;
  ctx.beginPath();
  ctx.moveTo(x0 + dx + ux * 1.2, y0 + dy + uy * 1.2);
  ctx.lineTo(x0 + dx - uy * 0.8, y0 + dy + ux * 0.8);
  ctx.lineTo(x0 + dx + uy * 0.8, y0 + dy - ux * 0.8);
  ctx.closePath();
  ctx.fill();
}

/**
 * Draws one car (pose { x, y, angle, steer, id, members: [[steer, axis], …], mean }) with the
 * wheels and hull of `shape` (the facade's carShape()); the front wheels turn by steer.
 */
function drawCar(ctx, shape, car, zoom) {
  ctx.save();
  ctx.translate(car.x, car.y);
  ctx.rotate(car.angle);
  ctx.scale(zoom, zoom);
  if (car.members.length) {
    // The mean underneath, wide and pale, so that members agreeing with it stay visible on top.
    actionArrow(ctx, car.mean[0], car.mean[1], "rgba(255, 255, 255, 0.85)", 0.9);
    car.members.forEach(([s, a], k) => actionArrow(ctx, s, a, MEMBER_COLOURS[k % MEMBER_COLOURS.length], 0.3));
  }
  ctx.fillStyle = WHEEL;
  shape.wheels.forEach((wheel, i) => {
    const cx = wheel.reduce((sum, p) => sum + p[0], 0) / wheel.length;
    const cy = wheel.reduce((sum, p) => sum + p[1], 0) / wheel.length;
    ctx.save();
    ctx.translate(cx, cy);
    if (i < 2) ctx.rotate(car.steer ?? 0);
    polygonPath(ctx, wheel.map(([x, y]) => [x - cx, y - cy]));
    ctx.fill();
    ctx.restore();
  });
  ctx.fillStyle = carColour(shape, car.id);
  for (const polygon of shape.hull) {
    polygonPath(ctx, polygon);
    ctx.fill();
  }
  ctx.restore();
}

/** Grass, road and kerbs once into an offscreen canvas the size of `canvas` (overview camera). */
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

/**
 * One frame. `scene` is { geometry, view, layer } for the current track; `cars` come from
 * carsFromViews; `camera` is "overview" or "chase"; `touched` marks visited tiles.
 */
export function drawFrame(canvas, scene, shape, cars, { camera, touched, path, memberBars = true }) {
  const ctx = canvas.getContext("2d");
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  if (camera === "chase" && cars.length) {
    toChase(ctx, canvas, cars[0]);
    drawGrass(ctx, scene.geometry.playfieldM);
    drawRoad(ctx, scene.geometry);
  } else {
    ctx.drawImage(scene.layer, 0, 0);
    toWorld(ctx, canvas, scene.view);
  }
  drawVisited(ctx, scene.geometry, touched);
  if (path) drawPath(ctx, path.points, path.upTo);
  const zoom = camera === "chase" ? 1 : overviewZoom(canvas, scene.view);
  for (let i = cars.length - 1; i >= 0; i--) drawCar(ctx, shape, cars[i], zoom);
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  const ensemble = cars.find((c) => c.members.length);
  if (ensemble && memberBars) drawMemberBars(ctx, canvas, ensemble);
}

/** How much larger than life the overview draws a car (CAR_OVERVIEW_ZOOM, more on small screens). */
export function overviewZoom(canvas, view) {
  const cssPerPixel = canvas.clientWidth / canvas.width || 1;
  return Math.max(CAR_OVERVIEW_ZOOM, CAR_MIN_CSS_PX / (CAR_LENGTH_M * view.scale * cssPerPixel));
}

/** The line a replayed car has driven: its poses (x, y, angle per tick) up to tick `upTo`. */
function drawPath(ctx, points, upTo) {
  const n = Math.min(points.length / 3, upTo + 1);
  if (n < 2) return;
  ctx.save();
  ctx.strokeStyle = PATH;
  ctx.lineWidth = 1.6;
  ctx.lineJoin = "round";
  ctx.beginPath();
  ctx.moveTo(points[0], points[1]);
  for (let i = 1; i < n; i++) ctx.lineTo(points[3 * i], points[3 * i + 1]);
  ctx.stroke();
  ctx.restore();
}

/**
 * Each member's proposal as two bars (steer, gas/brake axis; both −1…1 around a centre line) in
 * the top-right corner, the executed mean last: the arrows overlap when the members agree.
 */
function drawMemberBars(ctx, canvas, car) {
  const rows = [...car.members.map((m, k) => [`member ${k + 1}`, m, MEMBER_COLOURS[k % MEMBER_COLOURS.length]]),
    ["mean", car.mean, "#ffffff"]];
  const rowH = 22;
  const barW = 90;
  const w = 90 + 2 * barW + 30;
  const h = 26 + rows.length * rowH;
  const x0 = canvas.width - w - 12;
  const y0 = 12;
  ctx.fillStyle = "rgba(0, 0, 0, 0.6)";
  ctx.fillRect(x0, y0, w, h);
  ctx.font = "600 15px system-ui, sans-serif";
  ctx.fillStyle = "#fff";
  ctx.textBaseline = "middle";
  ctx.fillText("steer", x0 + 90 + barW / 2 - 18, y0 + 13);
  ctx.fillText("gas / brake", x0 + 100 + barW + barW / 2 - 38, y0 + 13);
  rows.forEach(([name, [steer, axis], colour], r) => {
    const y = y0 + 26 + r * rowH + rowH / 2;
    ctx.fillStyle = colour;
    ctx.font = "14px system-ui, sans-serif";
    ctx.fillText(name, x0 + 8, y);
    [[steer, x0 + 90], [axis, x0 + 100 + barW]].forEach(([v, bx]) => {
      const mid = bx + barW / 2;
      ctx.fillStyle = "rgba(255, 255, 255, 0.25)";
      ctx.fillRect(bx, y - 1, barW, 2);
      ctx.fillStyle = colour;
      ctx.fillRect(Math.min(mid, mid + (v * barW) / 2), y - 6, Math.abs((v * barW) / 2), 12);
      ctx.fillStyle = "#fff";
      ctx.fillRect(mid, y - 8, 1, 16);
    });
  });
}

/**
 * Car poses from a worker frame's flat views; `fields` maps each name of the facade's
 * carViewFields() to its offset, and the view of one car is fields' size long.
 */
export function carsFromViews(views, fields) {
  const stride = Object.keys(fields).length;
  const cars = [];
  for (let id = 0; (id + 1) * stride <= views.length; id++) {
    const v = (name) => views[id * stride + fields[name]];
    const k = v("members");
    const members = [];
    for (let m = 0; m < k; m++) members.push([v(`member_steer_${m}`), v(`member_axis_${m}`)]);
    cars.push({
      id, x: v("x_m"), y: v("y_m"), angle: v("angle_rad"), speed: v("speed_m_per_s"),
      steer: v("steer_angle_rad"), visited: v("visited_tiles"), speedCap: v("speed_cap_m_per_s"),
      members: k > 1 ? members : [], mean: [v("mean_steer"), v("mean_axis")], agent: k > 0,
    });
  }
  return cars;
}

/** Paints the agent's 84 × 96 RGB picture into `canvas` (84 rows of 96). */
export function drawScene(canvas, rgb) {
  const ctx = canvas.getContext("2d");
  const image = ctx.createImageData(96, 84);
  for (let i = 0, j = 0; i < rgb.length; i += 3, j += 4) {
    image.data[j] = rgb[i];
    image.data[j + 1] = rgb[i + 1];
    image.data[j + 2] = rgb[i + 2];
    image.data[j + 3] = 255;
  }
  ctx.putImageData(image, 0, 0);
}
