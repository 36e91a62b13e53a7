//! The 96 × 96 × 3 state observation of docs/env.md §6, rasterised the way CarRacing-v0 /
//! MultiCarRacing draw `state_pixels`: the 1000 × 800 canvas squeezed onto 96 × 96 without
//! anti-aliasing, a camera that follows the car (and its velocity), the layers of §6.2 and the
//! indicator bar of §6.3. [`Env::observation`] draws an env's cars this way.
//!
//! Differences from v0, on purpose:
//! - The score text ("%04i" at canvas (20, 50)) is not drawn. At 96 × 96 it is a few
//!   illegible pixels inside the HUD, which agents crop away anyway (§6.3 "Why 84 × 96").
//! - Polygons are filled as convex polygons (min/max of edge crossings per scanline). GL splits
//!   `GL_QUADS` into two triangles; the two agree for convex quads, which all tiles, kerbs,
//!   wheels and hull parts are (the road's turn radius, ≥ 11 m, exceeds its 6.67 m half-width).
//! - Wheel bodies sit exactly at their joint anchors and the rear wheels exactly straight
//!   (Box2D leaves a tiny joint error there).
//!
//! Everything is computed in `f64` with `libm` trigonometry, so native and wasm builds produce
//! the same bytes.

mod fill;
#[cfg(test)]
mod tests;

use glam::DVec2;

use super::car_racing::Env;
use super::consts::*;
use super::error::EnvError;
use super::geom::sign;
use super::track::Track;
use fill::{Affine, Canvas};

/// What the renderer needs of one car (built by `Env` from its car state).
#[derive(Clone, Copy, Debug)]
pub struct RenderCar {
    /// Hull origin (body position, not the centre of mass), m.
    pub position: DVec2,
    /// Hull angle, rad, gym convention (0 = facing north, CCW positive).
    pub angle: f64,
    /// Hull linear velocity, m/s: drives the velocity-following camera and the speed bar.
    pub velocity: DVec2,
    /// Hull angular velocity, rad/s: the gyroscope bar.
    pub angular_velocity: f64,
    /// Front steering joint angle, rad (positive = wheels turned left).
    pub steer_angle: f64,
    /// Wheel spin rates ω, rad/s, wheels 0..3 as in `WHEEL_POS`: the ABS bars.
    pub wheel_omega: [f64; 4],
    /// Wheel drawing phases, rad (Σ ω·dt): where the grey tread patch sits.
    pub wheel_phase: [f64; 4],
    /// Hull colour, RGB: (204, 0, 0) for car 0, `CAR_COLORS[i]`·255 for car i (§8).
    pub color: [u8; 3],
}

/// Rows of scene above the indicator bar: the 84 × 96 crop of §6.3 ("Why 84 × 96").
pub const SCENE_H: usize = STATE_H - HUD_H;
/// Rows of the black indicator bar at the bottom (5h of the 800 px canvas, §6.3).
const HUD_H: usize = 12;
/// Bytes of one RGB observation.
const FRAME_LEN: usize = STATE_W * STATE_H * 3;

/// Palette indices of the fixed colours (§6.2, §6.3). v0 specifies colours as floats and GL
/// rounds them; the bytes here are the measured results (e.g. 0.41 → 105, 0.9 → 230).
mod colour {
    pub const BLACK: u8 = 0;
    pub const FIELD: u8 = 1;
    pub const GRASS: u8 = 2;
    /// Road greys ROAD_COLOR + 0.01·(i mod 3) start here; a touched tile is always `ROAD`.
    pub const ROAD: u8 = 3;
    pub const WHITE: u8 = 6;
    pub const RED: u8 = 7;
    pub const TREAD: u8 = 8;
    pub const ABS_FRONT: u8 = 9;
    pub const ABS_REAR: u8 = 10;
    pub const GREEN: u8 = 11;
    /// Hull colours of the cars of one frame are appended from here.
    pub const FIRST_CAR: usize = 12;
    pub const FIXED: [[u8; 3]; FIRST_CAR] = [
        [0, 0, 0],
        [102, 204, 102],
        [102, 230, 102],
        [102, 102, 102],
        [105, 105, 105],
        [107, 107, 107],
        [255, 255, 255],
        [255, 0, 0],
        [77, 77, 77],
        [0, 0, 255],
        [51, 0, 255],
        [0, 255, 0],
    ];
}

/// The colours of one frame: the fixed ones, then each distinct hull colour.
struct Palette {
    rgb: [[u8; 3]; 256],
    used: usize,
}

impl Palette {
    fn new() -> Palette {
        let mut rgb = [[0u8; 3]; 256];
        rgb[..colour::FIRST_CAR].copy_from_slice(&colour::FIXED);
        Palette {
            rgb,
            used: colour::FIRST_CAR,
        }
    }

    /// The index of `rgb`, added if new; fails only past 256 distinct colours.
    fn index_of(&mut self, rgb: [u8; 3]) -> Result<u8, String> {
        if let Some(i) = self.rgb[..self.used].iter().position(|c| *c == rgb) {
            return Ok(i as u8);
        }
        if self.used == self.rgb.len() {
            return Err("more than 244 distinct hull colours in one frame".into());
        }
        self.rgb[self.used] = rgb;
        self.used += 1;
        Ok((self.used - 1) as u8)
    }
}

/// Renders car `ego`'s 96 × 96 RGB view (row 0 at the top, 3 bytes per pixel) into `out`.
///
/// `touched[i]` says whether tile i has been visited (it is then drawn in the base grey; a
/// short slice counts the missing tiles as untouched). `time_s` is the env time that drives the
/// zoom-in of the first second (§6.1); negative times count as 0. All cars are drawn, in
/// slice order.
///
/// Errors: `out` not 96·96·3 bytes, `ego` out of range, a non-finite ego pose, velocity or
/// time (the camera is then undefined; `out` is filled black), or more than 244 distinct hull
/// colours (`out` untouched). A non-finite other car is skipped, and a non-finite bar value
/// leaves that bar out. Never panics.
pub fn render_state(
    track: &Track,
    touched: &[bool],
    cars: &[RenderCar],
    ego: usize,
    time_s: f64,
    out: &mut [u8],
) -> Result<(), String> {
    if out.len() != FRAME_LEN {
        return Err(format!(
            "observation buffer holds {} bytes, expected 96·96·3 = {FRAME_LEN}",
            out.len()
        ));
    }
    let Some(me) = cars.get(ego) else {
        return Err(format!(
            "ego car {ego} does not exist ({} cars)",
            cars.len()
        ));
    };
    let view = match camera(me, time_s) {
        Ok(v) => v,
        Err(e) => {
            out.fill(0);
            return Err(e);
        }
    };
    let mut palette = Palette::new();
    // The clear colour is black, which is also the HUD bar's colour: rows 84..96 are never drawn
    // by the scene, so the bar of §6.3 needs no pass of its own.
    let mut canvas = Canvas::new(colour::BLACK);
    let visible = view_bounds(&view);
    draw_field(&mut canvas, &view, visible);
    draw_road(&mut canvas, &view, visible, track, touched);
    for car in cars {
        let hull = palette.index_of(car.color)?;
        draw_car(&mut canvas, &view, visible, car, hull);
    }
    draw_indicators(&mut canvas, me);
    canvas.expand(&palette.rgb, out);
    Ok(())
}

/// Copies rows 0..84 of a 96 × 96 × 3 frame (the 84 × 96 scene without the HUD bar, §6.3
/// "Why 84 × 96") into `out`, which must hold 84·96·3 bytes.
pub fn crop_scene(frame: &[u8], out: &mut [u8]) -> Result<(), String> {
    let scene_len = SCENE_H * STATE_W * 3;
    if frame.len() != FRAME_LEN {
        return Err(format!(
            "frame holds {} bytes, expected 96·96·3 = {FRAME_LEN}",
            frame.len()
        ));
    }
    if out.len() != scene_len {
        return Err(format!(
            "scene buffer holds {} bytes, expected 84·96·3 = {scene_len}",
            out.len()
        ));
    }
    out.copy_from_slice(&frame[..scene_len]);
    Ok(())
}

impl Env {
    /// Renders car `car`'s 96×96×3 observation (§6) into `out` (96·96·3 bytes). All cars are
    /// drawn; tiles any car touched are drawn in plain road grey.
    pub fn observation(&self, car: usize, out: &mut [u8]) -> Result<(), EnvError> {
        self.check_car(car)?;
        let n = self.cars.len().min(MAX_CARS);
        let render_car = |i: usize| {
            let c = &self.cars[i];
            let rgb = if i == 0 {
                [204, 0, 0]
            } else {
                CAR_COLORS[i % CAR_COLORS.len()].map(|v| (v * 255.0).round() as u8)
            };
            RenderCar {
                position: c.position(),
                angle: c.angle(),
                velocity: c.velocity(),
                angular_velocity: c.angular_velocity(),
                steer_angle: c.steer_angle(),
                wheel_omega: c.wheel_omega(),
                wheel_phase: c.wheel_phase(),
                color: rgb,
            }
        };
        // A fixed array, not a Vec: this runs every tick of pixel training. Slots past the
        // cars (`n ≥ 1`, `car` was checked) hold a copy of car 0 and are not passed on.
        let first = render_car(0);
        let list: [RenderCar; MAX_CARS] =
            std::array::from_fn(|i| if i > 0 && i < n { render_car(i) } else { first });
        render_state(
            &self.track,
            &self.touched,
            &list[..n],
            car,
            self.time_s(),
            out,
        )
        .map_err(EnvError::Render)
    }
}

/// The world → state-pixel map of §6.1: zoom ramp, follow the hull origin to canvas (500, 200),
/// rotate by −hull angle (or by the velocity direction above 0.5 m/s, v0/[MCR]), then squeeze
/// the 1000 × 800 canvas onto 96 × 96 with y flipped so row 0 is the top.
fn camera(car: &RenderCar, time_s: f64) -> Result<Affine, String> {
    let finite = car.position.is_finite()
        && car.angle.is_finite()
        && car.velocity.is_finite()
        && time_s.is_finite();
    if !finite {
        return Err(format!(
            "cannot place the camera: position {}, angle {}, velocity {}, time {time_s}",
            car.position, car.angle, car.velocity
        ));
    }
    let t = time_s.max(0.0);
    let zoom = 0.1 * SCALE * (1.0 - t).max(0.0) + ZOOM * SCALE * t.min(1.0);
    let angle = if car.velocity.length() > VELOCITY_HEADING_MIN_SPEED {
        libm::atan2(car.velocity.x, car.velocity.y)
    } else {
        -car.angle
    };
    let squeeze = canvas_to_state();
    Ok(Affine::camera(
        car.position,
        angle,
        DVec2::new(squeeze.x * zoom, -squeeze.y * zoom),
        DVec2::new(
            squeeze.x * WINDOW_W / 2.0,
            STATE_H as f64 - squeeze.y * WINDOW_H / 4.0,
        ),
    ))
}

/// State pixels per canvas pixel, horizontally (0.096) and vertically (0.12): the squeeze.
fn canvas_to_state() -> DVec2 {
    DVec2::new(STATE_W as f64 / WINDOW_W, STATE_H as f64 / WINDOW_H)
}

/// World-space bounds of the scene rows (0..84) of the view: anything outside is culled.
fn view_bounds(view: &Affine) -> (DVec2, DVec2) {
    let Some(inv) = view.inverse() else {
        return (DVec2::ZERO, DVec2::ZERO);
    };
    let (w, h) = (STATE_W as f64, SCENE_H as f64);
    let corners = [
        DVec2::ZERO,
        DVec2::new(w, 0.0),
        DVec2::new(0.0, h),
        DVec2::new(w, h),
    ];
    corners.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), c| {
            let p = inv.apply(*c);
            (lo.min(p), hi.max(p))
        },
    )
}

/// True when the box [lo, hi] meets the visible bounds.
fn meets(visible: (DVec2, DVec2), lo: DVec2, hi: DVec2) -> bool {
    lo.x <= visible.1.x && hi.x >= visible.0.x && lo.y <= visible.1.y && hi.y >= visible.0.y
}

/// Transforms a world polygon into state pixels and fills its scene part.
fn fill_world<const N: usize>(canvas: &mut Canvas, m: &Affine, poly: &[DVec2; N], c: u8) {
    canvas.fill_convex(&poly.map(|p| m.apply(p)), c, SCENE_H);
}

/// The field square and the lighter grass patches of §6.2. Only patches near the view are
/// visited: the 20 × 20 checkerboard is indexed straight from the visible bounds.
fn draw_field(canvas: &mut Canvas, view: &Affine, visible: (DVec2, DVec2)) {
    let f = PLAYFIELD;
    let field = [
        DVec2::new(-f, -f),
        DVec2::new(f, -f),
        DVec2::new(f, f),
        DVec2::new(-f, f),
    ];
    fill_world(canvas, view, &field, colour::FIELD);
    let k = PLAYFIELD / 20.0;
    // Patch corners k·i for even i in −20..=18; a patch spans [k·i, k·i + k].
    let cells = |lo: f64, hi: f64| {
        // Clamped before the casts, so even a whole-world view stays within the board.
        let first = ((lo / k).floor().clamp(-20.0, 20.0) as i64 + 20) / 2 * 2 - 20;
        let last = (hi / k).floor().clamp(-22.0, 18.0) as i64;
        (first, last)
    };
    let (x0, x1) = cells(visible.0.x, visible.1.x);
    let (y0, y1) = cells(visible.0.y, visible.1.y);
    for gy in (y0..=y1).step_by(2) {
        for gx in (x0..=x1).step_by(2) {
            let (x, y) = (k * gx as f64, k * gy as f64);
            let patch = [
                DVec2::new(x + k, y),
                DVec2::new(x, y),
                DVec2::new(x, y + k),
                DVec2::new(x + k, y + k),
            ];
            fill_world(canvas, view, &patch, colour::GRASS);
        }
    }
}

/// Road tiles in order, each followed by its kerb (the `road_poly` order of §3.7).
fn draw_road(
    canvas: &mut Canvas,
    view: &Affine,
    visible: (DVec2, DVec2),
    track: &Track,
    touched: &[bool],
) {
    let mut kerbs = track.kerbs.iter().peekable();
    for (i, tile) in track.tiles.iter().enumerate() {
        let (lo, hi) = super::geom::bounds(tile);
        if meets(visible, lo, hi) {
            let grey = if touched.get(i).copied().unwrap_or(false) {
                colour::ROAD
            } else {
                colour::ROAD + (i % 3) as u8
            };
            fill_world(canvas, view, tile, grey);
        }
        while let Some(kerb) = kerbs.next_if(|k| k.tile <= i) {
            let (lo, hi) = super::geom::bounds(&kerb.quad);
            if meets(visible, lo, hi) {
                let c = if kerb.red { colour::RED } else { colour::WHITE };
                fill_world(canvas, view, &kerb.quad, c);
            }
        }
    }
}

/// One car as gym's `Car.draw` paints it: each wheel a black box with its grey tread patch, then
/// the four hull polygons. Skid marks are not part of `state_pixels` (§6.2).
fn draw_car(
    canvas: &mut Canvas,
    view: &Affine,
    visible: (DVec2, DVec2),
    car: &RenderCar,
    hull_colour: u8,
) {
    let finite = car.position.is_finite()
        && car.angle.is_finite()
        && car.steer_angle.is_finite()
        && car.wheel_phase.iter().all(|p| p.is_finite());
    // The car fits in a 3 m radius of its origin (it spans y −2.4..2.6, x ±1.38).
    let reach = DVec2::splat(3.0);
    if !finite || !meets(visible, car.position - reach, car.position + reach) {
        return;
    }
    let body = view.after(&Affine::pose(car.position, car.angle));
    for (w, pos) in WHEEL_POS.iter().enumerate() {
        let steer = if w < 2 { car.steer_angle } else { 0.0 };
        let wheel = body.after(&Affine::pose(DVec2::from(*pos), steer));
        let (x, y) = (WHEEL_W, WHEEL_R);
        let tyre = [
            DVec2::new(-x, y),
            DVec2::new(x, y),
            DVec2::new(x, -y),
            DVec2::new(-x, -y),
        ];
        fill_world(canvas, &wheel, &tyre, colour::BLACK);
        if let Some(patch) = tread_patch(car.wheel_phase[w]) {
            fill_world(canvas, &wheel, &patch, colour::TREAD);
        }
    }
    let size = |poly: &[[f64; 2]]| -> [DVec2; 8] {
        let mut out = [DVec2::ZERO; 8];
        for (o, p) in out.iter_mut().zip(poly) {
            *o = DVec2::new(p[0], p[1]) * SIZE;
        }
        out
    };
    for quad in [HULL_POLY1, HULL_POLY2, HULL_POLY4] {
        let p = size(&quad);
        fill_world(canvas, &body, &[p[0], p[1], p[2], p[3]], hull_colour);
    }
    fill_world(canvas, &body, &size(&HULL_POLY3), hull_colour);
}

/// The grey band gym draws on a wheel to show it turning (car_dynamics `draw`): the band spans
/// the wheel's width and, along it, WHEEL_R·cos(phase) to WHEEL_R·cos(phase + 1.2), as if a
/// 1.2 rad sector of the tyre were seen from above. Ends on the hidden half (sin > 0) snap to
/// the wheel's edge (sign of the cosine); a band entirely hidden is not drawn.
fn tread_patch(phase: f64) -> Option<[DVec2; 4]> {
    let (a1, a2) = (phase, phase + 1.2);
    let (s1, s2) = (libm::sin(a1), libm::sin(a2));
    if s1 > 0.0 && s2 > 0.0 {
        return None;
    }
    let edge = |s: f64, c: f64| {
        if s > 0.0 {
            sign(c)
        } else {
            c
        }
    };
    let c1 = edge(s1, libm::cos(a1));
    let c2 = edge(s2, libm::cos(a2));
    let (x, r) = (WHEEL_W, WHEEL_R);
    Some([
        DVec2::new(-x, r * c1),
        DVec2::new(x, r * c1),
        DVec2::new(x, r * c2),
        DVec2::new(-x, r * c2),
    ])
}

/// The bars of §6.3, in canvas space (not rotated) over the black HUD rows: true speed, the four
/// wheel spins ("ABS"), steering and gyroscope. They are clipped to the frame only, so a large
/// value overflows into the scene, as in v0.
fn draw_indicators(canvas: &mut Canvas, car: &RenderCar) {
    let (s, h) = (WINDOW_W / 40.0, WINDOW_H / 40.0);
    let squeeze = canvas_to_state();
    let to_state = Affine::camera(
        DVec2::ZERO,
        0.0,
        DVec2::new(squeeze.x, -squeeze.y),
        DVec2::new(0.0, STATE_H as f64),
    );
    let mut bar = |x0: f64, x1: f64, y0: f64, y1: f64, c: u8| {
        if !(x0.is_finite() && x1.is_finite() && y0.is_finite() && y1.is_finite()) {
            return;
        }
        let rect = [
            DVec2::new(x0, y0),
            DVec2::new(x1, y0),
            DVec2::new(x1, y1),
            DVec2::new(x0, y1),
        ];
        canvas.fill_convex(&rect.map(|p| to_state.apply(p)), c, STATE_H);
    };
    let mut vertical = |place: f64, val: f64, c: u8| {
        bar(place * s, (place + 1.0) * s, h, h + h * val, c);
    };
    vertical(5.0, 0.02 * car.velocity.length(), colour::WHITE);
    vertical(7.0, 0.01 * car.wheel_omega[0], colour::ABS_FRONT);
    vertical(8.0, 0.01 * car.wheel_omega[1], colour::ABS_FRONT);
    vertical(9.0, 0.01 * car.wheel_omega[2], colour::ABS_REAR);
    vertical(10.0, 0.01 * car.wheel_omega[3], colour::ABS_REAR);
    let mut horizontal = |place: f64, val: f64, c: u8| {
        bar(place * s, (place + val) * s, 2.0 * h, 4.0 * h, c);
    };
    horizontal(20.0, -10.0 * car.steer_angle, colour::GREEN);
    horizontal(30.0, -0.8 * car.angular_velocity, colour::RED);
}
