// Hand-drawn canvas charts: the live learning curves (one panel per metric, raw points and a
// moving average) and the Fig. 4 state→action panels after an evaluation. No chart library:
// four panels of lines need ~150 lines, nothing to download, and redraw in well under a
// millisecond.

// Text colours, on the charts' white: at least 4.5:1 (WCAG AA) even at 10–11 px. MUTED is the
// page's --muted.
export const TEXT_COLOURS = { ink: "#1d232a", muted: "#5b6570", mark: "#4d5660" };
const INK = TEXT_COLOURS.ink;
const MUTED = TEXT_COLOURS.muted;
const GRID = "#e3e6e1";
const RAW = "rgba(70, 120, 230, 0.35)";
const AVG = "#c62828";
const MOVING_AVERAGE = 20;

/** The learning-curve panels: which EpisodeLog field each plots. */
export const CURVES = [
  { key: "gym_score", title: "Gym score" },
  // A lap is every tile visited (the library's own test), so its mean is the share of laps.
  { key: "laps", title: "Laps finished, %", value: (l) => (l.tiles_fraction >= 1 ? 100 : 0) },
  { key: "tiles", title: "Tiles visited, %", value: (l) => 100 * l.tiles_fraction },
  { key: "length", title: "Length, ticks" },
  { key: "mean_speed", title: "Mean speed, m/s" },
  { key: "stage_reward", title: "Stage reward" },
];
const GHOST_COLOURS = ["#7b8794", "#b08968", "#8e7cc3", "#6aa84f", "#e69138", "#45818e"];
const MARK = "rgba(29, 35, 42, 0.55)";
/** Marks whose lines are closer than this share one label. */
export const MARK_GAP_PX = 12;

/**
 * The labels of marks [{ x, label }] whose lines `px(x)` lands on: a mark less than MARK_GAP_PX
 * right of the previous label's line joins that label, which moves to it and names the latest
 * mark (the setting in force) and how many more it stands for. Returns [{ px, label }].
 */
export function markLabels(marks, px, gap = MARK_GAP_PX) {
  const groups = [];
  for (const m of marks.map((m) => ({ px: px(m.x), label: m.label })).sort((a, b) => a.px - b.px)) {
    const last = groups[groups.length - 1];
    if (last && m.px - last.px < gap) last.marks.push(m);
    else groups.push({ marks: [m] });
    groups[groups.length - 1].px = m.px;
  }
  return groups.map(({ px, marks }) => ({
    px, label: marks.length === 1 ? marks[0].label : `${marks[marks.length - 1].label} and ${marks.length - 1} more`,
  }));
}
const PANEL_MIN_PX = 180;

/** Trailing mean over the last `n` values. */
export function movingAverage(values, n = MOVING_AVERAGE) {
  const out = [];
  let sum = 0;
  values.forEach((v, i) => {
    sum += v;
    if (i >= n) sum -= values[i - n];
    out.push(sum / Math.min(i + 1, n));
  });
  return out;
}

function niceRange(lo, hi) {
  if (!Number.isFinite(lo) || !Number.isFinite(hi)) return [0, 1];
  if (lo === hi) return [lo - 1, hi + 1];
  const pad = (hi - lo) * 0.05;
  return [lo - pad, hi + pad];
}

function fmt(v) {
  const a = Math.abs(v);
  if (a >= 1e4) return `${(v / 1000).toFixed(0)}k`;
  if (a >= 100) return v.toFixed(0);
  if (a >= 1) return v.toFixed(1);
  return v.toFixed(2);
}

/** Sizes the canvas backing store to its CSS box (crisp on high-DPI screens); returns the 2-D context. */
function context(canvas) {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
  const h = Math.max(1, Math.round(canvas.clientHeight * dpr));
  if (canvas.width !== w || canvas.height !== h) {
    canvas.width = w;
    canvas.height = h;
  }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  return { ctx, w: w / dpr, h: h / dpr };
}

/**
 * One panel: axes, title, and series [{ xs, ys, colour, width, dots, dash, tag }] in a box of the
 * canvas (`dash`: a line-dash pattern; `tag`: a label written at the line's last point).
 * `xRange`/`yRange` fix the axes (else fitted to the data, with a margin). The labels name the
 * data's own extremes where the axis is fitted (the first and last episode, the lowest and
 * highest value), at their positions, and the ends of a fixed axis; `yLabels` [lo, hi] names
 * other values instead (a padded fixed axis), `xWhole` writes x as whole numbers. An `empty`
 * panel shows its message and no numbers.
 */
function panel(ctx, box, title, series, { xRange, yRange, yLabels, zeroLine, empty, xWhole, marks = [] } = {}) {
  const { x, y, w, h } = box;
  const left = x + 38;
  const right = x + w - 6;
  const top = y + 18;
  const bottom = y + h - 16;
  const xs = series.flatMap((s) => s.xs);
  const ys = series.flatMap((s) => s.ys).filter(Number.isFinite);
  const [x0, x1] = xRange ?? niceRange(Math.min(...xs), Math.max(...xs));
  const [y0, y1] = yRange ?? niceRange(Math.min(...ys), Math.max(...ys));
  const px = (v) => left + ((v - x0) / (x1 - x0)) * (right - left);
  const py = (v) => bottom - ((v - y0) / (y1 - y0)) * (bottom - top);

  ctx.fillStyle = INK;
  ctx.font = "600 12px system-ui, sans-serif";
  ctx.textBaseline = "alphabetic";
  ctx.fillText(title, x + 4, y + 12);
  ctx.strokeStyle = GRID;
  ctx.lineWidth = 1;
  ctx.strokeRect(left, top, right - left, bottom - top);
  ctx.fillStyle = MUTED;
  ctx.font = "11px system-ui, sans-serif";
  if (empty) {
    ctx.textAlign = "center";
    ctx.fillText(empty, (left + right) / 2, (top + bottom) / 2);
    ctx.textAlign = "left";
    return;
  }
  ctx.textAlign = "right";
  const [ylo, yhi] = yLabels ?? yRange ?? (ys.length ? [Math.min(...ys), Math.max(...ys)] : [y0, y1]);
  const [xlo, xhi] = xRange ?? [Math.min(...xs), Math.max(...xs)];
  const fx = (v) => (xWhole ? Math.round(v).toString() : fmt(v));
  // Each label sits at its value, kept inside the panel so it cannot collide with the title.
  const clampY = (v) => Math.min(bottom, Math.max(top + 9, v));
  ctx.fillText(fmt(yhi), left - 4, clampY(py(yhi) + 4));
  if (ylo !== yhi) ctx.fillText(fmt(ylo), left - 4, clampY(py(ylo) + 4));
  ctx.textAlign = "left";
  ctx.fillText(fx(xlo), Math.max(left, px(xlo) - 4), bottom + 12);
  if (xlo !== xhi) {
    ctx.textAlign = "right";
    ctx.fillText(fx(xhi), Math.min(right, px(xhi) + 4), bottom + 12);
  }
  ctx.textAlign = "left";
  if (zeroLine && y0 < 0 && y1 > 0) {
    ctx.strokeStyle = GRID;
    ctx.beginPath();
    ctx.moveTo(left, py(0));
    ctx.lineTo(right, py(0));
    ctx.stroke();
  }
  ctx.save();
  ctx.beginPath();
  ctx.rect(left, top, right - left, bottom - top);
  ctx.clip();
  const tags = []; // where the lines' tags went, so that two do not overlap
  for (const s of series) {
    ctx.strokeStyle = s.colour;
    ctx.fillStyle = s.colour;
    ctx.lineWidth = s.width ?? 1.5;
    if (s.dots) {
      s.xs.forEach((xv, i) => {
        if (Number.isFinite(s.ys[i])) ctx.fillRect(px(xv) - 1, py(s.ys[i]) - 1, 2, 2);
      });
      continue;
    }
    ctx.setLineDash(s.dash ?? []);
    ctx.beginPath();
    let pen = false;
    s.xs.forEach((xv, i) => {
      const yv = s.ys[i];
      if (!Number.isFinite(yv)) {
        pen = false;
        return;
      }
      if (pen) ctx.lineTo(px(xv), py(yv));
      else ctx.moveTo(px(xv), py(yv));
      pen = true;
    });
    ctx.stroke();
    ctx.setLineDash([]);
    if (s.tag) tagLine(ctx, s, px, py, right, tags);
  }
  // Where the stage switched or a setting changed: a dashed line and its label.
  // Marks closer than MARK_GAP_PX share one label (a dragged slider once piled them up).
  ctx.setLineDash([3, 3]);
  ctx.strokeStyle = MARK;
  ctx.lineWidth = 1;
  const inside = marks.filter((m) => px(m.x) >= left && px(m.x) <= right);
  for (const m of inside) {
    ctx.beginPath();
    ctx.moveTo(px(m.x), top);
    ctx.lineTo(px(m.x), bottom);
    ctx.stroke();
  }
  ctx.fillStyle = TEXT_COLOURS.mark;
  ctx.font = "10px system-ui, sans-serif";
  markLabels(inside, px).forEach(({ px: mx, label }, i) => {
    const w = ctx.measureText(label).width;
    ctx.fillText(label, Math.min(mx + 2, right - w - 2), top + 10 + 10 * (i % 3));
  });
  ctx.setLineDash([]);
  ctx.restore();
}

/**
 * Writes `s.tag` at the last finite point of series `s`, inside the panel's right edge, moved
 * up past the tags already written (`tags`, [{ x, y }]) it would cover.
 */
function tagLine(ctx, s, px, py, right, tags) {
  const i = s.ys.findLastIndex(Number.isFinite);
  if (i < 0) return;
  ctx.font = "600 11px system-ui, sans-serif";
  const w = ctx.measureText(s.tag).width;
  const x = Math.min(px(s.xs[i]) + 3, right - w - 1);
  let y = py(s.ys[i]) - 3;
  while (tags.some((t) => Math.abs(t.x - x) < 10 && Math.abs(t.y - y) < 11)) y -= 11;
  tags.push({ x, y });
  ctx.fillStyle = s.colour;
  ctx.fillText(s.tag, x, y);
}

function grid(canvas, count) {
  const { ctx, w, h } = context(canvas);
  ctx.clearRect(0, 0, w, h);
  // As many panels of at least PANEL_MIN_PX across as fit, in rows as even as they can be.
  const rows = Math.ceil(count / Math.max(1, Math.floor(w / PANEL_MIN_PX)));
  const cols = Math.ceil(count / rows);
  const boxes = Array.from({ length: count }, (_, i) => ({
    x: (i % cols) * (w / cols), y: Math.floor(i / cols) * (h / rows), w: w / cols, h: h / rows,
  }));
  // A lone panel in the last row of two spans it.
  if (cols === 2 && count % 2 === 1) boxes[count - 1].w = w;
  return { ctx, boxes };
}

/** Each curve's 20-episode moving average of `logs`, downsampled to at most `points` points. */
export function summarise(logs, points = 200) {
  const step = Math.max(1, Math.ceil(logs.length / points));
  const out = { xs: [] };
  for (const c of CURVES) out[c.key] = [];
  const avgs = CURVES.map((c) => movingAverage(logs.map(c.value ?? ((l) => l[c.key]))));
  for (let i = step - 1; i < logs.length; i += step) {
    out.xs.push(logs[i].episode + 1);
    CURVES.forEach((c, k) => out[c.key].push(+avgs[k][i].toPrecision(5)));
  }
  return out;
}

/** Where a run's stage or speed cap changed, from its logs: [{ x, label }]. */
export function logMarks(logs) {
  const marks = [];
  for (let i = 1; i < logs.length; i++) {
    const [a, b] = [logs[i - 1], logs[i]];
    if (a.stage !== b.stage) marks.push({ x: b.episode + 0.5, label: `stage ${b.stage}` });
    else if (a.speed_cap !== b.speed_cap) marks.push({ x: b.episode + 0.5, label: `cap ${b.speed_cap ?? "off"}` });
  }
  return marks;
}

/**
 * Redraws the learning curves from every EpisodeLog so far. `marks` [{ x, label }] are drawn on
 * every panel; `ghosts` [{ label, summary }] (earlier runs, from `summarise`) as thin lines.
 */
export function drawCurves(canvas, logs, { marks = [], ghosts = [] } = {}) {
  const { ctx, boxes } = grid(canvas, CURVES.length);
  const xs = logs.map((l) => l.episode + 1);
  CURVES.forEach((curve, i) => {
    const ys = logs.map(curve.value ?? ((l) => l[curve.key]));
    const ghostSeries = ghosts.map((g, k) => ({ xs: g.summary.xs, ys: g.summary[curve.key] ?? [],
      colour: GHOST_COLOURS[k % GHOST_COLOURS.length], width: 1.25 }));
    const series = ghostSeries.concat(logs.length
      ? [{ xs, ys, colour: RAW, dots: logs.length > 60, width: 1 },
        { xs, ys: movingAverage(ys), colour: AVG, width: 2 }]
      : []);
    const nothing = !series.length;
    panel(ctx, boxes[i], curve.title, nothing ? [{ xs: [0, 1], ys: [NaN, NaN], colour: RAW }] : series,
      { zeroLine: true, xWhole: true, xRange: nothing ? [0, 1] : undefined, marks,
        empty: nothing ? "press Train" : "" });
  });
}

/**
 * How compared run `k` is drawn: a colour (the Okabe–Ito palette's blue, vermilion, green and
 * purple, told apart with colour blindness too, darkened to 4.5:1 on white for the run's number
 * written beside its line), a dash pattern and its number, so that no run is told from another
 * by colour alone. At most four runs are compared.
 */
export const COMPARE_STYLES = [
  { colour: "#0072b2", dash: [] },
  { colour: "#b34700", dash: [7, 4] },
  { colour: "#007a5a", dash: [2, 3] },
  { colour: "#a6477f", dash: [9, 3, 2, 3] },
];

/**
 * The compared runs' learning curves: one panel per metric, each run's 20-episode mean overlaid
 * in its style (`COMPARE_STYLES[run.style]`) and tagged with its number. `runs`: [{ tag, style,
 * summary }] (`summarise` of its logs). Returns what each panel drew: [{ key, series: [{ tag,
 * points, last }] }] (`last`: the mean at the run's latest episode).
 */
export function drawCompare(canvas, runs) {
  const { ctx, boxes } = grid(canvas, CURVES.length);
  const shown = runs.filter((r) => r.summary.xs.length);
  return CURVES.map((curve, i) => {
    const series = shown.map((r) => ({ xs: r.summary.xs, ys: r.summary[curve.key], colour: COMPARE_STYLES[r.style].colour,
      dash: COMPARE_STYLES[r.style].dash, width: 2, tag: r.tag }));
    const nothing = !series.length;
    panel(ctx, boxes[i], curve.title, nothing ? [{ xs: [0, 1], ys: [NaN, NaN], colour: RAW }] : series,
      { zeroLine: true, xWhole: true, xRange: nothing ? [0, 1] : undefined, empty: nothing ? "no episode yet" : "" });
    return { key: curve.key, series: series.map((s) => ({ tag: s.tag, points: s.xs.length, last: s.ys[s.ys.length - 1] })) };
  });
}

/** The colour of ghost run `k` (for its legend). */
export const ghostColour = (k) => GHOST_COLOURS[k % GHOST_COLOURS.length];

/** The Fig. 4 panels: each bin's mean action against the bin's centre. */
export const INSIGHT = [
  { key: "speed_vs_gas", title: "speed (m/s) → gas/brake" },
  { key: "angle_vs_steer", title: "angle difference (rad) → steer" },
  { key: "margin_vs_steer", title: "right − left (m) → steer" },
];
/** The colours of the agent drawn in Fig. 4 and of the one overlaid on it (for their legend). */
export const INSIGHT_COLOURS = { shown: AVG, compare: "#1565c0" };

/** One agent's bins of panel `key` as a series: each bin's mean action at the bin's centre. */
function binSeries(insight, key, colour) {
  const b = insight?.[key];
  const n = b ? b.counts.length : 0;
  const xs = Array.from({ length: n }, (_, k) => b.lo + ((k + 0.5) * (b.hi - b.lo)) / n);
  const ys = Array.from({ length: n }, (_, k) => (b.counts[k] ? b.sums[k] / b.counts[k] : NaN));
  return { xs, ys, colour, width: 2, range: b ? [b.lo, b.hi] : null };
}

/**
 * Draws Fig. 4 from an EvalReport's insight (Binned: { lo, hi, sums, counts }), and a second
 * agent's (`compare`, another insight) over it in its own colour when given.
 */
export function drawInsight(canvas, insight, compare = null) {
  const { ctx, boxes } = grid(canvas, INSIGHT.length);
  INSIGHT.forEach((p, i) => {
    const main = binSeries(insight, p.key, INSIGHT_COLOURS.shown);
    const series = compare ? [binSeries(compare, p.key, INSIGHT_COLOURS.compare), main] : [main];
    // Both agents' bins share the library's ranges; the wider is kept should they ever differ.
    const ranges = series.map((s) => s.range).filter(Boolean);
    const xRange = ranges.length ? [Math.min(...ranges.map((r) => r[0])), Math.max(...ranges.map((r) => r[1]))] : [0, 1];
    panel(ctx, boxes[i], p.title, series, { yRange: [-1.05, 1.05], yLabels: [-1, 1], xRange, zeroLine: true });
  });
}
